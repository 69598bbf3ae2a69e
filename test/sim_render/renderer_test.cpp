#include "magpie/sim/renderer.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "render_test_util.hpp"

namespace magpie {
namespace sim {
namespace {

using render_test::DownPose;
using render_test::SameBytes;

// Flat black ground, no noise, no vignetting, no gripper: pixel values encode coverage.
RenderOptions GeometryOptions() {
  RenderOptions o;
  o.noise_sigma = 0.0;
  o.vignetting_strength = 0.0;
  o.ground_contrast = 0.0;
  o.ground_color = "black";
  o.gripper_visible = false;
  return o;
}

struct Moments {
  double area = 0.0;
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
};

// Coverage-weighted moments of a white object on black ground from the green channel.
Moments CoverageMoments(const cv::Mat& rgb) {
  const double ground = std::lround(0.04 * 255.0);
  const double object = 0.92 * 255.0;
  Moments m;
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  for (int v = 0; v < rgb.rows; ++v) {
    for (int u = 0; u < rgb.cols; ++u) {
      const double a = (rgb.at<cv::Vec3b>(v, u)[1] - ground) / (object - ground);
      if (a <= 0.0) continue;
      m.area += a;
      sum += a * Eigen::Vector2d(u, v);
    }
  }
  m.centroid = sum / m.area;
  return m;
}

// Exact image-region moments of a disc: integrate over the disc in polar coordinates, each
// sample weighted by the image-area element |det d(u,v)/d(rho,phi)| (numerical Jacobian).
Moments ExactDiscMoments(const CameraModel& cam, const Eigen::Isometry3d& T_WC, const Disc& disc) {
  const Eigen::Isometry3d T_CW = T_WC.inverse();
  const Eigen::Vector3d n = disc.normal_W.normalized();
  const Eigen::Vector3d e1 = n.unitOrthogonal();
  const Eigen::Vector3d e2 = n.cross(e1);
  const double radius = 0.5 * disc.diameter_m;
  auto pixel = [&](double rho, double phi) {
    const Eigen::Vector3d p_W = disc.center_W + rho * (std::cos(phi) * e1 + std::sin(phi) * e2);
    return *cam.Project(T_CW * p_W);
  };
  const int nr = 120;
  const int nphi = 240;
  const double dr = radius / nr;
  const double dphi = 2.0 * M_PI / nphi;
  Moments m;
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  for (int i = 0; i < nr; ++i) {
    const double rho = (i + 0.5) * dr;
    for (int k = 0; k < nphi; ++k) {
      const double phi = (k + 0.5) * dphi;
      const double h = 1e-6;
      const Eigen::Vector2d d_rho = (pixel(rho + h, phi) - pixel(rho - h, phi)) / (2 * h);
      const Eigen::Vector2d d_phi = (pixel(rho, phi + h) - pixel(rho, phi - h)) / (2 * h);
      const double da = std::abs(d_rho.x() * d_phi.y() - d_rho.y() * d_phi.x()) * dr * dphi;
      m.area += da;
      sum += da * pixel(rho, phi);
    }
  }
  m.centroid = sum / m.area;
  return m;
}

// project_tol_px: allowed distance between the mask centroid and Project(center); the region
// centroid of a circle seen obliquely is not the image of its centre (shift ~ f (R/Z)^2 tan).
void ExpectDiscGeometry(Renderer& renderer, const Eigen::Isometry3d& T_WC, const Disc& disc,
                        const char* what, double project_tol_px = 0.1) {
  const CameraModel& cam = renderer.camera();
  Scene scene;
  scene.discs.push_back(disc);
  cv::Mat rgb;
  ASSERT_TRUE(renderer.Render(T_WC, scene, 7, &rgb));
  const Moments got = CoverageMoments(rgb);
  const Moments want = ExactDiscMoments(cam, T_WC, disc);
  const auto centre = cam.Project(T_WC.inverse() * disc.center_W);
  ASSERT_TRUE(centre.has_value());
  // The mask centroid is the exact region centroid to a few hundredths of a pixel ...
  EXPECT_LT((got.centroid - want.centroid).norm(), 0.02)
      << what << ": rendered " << got.centroid.transpose() << " exact "
      << want.centroid.transpose();
  EXPECT_NEAR(got.area / want.area, 1.0, 0.004) << what;
  // ... and the projected centre within a small tolerance (perspective and distortion shift
  // the region centroid from the image of the centre by a few hundredths of a pixel here).
  std::printf("%-22s centroid - exact %.4f px, centroid - Project(center) %.4f px, area %.5f\n",
              what, (got.centroid - want.centroid).norm(), (got.centroid - *centre).norm(),
              got.area / want.area);
  EXPECT_LT((got.centroid - *centre).norm(), project_tol_px)
      << what << ": rendered " << got.centroid.transpose() << " Project(center) "
      << centre->transpose();
}

TEST(Renderer, DiscCentroidMatchesProjectionNadir) {
  Renderer renderer(CameraModel::Default(), GeometryOptions());
  const Eigen::Isometry3d T_WC = DownPose({0.0, 0.0, 5.0});
  Disc disc;
  disc.color = "white";
  disc.center_W = {0.013, -0.021, 0.0};  // near the centre
  ExpectDiscGeometry(renderer, T_WC, disc, "nadir centre");
  disc.center_W = {3.1, -2.2, 0.0};  // towards a corner, where the distortion is strongest
  ExpectDiscGeometry(renderer, T_WC, disc, "nadir corner");
}

TEST(Renderer, DiscCentroidMatchesProjectionTilted15Deg) {
  Renderer renderer(CameraModel::Default(), GeometryOptions());
  const Eigen::Isometry3d T_WC = DownPose({0.2, -0.1, 5.0}, 15.0 * M_PI / 180.0, 0.3);
  Disc disc;
  disc.color = "white";
  disc.center_W = {0.5, -1.5, 0.0};
  ExpectDiscGeometry(renderer, T_WC, disc, "tilt 15");
  disc.center_W = {-2.4, -2.4, 0.0};
  ExpectDiscGeometry(renderer, T_WC, disc, "tilt 15 off-axis");
  // A carried disc, lifted and itself tilted, 1.1 m from the camera: the oblique view shifts the
  // region centroid ~1.4 px from Project(center); the exact region moments still match.
  disc.center_W = {0.25, -0.2, 3.9};
  disc.normal_W = {0.2, 0.1, 1.0};
  ExpectDiscGeometry(renderer, T_WC, disc, "lifted tilted disc", 2.0);
}

TEST(Renderer, DiscCentroidAtHighResolution) {
  Renderer renderer(CameraModel::Default(2048, 1536), GeometryOptions());
  Disc disc;
  disc.color = "white";
  disc.center_W = {1.7, 1.1, 0.0};
  // Same metric tolerance as at 1024 px: 0.2 px here.
  ExpectDiscGeometry(renderer, DownPose({0.0, 0.0, 5.0}, 0.26), disc, "2048 tilt", 0.2);
}

TEST(Renderer, SameSeedGivesIdenticalBytes) {
  const CameraModel cam = CameraModel::Default();
  Scene scene;
  Disc disc;
  disc.center_W = {0.4, 0.3, 0.0};
  scene.discs.push_back(disc);
  Distractor tri;
  tri.kind = Distractor::kTriangle;
  tri.center_W = {-0.5, 0.2, 0.0};
  scene.distractors.push_back(tri);
  Renderer a(cam, RenderOptions{});
  Renderer b(cam, RenderOptions{});
  const Eigen::Isometry3d T_WC = DownPose({1.0, 2.0, 4.0}, 0.1, 0.7);
  cv::Mat img_a;
  cv::Mat img_b;
  cv::Mat img_c;
  ASSERT_TRUE(a.Render(T_WC, scene, 42, &img_a));
  ASSERT_TRUE(b.Render(T_WC, scene, 42, &img_b));
  ASSERT_TRUE(a.Render(T_WC, scene, 42, &img_c));
  ASSERT_EQ(img_a.total() * img_a.elemSize(), img_b.total() * img_b.elemSize());
  EXPECT_EQ(std::memcmp(img_a.data, img_b.data, img_a.total() * img_a.elemSize()), 0);
  EXPECT_EQ(std::memcmp(img_a.data, img_c.data, img_a.total() * img_a.elemSize()), 0);
}

// A busy scene for byte comparisons: discs (one lifted and tilted) and all distractor kinds
// spread over the view, several crossing the band borders used below.
Scene BusyScene() {
  Scene scene;
  const char* colors[] = {"red", "green", "blue", "yellow", "orange", "white"};
  for (int i = 0; i < 12; ++i) {
    Disc d;
    d.center_W = {-2.5 + 0.45 * i, -1.6 + 0.29 * i, 0.0};
    d.color = colors[i % 6];
    scene.discs.push_back(d);
  }
  Disc carried;  // lifted and tilted
  carried.center_W = {1.0, 2.0 - 0.1, 2.9};
  carried.normal_W = Eigen::Vector3d(0.2, 0.1, 1.0).normalized();
  scene.discs.push_back(carried);
  for (int k = 0; k < 4; ++k) {
    Distractor d;
    d.kind = static_cast<Distractor::Kind>(k);
    d.center_W = {-1.5 + 1.0 * k, 0.6 - 0.5 * k, 0.0};
    d.size_m = 0.35;
    d.aspect = k == Distractor::kStripe ? 0.1 : 0.5;
    d.yaw_rad = 0.4 * k;
    scene.distractors.push_back(d);
  }
  return scene;
}

TEST(Renderer, EverySimdLevelGivesTheSameBytes) {
  // Nadir, yawed and tilted, near and far (coarse mip levels), the horizon in view, and the
  // 2048 px camera; the gripper at two retractions.
  struct Case {
    Eigen::Isometry3d T_WC;
    int width;
    double retraction;
  };
  const std::vector<Case> cases = {
      {DownPose({1.0, 2.0, 3.0}), 1024, 0.0},
      {DownPose({1.0, 2.0, 5.0}, 0.15, 0.7), 1024, 0.02},
      {DownPose({-3.0, 7.0, 40.0}, 0.3, 2.1), 1024, 0.0},
      {DownPose({0.0, 0.0, 3.0}, 80.0 * M_PI / 180.0, 0.3), 1024, 0.0},
      {DownPose({1.0, 2.0, 6.0}, 0.05, -1.2), 2048, 0.0},
  };
  // (On a CPU without AVX2 / AVX-512 the wider levels fall back and the test is trivially true;
  // the machines this project runs on have both.)
  RenderOptions sse2_options;
  sse2_options.max_simd = RenderOptions::Simd::kSse2;
  RenderOptions avx2_options;
  avx2_options.max_simd = RenderOptions::Simd::kAvx2;
  for (size_t i = 0; i < cases.size(); ++i) {
    const CameraModel cam = CameraModel::Default(cases[i].width, cases[i].width * 3 / 4);
    Renderer widest(cam, RenderOptions{});
    Renderer avx2(cam, avx2_options);
    Renderer sse2(cam, sse2_options);
    cv::Mat a;
    cv::Mat b;
    cv::Mat c;
    ASSERT_TRUE(widest.Render(cases[i].T_WC, BusyScene(), 7 + i, &a, cases[i].retraction));
    ASSERT_TRUE(avx2.Render(cases[i].T_WC, BusyScene(), 7 + i, &b, cases[i].retraction));
    ASSERT_TRUE(sse2.Render(cases[i].T_WC, BusyScene(), 7 + i, &c, cases[i].retraction));
    EXPECT_TRUE(SameBytes(a, c)) << "case " << i;
    EXPECT_TRUE(SameBytes(b, c)) << "case " << i;
  }
}

TEST(Renderer, BandsGiveTheSameBytesAsTheWholeFrame) {
  const CameraModel cam = CameraModel::Default();
  const Scene scene = BusyScene();
  for (const Eigen::Isometry3d& T_WC :
       {DownPose({1.0, 2.0, 3.0}, 0.1, 0.7), DownPose({0.0, 0.0, 3.0}, 80.0 * M_PI / 180.0)}) {
    Renderer whole(cam, RenderOptions{});
    cv::Mat expected;
    ASSERT_TRUE(whole.Render(T_WC, scene, 3, &expected, 0.01));
    // Band borders inside node cells and at them, a one-row band, rendered out of order by two
    // renderers into a frame that starts out grey.
    const std::vector<std::pair<int, int>> bands = {{377, 600}, {0, 1},     {1, 100},
                                                    {100, 112}, {600, 768}, {112, 377}};
    Renderer r0(cam, RenderOptions{});
    Renderer r1(cam, RenderOptions{});
    cv::Mat banded(cam.height, cam.width, CV_8UC3, cv::Scalar::all(128));
    for (size_t k = 0; k < bands.size(); ++k) {
      Renderer& r = k % 2 == 0 ? r0 : r1;
      ASSERT_TRUE(r.RenderRows(T_WC, scene, 3, &banded, 0.01, bands[k].first, bands[k].second));
    }
    EXPECT_TRUE(SameBytes(expected, banded));
    // The frame counts once, in the band holding row 0 (rendered by r1).
    EXPECT_EQ(r0.counters().frames_rendered + r1.counters().frames_rendered, 1u);
  }
  // A band leaves the other rows alone.
  Renderer r(cam, RenderOptions{});
  cv::Mat part(cam.height, cam.width, CV_8UC3, cv::Scalar::all(128));
  ASSERT_TRUE(r.RenderRows(DownPose({0.0, 0.0, 4.0}), scene, 1, &part, 0.0, 200, 300));
  EXPECT_EQ(cv::countNonZero(part.rowRange(0, 200).reshape(1) != 128), 0);
  EXPECT_EQ(cv::countNonZero(part.rowRange(300, cam.height).reshape(1) != 128), 0);
  EXPECT_GT(cv::countNonZero(part.rowRange(200, 300).reshape(1) != 128), 0);
}

TEST(Renderer, ObjectsAtTheImageBorderAreNotCulled) {
  // A disc slid out across each image border (barrel distortion, tilted view): whenever some
  // point of its rim projects into the image, the frame differs from the empty frame.
  const CameraModel cam = CameraModel::Default(320, 240);
  RenderOptions opt = GeometryOptions();
  Renderer renderer(cam, opt);
  const Eigen::Isometry3d T_WC = DownPose({0.0, 0.0, 2.0}, 0.2, 0.3);
  cv::Mat empty;
  ASSERT_TRUE(renderer.Render(T_WC, Scene{}, 1, &empty));
  int checked = 0;
  for (const Eigen::Vector2d& dir : {Eigen::Vector2d(1, 0), Eigen::Vector2d(-1, 0),
                                     Eigen::Vector2d(0, 1), Eigen::Vector2d(0, -1)}) {
    for (double s = 1.0; s < 4.0; s += 0.01) {
      Disc disc;
      disc.diameter_m = 0.1;
      disc.center_W = {s * dir.x(), s * dir.y(), 0.0};
      disc.color = "white";
      bool rim_in_view = false;
      for (int k = 0; k < 64 && !rim_in_view; ++k) {
        const double a = 2.0 * M_PI * k / 64.0;
        const Eigen::Vector3d p_W =
            disc.center_W + 0.05 * Eigen::Vector3d(std::cos(a), std::sin(a), 0);
        const auto uv = cam.Project(T_WC.inverse() * p_W);
        rim_in_view = uv && uv->x() >= 0.0 && uv->x() <= cam.width - 1.0 && uv->y() >= 0.0 &&
                      uv->y() <= cam.height - 1.0;
      }
      if (!rim_in_view) continue;
      Scene scene;
      scene.discs.push_back(disc);
      cv::Mat rgb;
      ASSERT_TRUE(renderer.Render(T_WC, scene, 1, &rgb));
      EXPECT_FALSE(SameBytes(rgb, empty)) << "disc at " << disc.center_W.transpose();
      ++checked;
    }
  }
  EXPECT_GT(checked, 100);
}

TEST(Renderer, BadBandIsRejectedAndCounted) {
  const CameraModel cam = CameraModel::Default(320, 240);
  Renderer r(cam, RenderOptions{});
  cv::Mat rgb(cam.height, cam.width, CV_8UC3, cv::Scalar::all(9));
  const Eigen::Isometry3d T_WC = DownPose({0.0, 0.0, 4.0});
  EXPECT_FALSE(r.RenderRows(T_WC, Scene{}, 1, &rgb, 0.0, -1, 10));
  EXPECT_FALSE(r.RenderRows(T_WC, Scene{}, 1, &rgb, 0.0, 10, 241));
  EXPECT_FALSE(r.RenderRows(T_WC, Scene{}, 1, &rgb, 0.0, 10, 10));
  EXPECT_EQ(r.counters().frames_rejected, 3u);
  EXPECT_EQ(r.counters().frames_rendered, 0u);
  EXPECT_EQ(cv::countNonZero(rgb.reshape(1) != 9), 0);
}

TEST(Renderer, DifferentSeedGivesDifferentNoiseOfTheRightSize) {
  const CameraModel cam = CameraModel::Default();
  RenderOptions opt;
  opt.noise_sigma = 3.0;
  opt.gripper_visible = false;
  Renderer renderer(cam, opt);
  const Eigen::Isometry3d T_WC = DownPose({0.0, 0.0, 5.0});
  cv::Mat a;
  cv::Mat b;
  ASSERT_TRUE(renderer.Render(T_WC, Scene{}, 1, &a));
  ASSERT_TRUE(renderer.Render(T_WC, Scene{}, 2, &b));
  double sum2 = 0.0;
  double n = 0.0;
  int differ = 0;
  for (size_t i = 0; i < a.total() * 3; ++i) {
    const int pa = a.data[i];
    const int pb = b.data[i];
    differ += pa != pb;
    if (pa > 20 && pa < 235 && pb > 20 && pb < 235) {
      sum2 += (pa - pb) * (pa - pb);
      n += 1.0;
    }
  }
  EXPECT_GT(differ, static_cast<int>(a.total() * 3 / 2));
  // Difference of two independent noise samples: std = sqrt(2) sigma (rounding adds ~1/12).
  const double std_diff = std::sqrt(sum2 / n);
  EXPECT_NEAR(std_diff, std::sqrt(2.0 * (9.0 + 1.0 / 12.0)), 0.15);
}

TEST(Renderer, WritesOnlyInsideTheImage) {
  const CameraModel cam = CameraModel::Default();
  cv::Mat big(cam.height + 20, cam.width + 30, CV_8UC3, cv::Scalar(0xAB, 0xAB, 0xAB));
  cv::Mat roi = big(cv::Rect(10, 7, cam.width, cam.height));
  Scene scene;
  // Discs straddling every border and one covering the camera's whole view.
  for (const Eigen::Vector3d& c : {Eigen::Vector3d(5.2, 0.0, 0.0), Eigen::Vector3d(-5.1, 0.0, 0.0),
                                   Eigen::Vector3d(0.0, 3.8, 0.0), Eigen::Vector3d(0.0, -3.9, 0.0),
                                   Eigen::Vector3d(0.0, 0.0, 4.9)}) {
    Disc d;
    d.center_W = c;
    d.diameter_m = c.z() > 0.0 ? 3.0 : 0.8;
    scene.discs.push_back(d);
  }
  Renderer renderer(cam, RenderOptions{});
  cv::Mat* target = &roi;
  const uchar* before = roi.data;
  ASSERT_TRUE(renderer.Render(DownPose({0.0, 0.0, 5.0}, 0.05), scene, 3, target));
  EXPECT_EQ(roi.data, before) << "the ROI must not be reallocated";
  int outside_changed = 0;
  for (int v = 0; v < big.rows; ++v) {
    for (int u = 0; u < big.cols; ++u) {
      const bool inside = u >= 10 && u < 10 + cam.width && v >= 7 && v < 7 + cam.height;
      if (inside) continue;
      const cv::Vec3b p = big.at<cv::Vec3b>(v, u);
      outside_changed += p != cv::Vec3b(0xAB, 0xAB, 0xAB);
    }
  }
  EXPECT_EQ(outside_changed, 0);
  // Every image row was written (the 0xAB fill survives nowhere in a whole row).
  for (int v = 0; v < roi.rows; ++v) {
    int untouched = 0;
    for (int u = 0; u < roi.cols; ++u)
      untouched += roi.at<cv::Vec3b>(v, u) == cv::Vec3b(0xAB, 0xAB, 0xAB);
    ASSERT_LT(untouched, roi.cols / 10) << "row " << v;
  }
}

TEST(Renderer, GroundIsStableInWorldCoordinates) {
  // Pinhole, nadir: moving the camera by 64 px worth of ground shifts the image by 64 px.
  CameraModel cam;
  cam.width = 640;
  cam.height = 480;
  cam.fx = cam.fy = 512.0;
  cam.cx = 320.0;
  cam.cy = 240.0;
  RenderOptions opt;
  opt.noise_sigma = 0.0;
  opt.vignetting_strength = 0.0;
  opt.gripper_visible = false;
  opt.ground_texel_m = 0.01;  // 1 texel ~ 1 px at 5 m: level 0, no mip switch
  Renderer renderer(cam, opt);
  const double step_m = 64.0 * 5.0 / 512.0;
  cv::Mat a;
  cv::Mat b;
  ASSERT_TRUE(renderer.Render(DownPose({0.1234, 0.0, 5.0}), Scene{}, 1, &a));
  ASSERT_TRUE(renderer.Render(DownPose({0.1234 + step_m, 0.0, 5.0}), Scene{}, 1, &b));
  int same = 0;
  int total = 0;
  for (int v = 0; v < cam.height; ++v) {
    for (int u = 0; u + 64 < cam.width; ++u) {
      same += a.at<cv::Vec3b>(v, u + 64) == b.at<cv::Vec3b>(v, u);
      ++total;
    }
  }
  EXPECT_GT(same, 0.98 * total);
  // And the ground is not uniform: a textured plane.
  cv::Scalar mean;
  cv::Scalar stddev;
  cv::meanStdDev(a, mean, stddev);
  EXPECT_GT(stddev[1], 8.0);
  EXPECT_LT(stddev[1], 80.0);
}

// The ground texture is placed by interpolating exact ground points at a 16 px node grid; the
// worst case (low, tilted, image corners where the distortion curves most) stays below 0.15 px.
// Objects (discs, distractors, gripper) are exact per pixel and do not use this interpolation.
TEST(Renderer, GroundInterpolationErrorIsBelowPointFifteenPixel) {
  const CameraModel cam = CameraModel::Default();
  Renderer renderer(cam, GeometryOptions());
  const Eigen::Isometry3d T_WC = DownPose({0.0, 0.0, 2.0}, 15.0 * M_PI / 180.0, 0.4);
  double worst_px = 0.0;
  for (double v = 0.5; v < cam.height; v += 7.3) {
    for (double u = 0.5; u < cam.width; u += 5.9) {
      Eigen::Vector2d exact;
      Eigen::Vector2d approx;
      Eigen::Vector2d next;
      ASSERT_TRUE(renderer.GroundPointAtPixel(T_WC, u, v, false, &exact));
      ASSERT_TRUE(renderer.GroundPointAtPixel(T_WC, u, v, true, &approx));
      ASSERT_TRUE(renderer.GroundPointAtPixel(T_WC, u + 1.0, v, false, &next));
      worst_px = std::max(worst_px, (approx - exact).norm() / (next - exact).norm());
    }
  }
  EXPECT_LT(worst_px, 0.15);
  std::printf("worst ground interpolation error %.4f px\n", worst_px);
}

TEST(Renderer, VignettingAndExposureFollowTheModel) {
  const CameraModel cam = CameraModel::Default();
  RenderOptions opt = GeometryOptions();
  opt.ground_color = "white";
  opt.vignetting_strength = 0.4;
  opt.exposure_gain = 0.8;
  Renderer renderer(cam, opt);
  cv::Mat rgb;
  ASSERT_TRUE(renderer.Render(DownPose({0.0, 0.0, 5.0}), Scene{}, 1, &rgb));
  const double white = std::lround(0.92 * 255.0);
  const int uc = static_cast<int>(std::lround(cam.cx));
  const int vc = static_cast<int>(std::lround(cam.cy));
  EXPECT_NEAR(rgb.at<cv::Vec3b>(vc, uc)[0], white * 0.8, 1.0);
  // Corner pixel (0, 0): rho^2 = distance^2 to the principal point / farthest corner distance^2.
  double far2 = 0.0;
  for (double cu : {-0.5, cam.width - 0.5}) {
    for (double cv_ : {-0.5, cam.height - 0.5}) {
      far2 = std::max(far2, (cu - cam.cx) * (cu - cam.cx) + (cv_ - cam.cy) * (cv_ - cam.cy));
    }
  }
  for (const auto& px : {Eigen::Vector2i(0, 0), Eigen::Vector2i(cam.width - 1, cam.height - 1),
                         Eigen::Vector2i(300, 700)}) {
    const double rho2 =
        ((px.x() - cam.cx) * (px.x() - cam.cx) + (px.y() - cam.cy) * (px.y() - cam.cy)) / far2;
    EXPECT_NEAR(rgb.at<cv::Vec3b>(px.y(), px.x())[1], white * 0.8 * (1.0 - 0.4 * rho2), 1.5)
        << px.transpose();
  }
}

TEST(Renderer, ColoursComeFromTheTable) {
  const CameraModel cam = CameraModel::Default();
  Renderer renderer(cam, GeometryOptions());
  Scene scene;
  const char* names[] = {"red", "green", "blue", "yellow", "orange"};
  for (int i = 0; i < 5; ++i) {
    Disc d;
    d.center_W = {-1.6 + 0.8 * i, 0.0, 0.0};
    d.diameter_m = 0.4;
    d.color = names[i];
    scene.discs.push_back(d);
  }
  cv::Mat rgb;
  const Eigen::Isometry3d T_WC = DownPose({0.0, 0.0, 5.0});
  ASSERT_TRUE(renderer.Render(T_WC, scene, 1, &rgb));
  for (int i = 0; i < 5; ++i) {
    const auto uv = cam.Project(T_WC.inverse() * scene.discs[i].center_W);
    ASSERT_TRUE(uv.has_value());
    Eigen::Vector3d refl;
    ASSERT_TRUE(LookupColor(names[i], &refl));
    const cv::Vec3b p = rgb.at<cv::Vec3b>(static_cast<int>(std::lround(uv->y())),
                                          static_cast<int>(std::lround(uv->x())));
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(p[c], 255.0 * refl[c], 1.0) << names[i] << " " << c;
  }
  Eigen::Vector3d unused;
  EXPECT_FALSE(LookupColor("purple-ish", &unused));
  EXPECT_GE(ColorTable().size(), 10u);
}

TEST(Renderer, DistractorShapesHaveTheirArea) {
  const CameraModel cam = CameraModel::Default();
  Renderer renderer(cam, GeometryOptions());
  const Eigen::Isometry3d T_WC = DownPose({0.0, 0.0, 4.0});
  // Near the optical axis the ground scale is ~ fx / Z px per metre (distortion ~1 % here).
  const double px_per_m = cam.fx / 4.0;
  struct Case {
    Distractor::Kind kind;
    double area_m2;
  };
  for (const Case& c :
       {Case{Distractor::kSquare, 0.3 * 0.3}, Case{Distractor::kRectangle, 0.3 * 0.15},
        Case{Distractor::kTriangle, std::sqrt(3.0) / 4.0 * 0.3 * 0.3},
        Case{Distractor::kStripe, 0.3 * 0.03}}) {
    Scene scene;
    Distractor d;
    d.kind = c.kind;
    d.size_m = 0.3;
    d.aspect = c.kind == Distractor::kStripe ? 0.1 : 0.5;
    d.yaw_rad = 0.35;
    d.color = "white";
    scene.distractors.push_back(d);
    cv::Mat rgb;
    ASSERT_TRUE(renderer.Render(T_WC, scene, 1, &rgb));
    const Moments m = CoverageMoments(rgb);
    EXPECT_NEAR(m.area / (c.area_m2 * px_per_m * px_per_m), 1.0, 0.03) << c.kind;
    const auto centre = cam.Project(T_WC.inverse() * d.center_W);
    // Triangle: the region centroid is the centroid, which is center_W by definition.
    EXPECT_LT((m.centroid - *centre).norm(), 0.1) << c.kind;
  }
}

TEST(Renderer, GripperAppearsWhereItsGeometryProjects) {
  const CameraModel cam = CameraModel::Default();
  RenderOptions with = GeometryOptions();
  with.ground_color = "white";
  with.gripper_visible = true;
  RenderOptions without = with;
  without.gripper_visible = false;
  Renderer r_with(cam, with);
  Renderer r_without(cam, without);
  cv::Mat a;
  cv::Mat b;
  const Eigen::Isometry3d T_WC = DownPose({0.0, 0.0, 5.0});
  ASSERT_TRUE(r_with.Render(T_WC, Scene{}, 1, &a));
  ASSERT_TRUE(r_without.Render(T_WC, Scene{}, 1, &b));
  const GripperGeometry& g = with.gripper;
  const Eigen::Vector3d axis = g.axis_C.normalized();
  const Eigen::Vector3d face = g.magnet_face_C;
  const auto uv = cam.Project(face);
  ASSERT_TRUE(uv.has_value());
  ASSERT_GT(uv->y(), cam.height / 2.0);
  ASSERT_LT(uv->y(), cam.height);
  const cv::Vec3b p = a.at<cv::Vec3b>(static_cast<int>(uv->y()), static_cast<int>(uv->x()));
  Eigen::Vector3d metal;
  LookupColor("metal", &metal);
  // Magnet face, shaded by the cosine between its normal and the viewing ray.
  const double shade = 0.45 + 0.55 * std::abs(axis.dot(face.normalized()));
  EXPECT_NEAR(p[0], 255.0 * metal.x() * shade, 1.5);
  // The shaft (dark grey) above the magnet, towards the bottom border.
  const Eigen::Vector3d shaft_mid = face - (g.magnet_height_m + 0.5 * g.shaft_length_m) * axis;
  const auto shaft_uv = cam.Project(shaft_mid);
  ASSERT_TRUE(shaft_uv.has_value());
  if (shaft_uv->y() < cam.height) {
    EXPECT_LT(a.at<cv::Vec3b>(static_cast<int>(shaft_uv->y()), static_cast<int>(shaft_uv->x()))[0],
              100);
  }
  // Retracting the shaft moves the magnet up (towards the camera): it grows in the image and
  // the face pixel moves towards the bottom; the cached image for 0 is unchanged afterwards.
  cv::Mat c;
  ASSERT_TRUE(r_with.Render(T_WC, Scene{}, 1, &c, 0.05));
  const auto uv_retracted = cam.Project(face - 0.05 * axis);
  ASSERT_TRUE(uv_retracted.has_value());
  EXPECT_GT(uv_retracted->y(), uv->y());
  EXPECT_NEAR(
      c.at<cv::Vec3b>(static_cast<int>(uv_retracted->y()), static_cast<int>(uv_retracted->x()))[0],
      255.0 * metal.x() * (0.45 + 0.55 * std::abs(axis.dot((face - 0.05 * axis).normalized()))),
      1.5);
  EXPECT_FALSE(std::equal(a.ptr(0), a.ptr(cam.height - 1) + 3 * cam.width, c.ptr(0)));
  cv::Mat again;
  ASSERT_TRUE(r_with.Render(T_WC, Scene{}, 1, &again, 0.0));
  EXPECT_TRUE(std::equal(a.ptr(0), a.ptr(cam.height - 1) + 3 * cam.width, again.ptr(0)));
  // Bad retraction values are clamped and counted, never crash.
  EXPECT_TRUE(r_with.Render(T_WC, Scene{}, 1, &again, NAN));
  EXPECT_EQ(r_with.counters().objects_rejected, 1u);
  EXPECT_TRUE(std::equal(a.ptr(0), a.ptr(cam.height / 2), b.ptr(0)));
  EXPECT_FALSE(std::equal(a.ptr(0), a.ptr(cam.height - 1) + 3 * cam.width, b.ptr(0)));
}

TEST(Renderer, RejectsBadPosesAndObjectsAndCountsThem) {
  const CameraModel cam = CameraModel::Default(320, 240);
  Renderer renderer(cam, RenderOptions{});
  cv::Mat rgb;
  Eigen::Isometry3d bad = DownPose({0.0, 0.0, 5.0});
  bad.translation().x() = NAN;
  EXPECT_FALSE(renderer.Render(bad, Scene{}, 1, &rgb));
  EXPECT_EQ(rgb.rows, 240);
  EXPECT_FALSE(renderer.Render(DownPose({0.0, 0.0, -1.0}), Scene{}, 1, &rgb));
  EXPECT_FALSE(renderer.Render(DownPose({0.0, 0.0, 5.0}), Scene{}, 1, nullptr));
  EXPECT_EQ(renderer.counters().frames_rejected, 3u);
  Scene scene;
  Disc nan_disc;
  nan_disc.center_W.x() = NAN;
  Disc bad_colour;
  bad_colour.color = "ultraviolet";
  Disc good;
  scene.discs = {nan_disc, bad_colour, good};
  Distractor tiny;
  tiny.size_m = 0.0;
  scene.distractors.push_back(tiny);
  EXPECT_NE(ValidateScene(scene).find("discs[0].center_W"), std::string::npos);
  EXPECT_TRUE(renderer.Render(DownPose({0.0, 0.0, 5.0}), scene, 1, &rgb));
  EXPECT_EQ(renderer.counters().objects_rejected, 3u);
  EXPECT_EQ(renderer.counters().frames_rendered, 1u);
  scene.discs = {bad_colour};
  EXPECT_NE(ValidateScene(scene).find("discs[0].color"), std::string::npos);
  scene.discs.clear();
  EXPECT_NE(ValidateScene(scene).find("distractors[0].size_m"), std::string::npos);
}

TEST(Renderer, HorizonInViewShowsSkyAboveTheGround) {
  // Tilted 80 deg from nadir (a MAV flipping over): part of the view misses the ground.
  const CameraModel cam = CameraModel::Default(320, 240);
  RenderOptions opt = GeometryOptions();
  opt.ground_color = "black";
  Renderer renderer(cam, opt);
  cv::Mat rgb;
  const Eigen::Isometry3d T_WC = DownPose({0.0, 0.0, 3.0}, 80.0 * M_PI / 180.0);
  ASSERT_TRUE(renderer.Render(T_WC, Scene{}, 1, &rgb));
  Eigen::Vector3d sky;
  ASSERT_TRUE(LookupColor("sky", &sky));
  int sky_px = 0;
  int ground_px = 0;
  for (int v = 0; v < rgb.rows; ++v) {
    for (int u = 0; u < rgb.cols; ++u) {
      const cv::Vec3b p = rgb.at<cv::Vec3b>(v, u);
      Eigen::Vector2d g;
      const bool hits = renderer.GroundPointAtPixel(T_WC, u, v, false, &g);
      if (!hits && std::abs(p[2] - 255.0 * sky.z()) <= 1.0) ++sky_px;
      if (hits && p[2] < 40) ++ground_px;
    }
  }
  // Most pixels agree with the exact ray test (cells straddling the horizon use the coarsest
  // texture or the sky per pixel; far ground takes the mean colour).
  EXPECT_GT(sky_px, rgb.total() / 10);
  EXPECT_GT(ground_px, rgb.total() / 10);
  EXPECT_GT(sky_px + ground_px, rgb.total() * 95 / 100);
}

TEST(RenderOptions, ValidateNamesTheBadField) {
  struct Case {
    const char* field;
    void (*mutate)(RenderOptions*);
  };
  const Case cases[] = {
      {"vignetting_strength", [](RenderOptions* o) { o->vignetting_strength = 1.5; }},
      {"noise_sigma", [](RenderOptions* o) { o->noise_sigma = NAN; }},
      {"exposure_gain", [](RenderOptions* o) { o->exposure_gain = 0.0; }},
      {"ground_texel_m", [](RenderOptions* o) { o->ground_texel_m = -1.0; }},
      {"ground_contrast", [](RenderOptions* o) { o->ground_contrast = 2.0; }},
      {"ground_color", [](RenderOptions* o) { o->ground_color = "lava"; }},
      {"sky_color", [](RenderOptions* o) { o->sky_color = ""; }},
      {"max_simd", [](RenderOptions* o) { o->max_simd = static_cast<RenderOptions::Simd>(7); }},
      {"gripper.shaft_radius_m", [](RenderOptions* o) { o->gripper.shaft_radius_m = 0.0; }},
      {"gripper.magnet_radius_m", [](RenderOptions* o) { o->gripper.magnet_radius_m = 9.0; }},
      {"gripper.magnet_face_C", [](RenderOptions* o) { o->gripper.magnet_face_C.x() = INFINITY; }},
      {"gripper.shaft_length_m", [](RenderOptions* o) { o->gripper.shaft_length_m = 0.0; }},
      {"gripper.magnet_color", [](RenderOptions* o) { o->gripper.magnet_color = "x"; }},
  };
  EXPECT_EQ(RenderOptions{}.Validate(), "");
  for (const Case& c : cases) {
    RenderOptions o;
    c.mutate(&o);
    const std::string msg = o.Validate();
    EXPECT_NE(msg.find(c.field), std::string::npos) << c.field << ": " << msg;
    EXPECT_THROW(Renderer(CameraModel::Default(64, 48), o), std::invalid_argument) << c.field;
  }
  CameraModel bad_cam = CameraModel::Default(64, 48);
  bad_cam.fx = 0.0;
  EXPECT_THROW(Renderer(bad_cam, RenderOptions{}), std::invalid_argument);
}

}  // namespace
}  // namespace sim
}  // namespace magpie
