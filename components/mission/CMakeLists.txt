# Mission logic: the decentralized FSM, servoing geometry, claims and object memory (pure library;
# the DDS `mission` component is built on top of it by the integrator).
magpie_add_library(magpie_mission_logic
  SOURCES src/servoing.cpp src/claims.cpp src/object_memory.cpp src/mission_logic.cpp
          src/takeover.cpp src/command_filter.cpp src/drop_point.cpp
  PUBLIC_LIBS magpie_coverage_planning Eigen3::Eigen)
