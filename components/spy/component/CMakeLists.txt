# magpie_spy: the DDS side of the spy (discovery graph, pass-through readers, the team table).
magpie_add_executable(magpie_spy SOURCES src/spy_main.cpp
                      LIBS magpie_recorder_lib magpie_cdr magpie_schemas)
target_include_directories(magpie_spy PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
