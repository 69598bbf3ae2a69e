#include "magpie/object_tracking/object_tracking_component.hpp"
#include "magpie/runtime/plugin.hpp"

MAGPIE_REGISTER_COMPONENT(magpie::perception::ObjectTrackingComponent)
