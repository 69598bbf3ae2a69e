magpie_add_gtest(magpie_test_coverage_planning
  SOURCES polygon_test.cpp region_split_test.cpp sweep_planner_test.cpp obstacle_map_test.cpp
  LIBS magpie_coverage_planning ${OCTOMAP_LIBRARIES})
target_include_directories(magpie_test_coverage_planning SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})

magpie_add_benchmark(magpie_bench_planning
  SOURCES planning_bench.cpp
  LIBS magpie_coverage_planning magpie_mission_logic ${OCTOMAP_LIBRARIES})
target_include_directories(magpie_bench_planning SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})

# The planner against the real scenario file and the simulator's OctoMap export (needs the sim
# world library; kept apart so the unit tests above do not depend on it).
if(TARGET magpie_sim_world)
  magpie_add_gtest(magpie_test_planning_scenario
    SOURCES scenario_integration_test.cpp
    LIBS magpie_coverage_planning magpie_sim_world)
endif()
