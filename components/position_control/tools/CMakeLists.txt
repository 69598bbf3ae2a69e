# Closed-loop harness on the simulator's vehicle model (tests + eval only, not flight code).
magpie_add_library(magpie_position_control_closed_loop
  SOURCES closed_loop.cpp scenarios.cpp
  PUBLIC_LIBS magpie_position_control magpie_sim_world)
target_include_directories(magpie_position_control_closed_loop
  PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/eval_control.cpp)
  magpie_add_executable(magpie_eval_control SOURCES eval_control.cpp
    LIBS magpie_position_control_closed_loop ${OpenCV_LIBS})
endif()
