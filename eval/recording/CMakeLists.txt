magpie_add_executable(magpie_eval_recorder SOURCES eval_recorder.cpp LIBS magpie_recorder_lib magpie_common)
target_compile_definitions(magpie_eval_recorder PRIVATE MAGPIE_SOURCE_DIR="${MAGPIE_SOURCE_DIR}")

# Replay fidelity: a simulated mission recorded by the recorder component in every container,
# one agent's estimator inputs replayed into the estimator alone, its odometry compared with
# the recorded one (the ctest in test/recording and magpie_eval_replay_fidelity).
magpie_add_library(magpie_replay_fidelity SOURCES src/replay_fidelity.cpp
                   PUBLIC_LIBS magpie_recorder_lib magpie_mission_runner)
target_compile_definitions(magpie_replay_fidelity PRIVATE MAGPIE_SOURCE_DIR="${MAGPIE_SOURCE_DIR}")
magpie_add_executable(magpie_eval_replay_fidelity SOURCES eval_replay_fidelity.cpp
                      LIBS magpie_replay_fidelity)
get_property(magpie_plugins GLOBAL PROPERTY MAGPIE_PLUGINS)
add_dependencies(magpie_eval_replay_fidelity ${magpie_plugins})
target_compile_definitions(magpie_eval_replay_fidelity PRIVATE MAGPIE_SOURCE_DIR="${MAGPIE_SOURCE_DIR}")
