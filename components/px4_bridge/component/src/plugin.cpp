#include "magpie/px4_bridge/px4_bridge_component.hpp"
#include "magpie/runtime/plugin.hpp"

MAGPIE_REGISTER_COMPONENT(magpie::px4::Px4BridgeComponent)
