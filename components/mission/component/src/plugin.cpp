#include "magpie/mission/mission_component.hpp"
#include "magpie/runtime/plugin.hpp"

MAGPIE_REGISTER_COMPONENT(magpie::mission::MissionComponent)
