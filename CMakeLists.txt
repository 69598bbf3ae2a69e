# magpie: decentralized multi-MAV search, pick-up and delivery on Fast DDS.
#
#   cmake -S <src> -B <build> && cmake --build <build>
#
# puts every executable in <build>/bin and every plugin/library in <build>/lib.
cmake_minimum_required(VERSION 3.22)
project(magpie VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

find_program(MAGPIE_CCACHE ccache)
if(MAGPIE_CCACHE)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${MAGPIE_CCACHE})
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(MagpieHelpers)
include(MagpieIdl)
include(MagpieSchemas)

find_package(fastcdr REQUIRED)
find_package(fastrtps 2.9 REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d videoio)
find_package(Ceres REQUIRED)
find_package(octomap REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)
find_package(Threads REQUIRED)

enable_testing()

# Source directory of the project, for tests and tools that read bringup/ files.
set(MAGPIE_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR})

add_subdirectory(idl)
add_subdirectory(components)
add_subdirectory(drivers)
add_subdirectory(sim)
add_subdirectory(eval)
add_subdirectory(bringup)
add_subdirectory(test)
