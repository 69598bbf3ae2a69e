#include "magpie/runtime/examples/heartbeat_talker.hpp"
#include "magpie/runtime/plugin.hpp"

MAGPIE_REGISTER_COMPONENT(magpie::runtime::examples::HeartbeatTalker)
