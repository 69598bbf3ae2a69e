#include "magpie/runtime/examples/heartbeat_listener.hpp"
#include "magpie/runtime/plugin.hpp"

MAGPIE_REGISTER_COMPONENT(magpie::runtime::examples::HeartbeatListener)
