#include "magpie/perception/detector.hpp"

#include <map>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "synthetic.hpp"

namespace magpie::perception {
namespace {

using testing::BodyPose;
using testing::DownwardT_BC;
using testing::GroundPointAtPixel;
using testing::Outline;
using testing::Render;
using testing::SceneObject;

const cv::Vec3b kRed{200, 30, 30}, kBlue{30, 60, 200}, kWhite{245, 245, 240};
const cv::Vec3b kGround{90, 110, 70};

ColorTable TestTable() {
  ColorTable t;
  const std::string e = ParseColorTableYaml(R"(colors:
  - {name: red, L: [20, 80], a: [35, 127], b: [15, 127], diameter_m: 0.2, shape: disc}
  - {name: blue, L: [10, 70], a: [-20, 80], b: [-128, -35], diameter_m: 0.2, shape: disc}
  - {name: white, L: [85, 100], a: [-10, 10], b: [-10, 10], diameter_m: 0.4, shape: square}
)",
                                            "test", &t);
  EXPECT_EQ(e, "");
  return t;
}

CameraIntrinsics TestCamera(bool distorted) {
  CameraIntrinsics c;
  c.width = 1024;
  c.height = 768;
  c.fx = 600.0;
  c.fy = 600.0;
  c.cx = 511.5;
  c.cy = 383.5;
  if (distorted) {
    c.k1 = -0.06;
    c.k2 = 0.01;
    c.p1 = 0.0005;
    c.p2 = -0.0004;
  }
  return c;
}

SceneObject Object(Outline outline, const Eigen::Vector3d& c, double size, cv::Vec3b rgb) {
  SceneObject o;
  o.outline = outline;
  o.center_W = c;
  o.size_m = size;
  o.rgb = rgb;
  return o;
}

struct Result {
  std::vector<Detection> accepted, rejected;
};

Result Detect(Detector* det, const cv::Mat& rgb, const Eigen::Isometry3d& T_WB) {
  Result r;
  std::string msg;
  EXPECT_TRUE(det->Detect(ViewOf(rgb, "rgb8"), T_WB, &r.accepted, &r.rejected, &msg)) << msg;
  return r;
}

TEST(Detector, CentredDiscNadirMillimetreAccuracy) {
  const CameraIntrinsics cam = TestCamera(false);
  Detector det(TestTable(), cam, DownwardT_BC());
  ASSERT_TRUE(det.ok()) << det.error();
  const Eigen::Isometry3d T_WB = BodyPose(Eigen::Vector3d(10, 20, 5), 0, 0, 0.3);
  const Eigen::Vector3d truth(10.013, 19.991, 0.0);
  const cv::Mat img = Render(cam, T_WB * DownwardT_BC(), {Object(Outline::kDisc, truth, 0.2, kRed)},
                             kGround, 3.0, 1);
  const Result r = Detect(&det, img, T_WB);
  ASSERT_EQ(r.accepted.size(), 1u);
  EXPECT_EQ(r.accepted[0].color, "red");
  EXPECT_EQ(r.accepted[0].shape, Shape::kDisc);
  EXPECT_LT((r.accepted[0].p_W - truth).norm(), 0.01)
      << r.accepted[0].p_W.transpose() << " major " << r.accepted[0].major_px << " minor "
      << r.accepted[0].minor_px << " c " << r.accepted[0].ellipse_center_px.transpose() << " area "
      << r.accepted[0].area_px;
  EXPECT_NEAR(r.accepted[0].major_px, 600.0 * 0.2 / 5.0, 0.5);
}

// Tilted camera, lens distortion, discs all over the image: centimetre accuracy everywhere.
TEST(Detector, TiltedDistortedCameraAcrossTheImage) {
  const CameraIntrinsics cam = TestCamera(true);
  Detector det(TestTable(), cam, DownwardT_BC());
  const Eigen::Isometry3d T_WB = BodyPose(Eigen::Vector3d(3, -4, 6), 0.2, -0.15, 0.7);
  const Eigen::Isometry3d T_WC = T_WB * DownwardT_BC();
  std::vector<SceneObject> objects;
  const std::vector<Eigen::Vector2d> pixels{{512, 384}, {150, 120}, {880, 110}, {140, 650},
                                            {900, 660}, {512, 80},  {300, 400}};
  for (size_t i = 0; i < pixels.size(); ++i) {
    objects.push_back(Object(Outline::kDisc, GroundPointAtPixel(cam, T_WC, pixels[i], 0.0), 0.2,
                             i % 2 ? kBlue : kRed));
  }
  const cv::Mat img = Render(cam, T_WC, objects, kGround, 3.0, 2);
  const Result r = Detect(&det, img, T_WB);
  ASSERT_EQ(r.accepted.size(), objects.size());
  for (const SceneObject& o : objects) {
    double best = 1e9;
    Eigen::Vector3d found = Eigen::Vector3d::Zero();
    for (const Detection& d : r.accepted) {
      if ((d.p_W - o.center_W).norm() < best) {
        best = (d.p_W - o.center_W).norm();
        found = d.p_W;
      }
    }
    EXPECT_LT(best, 0.02) << "object at " << o.center_W.transpose() << " found "
                          << found.transpose();
  }
}

TEST(Detector, ShapeClassifierDiscsVersusSquares) {
  const CameraIntrinsics cam = TestCamera(false);
  Detector det(TestTable(), cam, DownwardT_BC());
  int discs = 0, squares = 0, trials = 0;
  for (double altitude : {3.0, 5.0, 8.0}) {
    for (double tilt : {0.0, 0.25}) {
      const Eigen::Isometry3d T_WB = BodyPose(Eigen::Vector3d(0, 0, altitude), tilt, 0.0, 0.0);
      const Eigen::Isometry3d T_WC = T_WB * DownwardT_BC();
      SceneObject disc =
          Object(Outline::kDisc, GroundPointAtPixel(cam, T_WC, {350, 300}, 0.0), 0.2, kRed);
      SceneObject square =
          Object(Outline::kSquare, GroundPointAtPixel(cam, T_WC, {700, 450}, 0.0), 0.2, kRed);
      square.yaw_rad = 0.3 * altitude;
      const cv::Mat img = Render(cam, T_WC, {disc, square}, kGround, 3.0, 3);
      const Result r = Detect(&det, img, T_WB);
      ++trials;
      ASSERT_EQ(r.accepted.size(), 1u) << "altitude " << altitude << " tilt " << tilt;
      if (r.accepted[0].shape == Shape::kDisc &&
          (r.accepted[0].p_W - disc.center_W).norm() < 0.05) {
        ++discs;
      }
      for (const Detection& d : r.rejected) {
        if (d.shape == Shape::kSquare && d.reject == RejectReason::kShapeColor) ++squares;
      }
    }
  }
  EXPECT_EQ(discs, trials);
  EXPECT_EQ(squares, trials);
}

TEST(Detector, SquareColourAcceptsSquaresAndRejectsTriangles) {
  const CameraIntrinsics cam = TestCamera(false);
  Detector det(TestTable(), cam, DownwardT_BC());
  const Eigen::Isometry3d T_WB = BodyPose(Eigen::Vector3d(0, 0, 5), 0.1, 0.05, 0.0);
  const Eigen::Isometry3d T_WC = T_WB * DownwardT_BC();
  SceneObject square =
      Object(Outline::kSquare, GroundPointAtPixel(cam, T_WC, {300, 300}, 0.0), 0.4, kWhite);
  square.yaw_rad = 0.5;
  SceneObject triangle =
      Object(Outline::kTriangle, GroundPointAtPixel(cam, T_WC, {700, 400}, 0.0), 0.3, kRed);
  const cv::Mat img = Render(cam, T_WC, {square, triangle}, kGround, 3.0, 4);
  const Result r = Detect(&det, img, T_WB);
  ASSERT_EQ(r.accepted.size(), 1u);
  EXPECT_EQ(r.accepted[0].color, "white");
  EXPECT_EQ(r.accepted[0].shape, Shape::kSquare);
  ASSERT_EQ(r.rejected.size(), 1u);
  EXPECT_EQ(r.rejected[0].color, "red");
  EXPECT_EQ(r.rejected[0].reject, RejectReason::kShape);
}

TEST(Detector, OutlierRulesAltitudeSizeAspectTruncated) {
  const CameraIntrinsics cam = TestCamera(false);
  Detector det(TestTable(), cam, DownwardT_BC());
  const Eigen::Isometry3d T_WB = BodyPose(Eigen::Vector3d(0, 0, 5), 0.0, 0.0, 0.0);
  const Eigen::Isometry3d T_WC = T_WB * DownwardT_BC();
  // A red disc twice the expected size looks like one at half the altitude: not on the ground.
  const SceneObject big =
      Object(Outline::kDisc, GroundPointAtPixel(cam, T_WC, {300, 300}, 0.0), 0.45, kRed);
  // A flat red ellipse on the ground: ellipse image, but too eccentric for the camera's tilt.
  SceneObject flat =
      Object(Outline::kEllipse, GroundPointAtPixel(cam, T_WC, {700, 300}, 0.0), 0.25, kRed);
  flat.aspect = 0.5;
  // A disc cut by the image border.
  const SceneObject cut =
      Object(Outline::kDisc, GroundPointAtPixel(cam, T_WC, {1020, 600}, 0.0), 0.2, kBlue);
  // A good one.
  const SceneObject good =
      Object(Outline::kDisc, GroundPointAtPixel(cam, T_WC, {500, 550}, 0.0), 0.2, kBlue);
  const cv::Mat img = Render(cam, T_WC, {big, flat, cut, good}, kGround, 3.0, 5);
  const Result r = Detect(&det, img, T_WB);
  ASSERT_EQ(r.accepted.size(), 1u);
  EXPECT_LT((r.accepted[0].p_W - good.center_W).norm(), 0.01);
  std::map<RejectReason, int> reasons;
  for (const Detection& d : r.rejected) ++reasons[d.reject];
  EXPECT_EQ(reasons[RejectReason::kAltitudeSize], 1);
  EXPECT_EQ(reasons[RejectReason::kAspect], 1);
  EXPECT_EQ(reasons[RejectReason::kTruncated], 1);
  EXPECT_EQ(det.stats().rejected[static_cast<int>(RejectReason::kAltitudeSize)], 1u);
}

TEST(Detector, SmallDiscAtTenMetresWithCoarseCandidates) {
  const CameraIntrinsics cam = TestCamera(false);
  DetectorOptions o;
  o.candidate_stride = 4;
  Detector det(TestTable(), cam, DownwardT_BC(), o);
  const Eigen::Isometry3d T_WB = BodyPose(Eigen::Vector3d(0, 0, 10), 0.05, 0.1, 0.0);
  const Eigen::Isometry3d T_WC = T_WB * DownwardT_BC();
  const SceneObject disc =
      Object(Outline::kDisc, GroundPointAtPixel(cam, T_WC, {400, 420}, 0.0), 0.2, kRed);
  const Result r = Detect(&det, Render(cam, T_WC, {disc}, kGround, 3.0, 6), T_WB);
  ASSERT_EQ(r.accepted.size(), 1u);
  EXPECT_LT((r.accepted[0].p_W - disc.center_W).norm(), 0.05);
}

TEST(Detector, StrideOneAndFourAgreeAndBgrMatchesRgb) {
  const CameraIntrinsics cam = TestCamera(true);
  const Eigen::Isometry3d T_WB = BodyPose(Eigen::Vector3d(0, 0, 4), -0.1, 0.12, 1.0);
  const Eigen::Isometry3d T_WC = T_WB * DownwardT_BC();
  const cv::Mat img =
      Render(cam, T_WC,
             {Object(Outline::kDisc, GroundPointAtPixel(cam, T_WC, {200, 200}, 0.0), 0.2, kRed),
              Object(Outline::kDisc, GroundPointAtPixel(cam, T_WC, {800, 500}, 0.0), 0.2, kBlue)},
             kGround, 3.0, 7);
  DetectorOptions full;
  full.candidate_stride = 1;
  Detector d1(TestTable(), cam, DownwardT_BC(), full), d4(TestTable(), cam, DownwardT_BC());
  const Result r1 = Detect(&d1, img, T_WB), r4 = Detect(&d4, img, T_WB);
  ASSERT_EQ(r1.accepted.size(), 2u);
  ASSERT_EQ(r4.accepted.size(), 2u);
  cv::Mat bgr;
  cv::cvtColor(img, bgr, cv::COLOR_RGB2BGR);
  std::vector<Detection> rb;
  ASSERT_TRUE(d4.Detect(ViewOf(bgr, "bgr8"), T_WB, &rb));
  ASSERT_EQ(rb.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_LT((r1.accepted[i].p_W - r4.accepted[i].p_W).norm(), 1e-9);
    EXPECT_LT((rb[i].p_W - r4.accepted[i].p_W).norm(), 1e-9);
  }
}

TEST(Detector, MalformedImagesRejectedAndCounted) {
  const CameraIntrinsics cam = TestCamera(false);
  Detector det(TestTable(), cam, DownwardT_BC());
  const cv::Mat img(768, 1024, CV_8UC3, cv::Scalar(90, 110, 70));
  const Eigen::Isometry3d T_WB = BodyPose(Eigen::Vector3d(0, 0, 5), 0, 0, 0);
  std::vector<Detection> out;
  std::string msg;
  ImageView v = ViewOf(img, "mono8");
  EXPECT_FALSE(det.Detect(v, T_WB, &out, nullptr, &msg));
  EXPECT_NE(msg.find("encoding"), std::string::npos);
  v = ViewOf(img, "rgb8");
  v.width = 0;
  EXPECT_FALSE(det.Detect(v, T_WB, &out, nullptr, &msg));
  v = ViewOf(img, "rgb8");
  v.data = nullptr;
  EXPECT_FALSE(det.Detect(v, T_WB, &out, nullptr, &msg));
  v = ViewOf(img, "rgb8");
  v.step = 3 * 1024 - 1;
  EXPECT_FALSE(det.Detect(v, T_WB, &out, nullptr, &msg));
  EXPECT_NE(msg.find("step"), std::string::npos);
  v = ViewOf(img, "rgb8");
  v.size -= 1;  // data shorter than step * height
  EXPECT_FALSE(det.Detect(v, T_WB, &out, nullptr, &msg));
  Eigen::Isometry3d bad = T_WB;
  bad.translation().x() = std::nan("");
  EXPECT_FALSE(det.Detect(ViewOf(img, "rgb8"), bad, &out, nullptr, &msg));
  EXPECT_EQ(det.stats().bad_encoding, 1u);
  EXPECT_EQ(det.stats().bad_size, 2u);
  EXPECT_EQ(det.stats().bad_step, 2u);
  EXPECT_EQ(det.stats().rejected_images, 5u);
  EXPECT_EQ(det.stats().bad_pose, 1u);
  EXPECT_EQ(det.stats().frames, 0u);
  EXPECT_TRUE(det.Detect(ViewOf(img, "rgb8"), T_WB, &out));
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(det.stats().frames, 1u);
}

TEST(Detector, PaddedRowsAreSupported) {
  const CameraIntrinsics cam = TestCamera(false);
  Detector det(TestTable(), cam, DownwardT_BC());
  const Eigen::Isometry3d T_WB = BodyPose(Eigen::Vector3d(0, 0, 5), 0, 0, 0);
  const Eigen::Isometry3d T_WC = T_WB * DownwardT_BC();
  const SceneObject disc =
      Object(Outline::kDisc, GroundPointAtPixel(cam, T_WC, {600, 300}, 0.0), 0.2, kRed);
  const cv::Mat img = Render(cam, T_WC, {disc}, kGround, 3.0, 8);
  cv::Mat padded(768, 1024 + 7, CV_8UC3, cv::Scalar(0, 0, 0));
  img.copyTo(padded(cv::Rect(0, 0, 1024, 768)));
  ImageView v = ViewOf(padded, "rgb8");
  v.width = 1024;  // step = 3 * 1031 > 3 * width: ROS allows padding
  std::vector<Detection> out;
  ASSERT_TRUE(det.Detect(v, T_WB, &out));
  ASSERT_EQ(out.size(), 1u);
  EXPECT_LT((out[0].p_W - disc.center_W).norm(), 0.01);
}

TEST(DetectorOptions, ValidateNamesField) {
  DetectorOptions o;
  EXPECT_TRUE(o.IsValid());
  o.candidate_stride = 0;
  EXPECT_NE(o.Validate().find("candidate_stride"), std::string::npos);
  o = DetectorOptions();
  o.size_tolerance = std::nan("");
  EXPECT_NE(o.Validate().find("size_tolerance"), std::string::npos);
  EXPECT_FALSE(Detector(TestTable(), TestCamera(false), DownwardT_BC(), o).ok());
  CameraIntrinsics bad = TestCamera(false);
  bad.fx = 0;
  EXPECT_NE(Detector(TestTable(), bad, DownwardT_BC()).error().find("fx"), std::string::npos);
}

TEST(Baseline, FindsTheSameBlobs) {
  const CameraIntrinsics cam = TestCamera(false);
  const Eigen::Isometry3d T_WB = BodyPose(Eigen::Vector3d(0, 0, 5), 0, 0, 0);
  const Eigen::Isometry3d T_WC = T_WB * DownwardT_BC();
  const SceneObject disc =
      Object(Outline::kDisc, GroundPointAtPixel(cam, T_WC, {600, 300}, 0.0), 0.2, kRed);
  const cv::Mat img = Render(cam, T_WC, {disc}, kGround, 3.0, 9);
  std::vector<BaselineBlob> blobs;
  BaselineDetect(img, TestTable(), 10.0, &blobs);
  ASSERT_EQ(blobs.size(), 1u);
  EXPECT_EQ(blobs[0].color_index, 0);
  EXPECT_LT((blobs[0].centroid_px - Eigen::Vector2d(600, 300)).norm(), 1.0);
}

}  // namespace
}  // namespace magpie::perception

namespace magpie::perception {
namespace {

TEST(Detector, OcclusionMaskRejectsHiddenDiscs) {
  const CameraIntrinsics cam = TestCamera(false);
  DetectorOptions o;
  o.occlusion_mask = cv::Mat::zeros(cam.height, cam.width, CV_8U);
  cv::circle(o.occlusion_mask, cv::Point(512, 700), 60, cv::Scalar(255), cv::FILLED);
  Detector det(TestTable(), cam, DownwardT_BC(), o);
  ASSERT_TRUE(det.ok()) << det.error();
  const Eigen::Isometry3d T_WB = BodyPose(Eigen::Vector3d(0, 0, 5), 0, 0, 0);
  const Eigen::Isometry3d T_WC = T_WB * DownwardT_BC();
  const cv::Mat img =
      Render(cam, T_WC,
             {Object(Outline::kDisc, GroundPointAtPixel(cam, T_WC, {512, 630}, 0.0), 0.2, kRed),
              Object(Outline::kDisc, GroundPointAtPixel(cam, T_WC, {300, 300}, 0.0), 0.2, kRed)},
             kGround, 3.0, 10);
  const Result r = Detect(&det, img, T_WB);
  ASSERT_EQ(r.accepted.size(), 1u);
  EXPECT_LT((r.accepted[0].center_px - Eigen::Vector2d(300, 300)).norm(), 1.0);
  ASSERT_EQ(r.rejected.size(), 1u);
  EXPECT_EQ(r.rejected[0].reject, RejectReason::kTruncated);
  DetectorOptions wrong;
  wrong.occlusion_mask = cv::Mat::zeros(10, 10, CV_8U);
  EXPECT_NE(Detector(TestTable(), cam, DownwardT_BC(), wrong).error().find("occlusion_mask"),
            std::string::npos);
}

TEST(Detector, CovarianceGrowsAlongTheRay) {
  Detection d;
  d.p_C = Eigen::Vector3d(0.0, 0.0, 5.0);
  d.major_px = 24.0;
  const Eigen::Matrix3d cov = DetectionCovarianceWorld(d, Eigen::Matrix3d::Identity(), 600.0);
  EXPECT_NEAR(std::sqrt(cov(2, 2)), 5.0 * 0.1 / 24.0, 1e-9);   // depth from the size
  EXPECT_NEAR(std::sqrt(cov(0, 0)), 5.0 * 0.3 / 600.0, 1e-9);  // lateral from the centre
  EXPECT_NEAR(cov(0, 2), 0.0, 1e-12);
}

// Step 5b: at 10 m a 0.2 m disc is ~12 px wide and the size-derived depth is uncertain by
// ~1 % (10 cm); the plane depth from a known altitude is far better. Fused: the error drops below
// the size-only one, the size-only estimate is kept in p_C_size, and the weights are the
// documented variances (an altitude 0.3 m off moves the fused depth by the plane's share).
TEST(Detector, PlaneFusionSharpensTheDepthOfSmallDiscs) {
  const CameraIntrinsics cam = TestCamera(true);
  const Eigen::Isometry3d T_WB = BodyPose(Eigen::Vector3d(2, 1, 10), 0.1, -0.08, 0.4);
  const Eigen::Isometry3d T_WC = T_WB * DownwardT_BC();
  std::vector<SceneObject> objects;
  const std::vector<Eigen::Vector2d> pixels{{512, 384}, {150, 120}, {880, 110}, {140, 650},
                                            {900, 660}, {700, 250}};
  for (size_t i = 0; i < pixels.size(); ++i) {
    objects.push_back(Object(Outline::kDisc, GroundPointAtPixel(cam, T_WC, pixels[i], 0.0), 0.2,
                             i % 2 ? kBlue : kRed));
  }
  const cv::Mat img = Render(cam, T_WC, objects, kGround, 3.0, 12);
  DetectorOptions paper;
  paper.plane_fusion = false;
  Detector fused_det(TestTable(), cam, DownwardT_BC()), paper_det(TestTable(), cam, DownwardT_BC(), paper);
  const Result fused = Detect(&fused_det, img, T_WB), size_only = Detect(&paper_det, img, T_WB);
  ASSERT_EQ(fused.accepted.size(), objects.size());
  ASSERT_EQ(size_only.accepted.size(), objects.size());
  auto truth_of = [&](const Detection& d) {
    const SceneObject* best = &objects[0];
    for (const SceneObject& o : objects) {
      if ((o.center_W - d.p_W).norm() < (best->center_W - d.p_W).norm()) best = &o;
    }
    return best->center_W;
  };
  double fused_sq = 0.0, size_sq = 0.0;
  for (size_t i = 0; i < objects.size(); ++i) {
    const Detection& f = fused.accepted[i];
    const Detection& s = size_only.accepted[i];
    EXPECT_LT((s.p_C - s.p_C_size).norm(), 1e-12) << "plane_fusion false is the paper's estimate";
    EXPECT_LT((f.p_C_size - s.p_C_size).norm(), 1e-9) << "same size-only estimate either way";
    EXPECT_LT((f.p_W - truth_of(f)).norm(), 0.01) << f.p_W.transpose();
    EXPECT_GT(f.depth_sigma_m, 0.0);
    EXPECT_LT(f.depth_sigma_m, s.depth_sigma_m);
    fused_sq += (f.p_W - truth_of(f)).squaredNorm();
    size_sq += (s.p_W - truth_of(s)).squaredNorm();
  }
  EXPECT_LT(fused_sq, 0.25 * size_sq) << "fusion at least halves the RMS error at 10 m";

  // An altitude 0.3 m too high: the plane depth is 0.3 m / ray_down too long; the fused depth
  // moves by w_plane = var_size / (var_size + var_plane) of the difference to the size depth.
  Eigen::Isometry3d T_high = T_WB;
  T_high.translation().z() += 0.3;
  const Result off = Detect(&fused_det, img, T_high);
  ASSERT_EQ(off.accepted.size(), objects.size());
  for (const Detection& d : off.accepted) {
    const Eigen::Vector3d r_C = d.p_C / d.p_C.z();
    const double ray_down = -((T_high * DownwardT_BC()).linear() * r_C).z();
    const double z_plane = (T_high * DownwardT_BC()).translation().z() / ray_down;
    const double var_size = std::pow(d.p_C_size.z() * 0.15 / (d.u1_px - d.u2_px).norm(), 2);
    const double var_plane = std::pow(0.03 / ray_down, 2);
    const double w_plane = var_size / (var_size + var_plane);
    EXPECT_NEAR(d.p_C.z(), d.p_C_size.z() + w_plane * (z_plane - d.p_C_size.z()), 1e-9);
    EXPECT_NEAR(d.depth_sigma_m, std::sqrt(var_size * var_plane / (var_size + var_plane)) * r_C.norm(),
                1e-9);
  }
}

TEST(DetectorOptions, FusionSigmasValidated) {
  DetectorOptions o;
  o.diameter_sigma_px = 0.0;
  EXPECT_NE(o.Validate().find("diameter_sigma_px"), std::string::npos);
  o = DetectorOptions();
  o.plane_height_sigma_m = std::nan("");
  EXPECT_NE(o.Validate().find("plane_height_sigma_m"), std::string::npos);
}

}  // namespace
}  // namespace magpie::perception
