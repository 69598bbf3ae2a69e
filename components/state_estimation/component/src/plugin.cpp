#include "magpie/runtime/plugin.hpp"
#include "magpie/state_estimation/state_estimation_component.hpp"

MAGPIE_REGISTER_COMPONENT(magpie::estimation::StateEstimationComponent)
