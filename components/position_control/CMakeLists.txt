# Position control: NMPC + disturbance observer + reactive avoidance (pure library: Eigen, yaml-cpp for the options file; no DDS).
magpie_add_library(magpie_position_control
  SOURCES
    src/model.cpp
    src/nmpc.cpp
    src/disturbance_observer.cpp
    src/agent_filter.cpp
    src/position_controller.cpp
    src/options_yaml.cpp
    src/dense_qp.cpp
    src/landing.cpp
  PUBLIC_LIBS Eigen3::Eigen magpie_common
  PRIVATE_LIBS yaml-cpp)

# Evaluation tool (closed loops on the simulator's vehicle model when available).
add_subdirectory(tools)
