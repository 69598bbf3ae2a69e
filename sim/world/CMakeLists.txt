# magpie_sim_world: the simulated world as a pure library (dynamics, wind, battery, sensors,
# objects, gripper, obstacles, scenario files, scoring). No DDS: the sim components wrap it.
magpie_add_library(magpie_sim_world
  SOURCES
    src/multicopter.cpp
  PUBLIC_LIBS magpie_common Eigen3::Eigen)
