magpie_add_gtest(magpie_test_coverage_planning
  SOURCES polygon_test.cpp region_split_test.cpp sweep_planner_test.cpp obstacle_map_test.cpp
  LIBS magpie_coverage_planning ${OCTOMAP_LIBRARIES})
target_include_directories(magpie_test_coverage_planning SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})

magpie_add_benchmark(magpie_bench_planning
  SOURCES planning_bench.cpp
  LIBS magpie_coverage_planning magpie_mission_logic ${OCTOMAP_LIBRARIES})
target_include_directories(magpie_bench_planning SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
