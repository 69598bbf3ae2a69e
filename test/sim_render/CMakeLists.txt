magpie_add_gtest(magpie_test_sim_render
  SOURCES camera_model_test.cpp renderer_test.cpp render_pool_test.cpp
  LIBS magpie_sim_render)

magpie_add_benchmark(magpie_bench_sim
  SOURCES bench_sim.cpp
  LIBS magpie_sim_render opencv_core opencv_imgproc)
