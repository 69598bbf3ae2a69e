#include "magpie/object_detection/object_detection_component.hpp"
#include "magpie/runtime/plugin.hpp"

MAGPIE_REGISTER_COMPONENT(magpie::perception::ObjectDetectionComponent)
