#include "magpie/position_control/position_control_component.hpp"
#include "magpie/runtime/plugin.hpp"

MAGPIE_REGISTER_COMPONENT(magpie::control::PositionControlComponent)
