find_package(OpenSSL REQUIRED)  # DDS Security: the enclave checks (libssl-dev, a dependency of libfastrtps-dev)
# The component runtime: Component API, executor, clock, parameters, QoS profiles, plugin loader
# and container. Shared, so the container and every plugin see one copy.
add_library(magpie_runtime SHARED
  src/clock.cpp
  src/log.cpp
  src/parameters.cpp
  src/executor.cpp
  src/qos.cpp
  src/context.cpp
  src/entities.cpp
  src/component.cpp
  src/plugin.cpp
  src/container.cpp
  src/domain.cpp
  src/link_emulation.cpp
  src/guarded_type.cpp
  src/security.cpp
  src/discovery.cpp)
target_include_directories(magpie_runtime PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(magpie_runtime PUBLIC magpie_msgs fastrtps fastcdr Threads::Threads Eigen3::Eigen
                                     PRIVATE magpie_cdr magpie_schemas yaml-cpp OpenSSL::Crypto ${CMAKE_DL_LIBS})
magpie_warnings(magpie_runtime)

magpie_add_executable(magpie_container SOURCES src/container_main.cpp LIBS magpie_runtime)

# Example components: a library (tests construct them directly) and one plugin each.
magpie_add_library(magpie_runtime_examples
  SOURCES examples/heartbeat_talker.cpp examples/heartbeat_listener.cpp
  PUBLIC_LIBS magpie_runtime)
magpie_add_component_plugin(magpie_example_talker SOURCES examples/talker_plugin.cpp
                            LIBS magpie_runtime_examples)
magpie_add_component_plugin(magpie_example_listener SOURCES examples/listener_plugin.cpp
                            LIBS magpie_runtime_examples)
