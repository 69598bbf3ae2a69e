// Colour-blob object detector: the paper's "Object Tracking Pipeline" steps 1-6.
//
//   1. colour classification: CIE L*a*b* boxes per colour, evaluated through a precomputed
//      RGB -> class lookup table (ColorLut) instead of a per-frame Lab conversion;
//   2. detections: candidates from a strided (downsampled) class image, connected components,
//      then refinement at full resolution inside each candidate's ROI (contours);
//   3. shape classification from contour properties, with sub-pixel ellipse moments;
//   4. outlier removal: classification, shape-colour inconsistency, tilt-aspect and
//      altitude-size inconsistency;
//   5. inverse projection (inverse_projection.hpp, equations (1)-(6)), then (magpie's addition,
//      docs/perception.md) the depth fused with the ray's intersection with the known object
//      plane, each weighted by its variance: the size-derived depth is exact up close and poor
//      for discs ~10 px wide, the plane depth is as good as the altitude at any distance;
//   6. camera -> world with the MAV pose T_WB and the extrinsics T_BC.
// Lens distortion is removed from points (ellipse centre, shape, diameter end points), never
// from the whole image.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "magpie/perception/camera_model.hpp"
#include "magpie/perception/color_table.hpp"
#include "magpie/perception/image_view.hpp"

namespace magpie::perception {

struct DetectorOptions {
  ColorLutOptions lut;                    // LUT quantisation (bits 6 = 64^3)
  int candidate_stride = 4;               // [1, 16] px: classify every stride-th pixel of every
                                          // stride-th row to find candidates (1 = full image)
  double min_diameter_px = 4.0;           // [1, 1000] smallest accepted ellipse minor axis [px]
  int border_margin_px = 2;               // [0, 100] blobs closer to the image border are
                                          // rejected as not fully in view
  int subpixel_band_px = 1;               // [0, 3] width of the edge band whose pixels get a
                                          // fractional coverage from colour (0: binary moments)
  double edge_variance_px2 = 1.0 / 12.0;  // [0, 4] variance [px^2] the imaging adds to the
                                          // blob's second moments per axis: 1/12 for ideal
                                          // area-integrating pixels; add the optics' PSF variance
                                          // on a real camera; 5/48 for a linear 1-px edge ramp (the
                                          // simulator's anti-aliasing)
  double disc_residual_max = 0.045;       // [0, 1] max RMS of the normalised contour radius about
                                          // the moment ellipse for a disc (plus 0.5 / minor_px)
  double disc_solidity_min = 0.9;         // [0, 1] min contour area / convex hull area for a disc
  double aspect_tolerance = 0.15;         // [0, 1] |minor/major - predicted from tilt| allowed
                                          // (plus 1.5 / major_px)
  double size_tolerance = 0.3;            // (0, 10] max |object height - expected| as a fraction
                                          // of the camera's height above the object
  double ground_height_m = 0.0;           // world z of the ground plane [m], finite
  double object_height_m = 0.0;           // height of the object's top face above ground [m], >= 0
  // Depth fusion (step 5b). The size-derived depth Z has 1-sigma Z * diameter_sigma_px / chord_px;
  // the depth where the centre ray meets the plane z = ground_height_m + object_height_m has
  // 1-sigma plane_height_sigma_m / |ray_W.z| (altitude error, ground unevenness). The two are
  // combined by inverse variance. plane_fusion false: the paper's size-only estimate.
  bool plane_fusion = true;
  double diameter_sigma_px = 0.15;   // (0, 10] 1-sigma of the measured diameter chord [px]
  double plane_height_sigma_m = 0.03;  // (0, 100] 1-sigma of the camera height above the
                                       // object plane [m] (state estimate + ground flatness)
  int refine_iterations = 3;              // [0, 10] re-centring of the diameter chord
  int max_candidates = 64;                // [1, 10000] candidates refined per frame (largest first)
  // Pixels where objects are hidden (e.g. the gripper's footprint in the image): CV_8U of the
  // camera's size, non-zero = occluded; blobs within 2 px of it are rejected as not fully in
  // view (kTruncated). Empty: none.
  cv::Mat occlusion_mask;

  std::string Validate() const;
  bool IsValid() const { return Validate().empty(); }
};

enum class RejectReason : std::uint8_t {
  kNone = 0,
  kTooSmall,      // minor axis < min_diameter_px
  kTruncated,     // touches the image border or the occlusion mask: not fully in view
  kShape,         // classification: not a disc nor a square
  kShapeColor,    // shape inconsistent with the colour's expected shape
  kAspect,        // ellipse aspect inconsistent with the plane's tilt
  kProjection,    // inverse projection degenerate
  kAltitudeSize,  // apparent size inconsistent with the altitude
};
const char* RejectReasonName(RejectReason reason);

struct Detection {
  int color_index = -1;  // index into ColorTable::classes
  std::string color;     // colour name
  Shape shape = Shape::kUnknown;
  RejectReason reject = RejectReason::kNone;
  // Image measurements (distorted pixel coordinates, pixel centres at integers as in ROS K).
  Eigen::Vector2d ellipse_center_px = Eigen::Vector2d::Zero();  // sub-pixel blob centroid
  Eigen::Vector2d center_px = Eigen::Vector2d::Zero();          // image of the object centre
  Eigen::Vector2d u1_px = Eigen::Vector2d::Zero();              // diameter end points used for the
  Eigen::Vector2d u2_px = Eigen::Vector2d::Zero();              // inverse projection
  double major_px = 0.0, minor_px = 0.0;                        // ellipse full axes [px]
  double angle_rad = 0.0;  // major axis angle from image x towards y [rad]
  double area_px = 0.0;    // sub-pixel area [px^2]
  double residual = 0.0;   // RMS contour radius deviation [-]
  double solidity = 0.0;   // contour area / hull area [-]
  cv::Rect bbox;           // pixel bounding box of the contour
  // 3D.
  Eigen::Vector3d p_C = Eigen::Vector3d::Zero();  // object centre, camera optical frame [m]
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();  // object centre, world ENU [m]
  Eigen::Vector3d p_C_size = Eigen::Vector3d::Zero();  // the paper's size-only estimate [m]
  double depth_sigma_m = 0.0;  // 1-sigma of p_C along its viewing ray (range) [m]
  double height_error_m = 0.0;  // size-only estimate's world z - expected object height [m]
};

struct DetectorStats {
  std::uint64_t frames = 0;           // frames accepted
  std::uint64_t rejected_images = 0;  // malformed images (sum of the three below)
  std::uint64_t bad_encoding = 0;
  std::uint64_t bad_size = 0;
  std::uint64_t bad_step = 0;
  std::uint64_t bad_pose = 0;      // non-finite pose
  std::uint64_t candidates = 0;    // coarse components refined
  std::uint64_t detections = 0;    // accepted detections
  std::uint64_t rejected[8] = {};  // per RejectReason
};

class Detector {
public:
  // T_BC: camera optical frame in the body frame (extrinsics). Check ok() / error() after.
  Detector(const ColorTable& colors, const CameraIntrinsics& camera, const Eigen::Isometry3d& T_BC,
           const DetectorOptions& options = DetectorOptions());

  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }

  // Detects objects in one image taken at MAV pose T_WB (body in world, at the image stamp).
  // Returns false (and counts the error) for a malformed image or pose; *message names it.
  // `rejected` (optional) receives refined candidates dropped as outliers, with the reason.
  bool Detect(const ImageView& image, const Eigen::Isometry3d& T_WB,
              std::vector<Detection>* detections, std::vector<Detection>* rejected = nullptr,
              std::string* message = nullptr);

  // Full-resolution class image (CV_8U, 0 = background, k = classes[k-1]) through the LUT.
  bool Classify(const ImageView& image, cv::Mat* classes) const;

  const DetectorStats& stats() const { return stats_; }
  const ColorTable& colors() const { return colors_; }
  const CameraIntrinsics& camera() const { return camera_; }
  const DetectorOptions& options() const { return options_; }
  const ColorLut& lut() const { return lut_; }

private:
  struct Candidate {
    int cls;
    cv::Rect roi;
    int samples;
  };
  void FindCandidates(const ImageView& image, bool bgr, std::vector<Candidate>* candidates);
  void Refine(const ImageView& image, bool bgr, const Candidate& candidate,
              const Eigen::Isometry3d& T_WC, std::vector<Detection>* accepted,
              std::vector<Detection>* rejected);
  bool Measure(const ImageView& image, bool bgr, const std::vector<cv::Point>& contour,
               const cv::Point& offset, const Eigen::Isometry3d& T_WC, Detection* d);

  ColorTable colors_;
  CameraIntrinsics camera_;
  Eigen::Isometry3d T_BC_;
  DetectorOptions options_;
  ColorLut lut_;
  std::string error_;
  DetectorStats stats_;
  // Scratch buffers reused between frames.
  std::vector<std::uint8_t> coarse_;
  std::vector<int> labels_;
  std::vector<int> parent_;
};

// Position covariance [m^2] of a detection in the world frame, for the tracker: the centre is
// uncertain by center_sigma_px across the viewing ray (sigma = Z * center_sigma_px / f) and the
// range by detection.depth_sigma_m along it (when 0, from the relative diameter error,
// sigma = range * diameter_sigma_px / major_px).
// R_WC: camera orientation at the image; focal_px: mean focal length.
Eigen::Matrix3d DetectionCovarianceWorld(const Detection& detection, const Eigen::Matrix3d& R_WC,
                                         double focal_px, double center_sigma_px = 0.3,
                                         double diameter_sigma_px = 0.1);

// Wraps a continuous CV_8UC3 cv::Mat as an ImageView (no copy).
ImageView ViewOf(const cv::Mat& image, const std::string& encoding);

// The plain OpenCV pipeline used as the speed baseline: full-image cvtColor to Lab, one
// cv::inRange per colour (over the bounding box of the colour's Lab boxes), 3x3 morphological
// opening, findContours, moments. Reports blob centroids only.
struct BaselineBlob {
  int color_index;
  Eigen::Vector2d centroid_px;
  double area_px;
};
void BaselineDetect(const cv::Mat& rgb, const ColorTable& colors, double min_area_px,
                    std::vector<BaselineBlob>* blobs);

}  // namespace magpie::perception
