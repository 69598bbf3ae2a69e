#include "magpie/runtime/plugin.hpp"
#include "magpie/sim/sim_bridge.hpp"

MAGPIE_REGISTER_COMPONENT(magpie::sim::SimBridge)
