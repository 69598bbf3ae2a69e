#include "magpie/runtime/plugin.hpp"
#include "magpie/ublox/ublox_gnss_component.hpp"

MAGPIE_REGISTER_COMPONENT(magpie::ublox::UbloxGnssComponent)
