# magpie_sim_world: the simulated world as a pure library (dynamics, wind, battery, sensors,
# objects, gripper, obstacles, scenario files, scoring). No DDS: the sim components wrap it.
magpie_add_library(magpie_sim_world
  SOURCES
    src/battery.cpp
    src/multicopter.cpp
    src/sensors.cpp
    src/wind.cpp
  PUBLIC_LIBS magpie_common Eigen3::Eigen)
