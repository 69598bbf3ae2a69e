# magpie_perception: colour-blob detection, inverse projection, multi-object tracking.
# Pure library (Eigen, OpenCV, yaml-cpp); no DDS.
magpie_add_library(magpie_perception
  SOURCES
    src/camera_model.cpp
    src/color_table.cpp
    src/detector.cpp
    src/hungarian.cpp
    src/image_view.cpp
    src/inverse_projection.cpp
    src/tracker.cpp
  PUBLIC_LIBS Eigen3::Eigen ${OpenCV_LIBS}
  PRIVATE_LIBS yaml-cpp)
target_include_directories(magpie_perception PUBLIC ${OpenCV_INCLUDE_DIRS})

magpie_add_executable(magpie_tune_colors
  SOURCES tools/tune_colors.cpp
  LIBS magpie_perception yaml-cpp ${OpenCV_LIBS})

# The evaluation renders frames with the simulator's camera renderer (sim/render).
if(EXISTS ${MAGPIE_SOURCE_DIR}/sim/render/CMakeLists.txt)
  magpie_add_executable(magpie_eval_detection
    SOURCES tools/eval_detection.cpp
    LIBS magpie_perception magpie_sim_render magpie_common yaml-cpp ${OpenCV_LIBS})
  target_compile_definitions(magpie_eval_detection PRIVATE
                             MAGPIE_SOURCE_DIR="${MAGPIE_SOURCE_DIR}")
  # --mount/--true-mount: object_detection's mount convention (perception::CameraMountT_BC).
  target_include_directories(magpie_eval_detection PRIVATE
                             ${MAGPIE_SOURCE_DIR}/components/object_detection/include)
endif()
