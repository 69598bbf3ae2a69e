magpie_add_gtest(magpie_test_object_detection
  SOURCES object_detection_test.cpp
  LIBS magpie_object_detection_component magpie_sim_render magpie_sim_world
  TIMEOUT 60)

# The three adapters (object_detection, object_tracking, gripper) behind the simulator.
if(TARGET magpie_sim_bridge AND TARGET magpie_object_tracking_component
   AND TARGET magpie_gripper_component)
  magpie_add_gtest(magpie_test_adapters_sim
    SOURCES sim_pipeline_test.cpp
    LIBS magpie_object_detection_component magpie_object_tracking_component
         magpie_gripper_component magpie_sim_bridge
    TIMEOUT 120)
endif()
