# The full simulated mission in one process (magpie_mission) and its report/plot.
magpie_add_library(magpie_mission_runner
  SOURCES src/mission_runner.cpp src/mission_plot.cpp src/faulty_members.cpp src/intruders.cpp
  PUBLIC_LIBS magpie_sim_bridge magpie_coverage_planning magpie_bridge_dds ${OpenCV_LIBS}
  PRIVATE_LIBS magpie_position_control)
target_compile_definitions(magpie_mission_runner PRIVATE MAGPIE_SOURCE_DIR="${MAGPIE_SOURCE_DIR}")
magpie_add_executable(magpie_mission SOURCES src/mission_main.cpp
                      LIBS magpie_mission_runner magpie_recorder_lib)
# magpie_mission dlopens every plugin of the agent config: build them with it.
get_property(magpie_plugins GLOBAL PROPERTY MAGPIE_PLUGINS)
if(magpie_plugins)
  add_dependencies(magpie_mission ${magpie_plugins})
endif()

# The paper's servoing figure: single-agent pick-ups over seeds (docs/mission.md).
magpie_add_executable(magpie_eval_servoing SOURCES tools/eval_servoing.cpp
  LIBS magpie_mission_runner magpie_common ${OpenCV_LIBS})
if(magpie_plugins)
  add_dependencies(magpie_eval_servoing ${magpie_plugins})
endif()
