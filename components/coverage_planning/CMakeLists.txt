# Coverage planning: arena split, zig-zag sweep (paper eq. 1), OctoMap clearance + A* paths.
magpie_add_library(magpie_coverage_planning
  SOURCES src/polygon.cpp src/region_split.cpp src/sweep_planner.cpp src/obstacle_map.cpp
  PUBLIC_LIBS Eigen3::Eigen magpie_common
  PRIVATE_LIBS ${OCTOMAP_LIBRARIES})
target_include_directories(magpie_coverage_planning SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
