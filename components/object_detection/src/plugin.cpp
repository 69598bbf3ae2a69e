#include "magpie/runtime/plugin.hpp"
#include "magpie/object_detection/object_detection_component.hpp"

MAGPIE_REGISTER_COMPONENT(magpie::perception::ObjectDetectionComponent)
