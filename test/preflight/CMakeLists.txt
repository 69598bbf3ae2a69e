# Pre-flight checks: the pure checks, and the component on the lockstep executor with a probe
# playing the drivers.
magpie_add_gtest(magpie_test_preflight
  SOURCES preflight_test.cpp preflight_component_test.cpp
  LIBS magpie_preflight_checks magpie_preflight_component
  TIMEOUT 60)
