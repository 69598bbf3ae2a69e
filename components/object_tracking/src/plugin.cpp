#include "magpie/runtime/plugin.hpp"
#include "magpie/object_tracking/object_tracking_component.hpp"

MAGPIE_REGISTER_COMPONENT(magpie::perception::ObjectTrackingComponent)
