# magpie_eval_spy: the spy's hz / bw / echo on a 2048x1536 x 20 Hz image topic, each as a process
# of its own, against a bare counting reader (docs/results.md "Spy cost (issue 16)").
magpie_add_executable(magpie_eval_spy SOURCES eval_spy.cpp LIBS magpie_recorder_lib magpie_common)
target_compile_definitions(magpie_eval_spy PRIVATE MAGPIE_SOURCE_DIR="${MAGPIE_SOURCE_DIR}")
add_dependencies(magpie_eval_spy magpie_spy)
