#include "magpie/recording/recorder_component.hpp"
#include "magpie/runtime/plugin.hpp"

MAGPIE_REGISTER_COMPONENT(magpie::recording::RecorderComponent)
