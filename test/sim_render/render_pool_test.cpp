#include "magpie/sim/render_pool.hpp"

#include <cstring>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "render_test_util.hpp"

namespace magpie {
namespace sim {
namespace {

// Nadir, turned by yaw.
Eigen::Isometry3d DownPose(const Eigen::Vector3d& p_W, double yaw_rad) {
  return render_test::DownPose(p_W, 0.0, yaw_rad);
}
using render_test::SameBytes;

Scene SomeDiscs() {
  Scene scene;
  for (int i = 0; i < 8; ++i) {
    Disc d;
    d.center_W = {-1.0 + 0.3 * i, 0.5 - 0.15 * i, 0.0};
    d.color = i % 2 ? "red" : "blue";
    scene.discs.push_back(d);
  }
  return scene;
}

// Three frames per round, several rounds, with 0, 1 and 3 workers and various band counts:
// always the bytes Renderer::Render gives, each frame counted once.
TEST(RenderPool, FramesEqualRenderWhateverTheThreadsAndBands) {
  const CameraModel cam = CameraModel::Default(320, 240);
  const RenderOptions options;
  Renderer reference(cam, options);
  const Scene scene = SomeDiscs();
  for (int workers : {0, 1, 3}) {
    for (int bands : {1, 4, 7}) {
      RenderPool pool(cam, options, workers, bands);
      EXPECT_EQ(pool.workers(), workers);
      EXPECT_EQ(pool.bands_per_frame(), bands == 7 ? 5 : bands);  // 240 rows: 48-row bands
      std::vector<cv::Mat> buffers;
      for (int a = 0; a < 3; ++a)
        buffers.emplace_back(cam.height, cam.width, CV_8UC3, cv::Scalar::all(1));
      for (int round = 0; round < 3; ++round) {
        std::vector<RenderPool::Frame> frames;
        for (int a = 0; a < 3; ++a) {
          RenderPool::Frame f;
          f.T_WC = DownPose({0.1 * a, 0.2 * round, 2.0 + a}, 0.3 * a + 0.1 * round);
          f.seed = 100 * round + a;
          f.image = buffers[a];  // a view: the pool writes into the caller's buffer
          f.gripper_retraction_m = 0.01 * a;
          frames.push_back(f);
        }
        pool.Start(scene, frames);
        EXPECT_TRUE(pool.pending());
        pool.Finish();
        EXPECT_FALSE(pool.pending());
        for (int a = 0; a < 3; ++a) {
          cv::Mat expected;
          ASSERT_TRUE(reference.Render(frames[a].T_WC, scene, frames[a].seed, &expected,
                                       frames[a].gripper_retraction_m));
          EXPECT_TRUE(SameBytes(expected, buffers[a]))
              << workers << " workers, " << bands << " bands, round " << round << ", frame " << a;
        }
      }
      EXPECT_EQ(pool.counters().frames_rendered, 9u);
      EXPECT_EQ(pool.frames_skipped(), 0u);
    }
  }
}

TEST(RenderPool, StartFinishesThePendingRoundAndDestructorWaits) {
  const CameraModel cam = CameraModel::Default(320, 240);
  cv::Mat first(cam.height, cam.width, CV_8UC3, cv::Scalar::all(0));
  cv::Mat second(cam.height, cam.width, CV_8UC3, cv::Scalar::all(0));
  {
    RenderPool pool(cam, RenderOptions{}, 2, 4);
    pool.Start(SomeDiscs(), {{DownPose({0, 0, 3}, 0.0), 1, first, 0.0}});
    pool.Start(SomeDiscs(), {{DownPose({0, 0, 3}, 0.5), 2, second, 0.0}});  // finishes `first`
  }  // the destructor finishes `second`
  Renderer reference(cam, RenderOptions{});
  cv::Mat expected;
  reference.Render(DownPose({0, 0, 3}, 0.0), SomeDiscs(), 1, &expected);
  EXPECT_TRUE(SameBytes(expected, first));
  reference.Render(DownPose({0, 0, 3}, 0.5), SomeDiscs(), 2, &expected);
  EXPECT_TRUE(SameBytes(expected, second));
}

TEST(RenderPool, WrongImageIsSkippedAndCountedAndBadCountsThrow) {
  const CameraModel cam = CameraModel::Default(320, 240);
  RenderPool pool(cam, RenderOptions{}, 1, 2);
  cv::Mat small(10, 10, CV_8UC3, cv::Scalar::all(5));
  cv::Mat gray(cam.height, cam.width, CV_8UC1, cv::Scalar::all(5));
  pool.Start(Scene{},
             {{DownPose({0, 0, 3}, 0.0), 1, small, 0.0}, {DownPose({0, 0, 3}, 0.0), 1, gray, 0.0}});
  pool.Finish();
  EXPECT_EQ(pool.frames_skipped(), 2u);
  EXPECT_EQ(pool.counters().frames_rendered, 0u);
  EXPECT_EQ(cv::countNonZero(small.reshape(1) != 5), 0);  // never reallocated or written
  EXPECT_EQ(small.rows, 10);
  pool.Finish();  // nothing pending: no-op
  EXPECT_THROW(RenderPool(cam, RenderOptions{}, -1, 4), std::invalid_argument);
  EXPECT_THROW(RenderPool(cam, RenderOptions{}, 1, 0), std::invalid_argument);
  EXPECT_THROW(RenderPool(cam, RenderOptions{}, 1, 241), std::invalid_argument);
  RenderOptions bad;
  bad.noise_sigma = -1.0;
  EXPECT_THROW(RenderPool(cam, bad, 1, 4), std::invalid_argument);
}

}  // namespace
}  // namespace sim
}  // namespace magpie
