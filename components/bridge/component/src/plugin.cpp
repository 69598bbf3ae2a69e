#include "magpie/bridge/bridge_component.hpp"
#include "magpie/runtime/plugin.hpp"

MAGPIE_REGISTER_COMPONENT(magpie::bridge::BridgeComponent)
