#include "magpie/gripper/gripper_component.hpp"
#include "magpie/runtime/plugin.hpp"

MAGPIE_REGISTER_COMPONENT(magpie::gripper::GripperComponent)
