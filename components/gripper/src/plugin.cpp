#include "magpie/runtime/plugin.hpp"
#include "magpie/gripper/gripper_component.hpp"

MAGPIE_REGISTER_COMPONENT(magpie::gripper::GripperComponent)
