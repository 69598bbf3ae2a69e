# Helpers shared by every magpie target.

# Warnings for our own code only (generated code gets none, see MagpieIdl.cmake).
function(magpie_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow=local
                                           -Wnon-virtual-dtor -Wno-psabi)
endfunction()

# Developer switch: -DMAGPIE_ONLY="runtime;perception" configures only the listed component,
# sim, driver and test folders (by folder name), e.g. to build one part while another is being
# written. Empty (the default) builds everything.
set(MAGPIE_ONLY "" CACHE STRING "Only configure these folder names (empty: all)")

# Add every subdirectory of the current source dir that holds a CMakeLists.txt, in
# alphabetical order, skipping the names given in EXCLUDE (and those not in MAGPIE_ONLY).
function(magpie_add_subdirectories)
  cmake_parse_arguments(ARG "" "" "EXCLUDE" ${ARGN})
  file(GLOB children LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}
       ${CMAKE_CURRENT_SOURCE_DIR}/*)
  list(SORT children)
  foreach(child ${children})
    if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${child}
       AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${child}/CMakeLists.txt
       AND NOT child IN_LIST ARG_EXCLUDE
       AND (NOT MAGPIE_ONLY OR child IN_LIST MAGPIE_ONLY))
      add_subdirectory(${child})
    endif()
  endforeach()
endfunction()

# magpie_add_library(<name> SOURCES ... [PUBLIC_LIBS ...] [PRIVATE_LIBS ...])
# A plain C++ library with include/ as its public include dir.
function(magpie_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_LIBS;PRIVATE_LIBS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(${name} PUBLIC ${ARG_PUBLIC_LIBS} PRIVATE ${ARG_PRIVATE_LIBS})
  magpie_warnings(${name})
endfunction()

# magpie_add_executable(<name> SOURCES ... [LIBS ...]) -> <build>/bin/<name>
function(magpie_add_executable name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS})
  magpie_warnings(${name})
endfunction()

# magpie_add_gtest(<name> SOURCES ... [LIBS ...] [TIMEOUT s] [LABELS ...] [RUN_SERIAL])
# One gtest binary in <build>/bin, each TEST registered with ctest at test time. RUN_SERIAL:
# ctest runs its tests with nothing else in parallel (wall-clock-paced multi-process runs).
function(magpie_add_gtest name)
  cmake_parse_arguments(ARG "RUN_SERIAL" "TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  set(serial FALSE)
  if(ARG_RUN_SERIAL)
    set(serial TRUE)
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 120)
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE MAGPIE_SOURCE_DIR="${MAGPIE_SOURCE_DIR}"
                                             MAGPIE_BINARY_DIR="${CMAKE_BINARY_DIR}")
  magpie_warnings(${name})
  # Without labels, no LABELS key: an empty value would vanish and shift RUN_SERIAL into its place.
  if(ARG_LABELS)
    gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST
                         PROPERTIES TIMEOUT ${ARG_TIMEOUT} RUN_SERIAL ${serial} LABELS "${ARG_LABELS}")
  else()
    gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST
                         PROPERTIES TIMEOUT ${ARG_TIMEOUT} RUN_SERIAL ${serial})
  endif()
endfunction()

# magpie_add_benchmark(<name> SOURCES ... [LIBS ...]) -> <build>/bin/<name>
function(magpie_add_benchmark name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} benchmark::benchmark)
  magpie_warnings(${name})
endfunction()

include(GoogleTest)

# magpie_add_component_plugin(<name> SOURCES plugin.cpp [LIBS ...])
# A component plugin: <build>/lib/lib<name>.so, loaded by magpie_container with dlopen. Only the
# MAGPIE_REGISTER_COMPONENT descriptor is exported (hidden visibility for everything else).
function(magpie_add_component_plugin name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_library(${name} MODULE ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} magpie_runtime)
  set_target_properties(${name} PROPERTIES CXX_VISIBILITY_PRESET hidden
                                           VISIBILITY_INLINES_HIDDEN ON)
  magpie_warnings(${name})
  set_property(GLOBAL APPEND PROPERTY MAGPIE_PLUGINS ${name})
endfunction()
