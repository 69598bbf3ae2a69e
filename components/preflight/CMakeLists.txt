# preflight: the pre-flight checks (docs/hardware.md "Pre-flight checks"). magpie_preflight: the
# checks on an injected clock (pure, no DDS); component/: the adapter on the MAV's topics and its
# plugin.
magpie_add_library(magpie_preflight_checks SOURCES src/preflight.cpp)
