#include "magpie/camera/camera_component.hpp"
#include "magpie/runtime/plugin.hpp"

MAGPIE_REGISTER_COMPONENT(magpie::camera::CameraComponent)
