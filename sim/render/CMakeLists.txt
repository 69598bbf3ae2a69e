# magpie_sim_render: camera model and fast renderer of the downward RGB camera (pure library).
magpie_add_library(magpie_sim_render
  SOURCES src/camera_model.cpp src/renderer.cpp src/render_pool.cpp
  PUBLIC_LIBS Eigen3::Eigen opencv_core Threads::Threads
  PRIVATE_LIBS)

magpie_add_executable(magpie_render_demo
  SOURCES tools/render_demo.cpp
  LIBS magpie_sim_render opencv_core opencv_imgcodecs)
