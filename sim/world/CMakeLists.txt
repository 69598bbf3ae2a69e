# magpie_sim_world: the simulated world as a pure library (dynamics, wind, battery, sensors,
# objects, gripper, obstacles, scenario files, scoring). No DDS: the sim components wrap it.
magpie_add_library(magpie_sim_world
  SOURCES
    src/battery.cpp
    src/geometry2d.cpp
    src/gripper.cpp
    src/fcu_failsafe.cpp
    src/hover_controller.cpp
    src/multicopter.cpp
    src/objects.cpp
    src/obstacles.cpp
    src/report.cpp
    src/scenario.cpp
    src/sensors.cpp
    src/wind.cpp
    src/world.cpp
  PUBLIC_LIBS magpie_common Eigen3::Eigen
  PRIVATE_LIBS yaml-cpp ${OCTOMAP_LIBRARIES})
target_include_directories(magpie_sim_world SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})

magpie_add_benchmark(magpie_bench_sim_world
  SOURCES bench/bench_sim_world.cpp
  LIBS magpie_sim_world)
target_compile_definitions(magpie_bench_sim_world PRIVATE MAGPIE_SOURCE_DIR="${MAGPIE_SOURCE_DIR}")
