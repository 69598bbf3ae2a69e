#include "magpie/runtime/plugin.hpp"
#include "magpie/gripper_mcu/gripper_mcu_component.hpp"

MAGPIE_REGISTER_COMPONENT(magpie::gripper_mcu::GripperMcuComponent)
