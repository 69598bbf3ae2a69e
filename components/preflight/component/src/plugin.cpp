#include "magpie/preflight/preflight_component.hpp"
#include "magpie/runtime/plugin.hpp"

MAGPIE_REGISTER_COMPONENT(magpie::preflight::PreflightComponent)
