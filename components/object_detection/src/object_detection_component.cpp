#include "magpie/object_detection/object_detection_component.hpp"

#include "magpie/runtime/msg_convert.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <opencv2/imgcodecs.hpp>

#include "magpie/object_detection/camera_mount.hpp"

namespace magpie::perception {
namespace {

using runtime::CallbackReturn;
using runtime::ParameterError;

constexpr size_t kMaxDetectionsPerMessage = 64;  // ObjectDetections.idl: sequence<..., 64>
constexpr double kPi = 3.14159265358979323846;

using runtime::StampNs;

template <class P>
void SetPoint(P& p, const Eigen::Vector3d& v) {
  p.x(v.x());
  p.y(v.y());
  p.z(v.z());
}

Eigen::Vector3d Vector3Parameter(const std::string& name, const std::vector<double>& v) {
  if (v.size() != 3) {
    throw ParameterError(name + ": expected a list of 3 numbers, got " + std::to_string(v.size()));
  }
  return {v[0], v[1], v[2]};
}

bool SameIntrinsics(const CameraIntrinsics& a, const CameraIntrinsics& b) {
  return a.width == b.width && a.height == b.height && a.fx == b.fx && a.fy == b.fy &&
         a.cx == b.cx && a.cy == b.cy && a.k1 == b.k1 && a.k2 == b.k2 && a.p1 == b.p1 &&
         a.p2 == b.p2 && a.k3 == b.k3;
}

uint8_t ShapeCode(Shape shape) {
  switch (shape) {
    case Shape::kDisc:
      return magpie_msgs::msg::ObjectDetection_Constants::SHAPE_DISC;
    case Shape::kSquare:
      return magpie_msgs::msg::ObjectDetection_Constants::SHAPE_RECTANGLE;
    case Shape::kUnknown:
      break;
  }
  return magpie_msgs::msg::ObjectDetection_Constants::SHAPE_UNKNOWN;
}

}  // namespace

std::string IntrinsicsFromCameraInfo(const sensor_msgs::msg::CameraInfo& info,
                                     CameraIntrinsics* camera) {
  const std::vector<double>& d = info.d();
  const std::string& model = info.distortion_model();
  const bool all_zero = std::all_of(d.begin(), d.end(), [](double x) { return x == 0.0; });
  if (model != "plumb_bob" && !(model.empty() && all_zero)) {
    return "distortion_model: expected \"plumb_bob\", got \"" + model + "\"";
  }
  if (d.size() > 5 && std::any_of(d.begin() + 5, d.end(), [](double x) { return x != 0.0; })) {
    return "d: expected at most 5 plumb_bob coefficients (k1 k2 p1 p2 k3), got " +
           std::to_string(d.size()) + " with non-zero extras";
  }
  const auto& k = info.k();
  if (k[1] != 0.0 || k[3] != 0.0 || k[6] != 0.0 || k[7] != 0.0 || k[8] != 1.0) {
    return "k: expected [fx 0 cx; 0 fy cy; 0 0 1] (no skew)";
  }
  CameraIntrinsics c;
  c.width = static_cast<int>(info.width());
  c.height = static_cast<int>(info.height());
  c.fx = k[0];
  c.fy = k[4];
  c.cx = k[2];
  c.cy = k[5];
  double* coefficients[5] = {&c.k1, &c.k2, &c.p1, &c.p2, &c.k3};
  for (size_t i = 0; i < 5; ++i) *coefficients[i] = i < d.size() ? d[i] : 0.0;
  std::string error = c.Validate();
  if (!error.empty()) return error;
  *camera = c;
  return "";
}

CallbackReturn ObjectDetectionComponent::OnConfigure() {
  const std::string colors_file = DeclareParameter<std::string>(
      "colors_file", "",
      {"colour classes YAML (CIE L*a*b* boxes, diameters, shapes)", "path", {}, {}, {}});
  const Eigen::Vector3d p_BC = Vector3Parameter(
      "camera_position_B_m",
      DeclareParameter<std::vector<double>>(
          "camera_position_B_m", {0.10, 0.0, -0.10},
          {"camera optical centre in base_link (FLU), [x, y, z]", "m", -5.0, 5.0, {}}));
  const Eigen::Vector3d rpy = Vector3Parameter(
      "camera_rpy_offset_rad",
      DeclareParameter<std::vector<double>>(
          "camera_rpy_offset_rad", {0.0, 0.0, 0.0},
          {"camera rotation relative to the nadir mount, [roll, pitch, yaw] (sim/world "
           "CameraMountOptions convention)",
           "rad",
           -kPi,
           kPi,
           {}}));
  options_ = DetectorOptions();
  options_.candidate_stride = DeclareParameter<int>(
      "candidate_stride", options_.candidate_stride,
      {"classify every n-th pixel of every n-th row to find candidates", "px", 1, 16, {}});
  options_.min_diameter_px = DeclareParameter<double>(
      "min_diameter_px", options_.min_diameter_px,
      {"smallest accepted apparent object diameter (ellipse minor axis)", "px", 1.0, 1000.0, {}});
  options_.object_height_m = DeclareParameter<double>(
      "object_height_m", options_.object_height_m,
      {"height of the objects' top face above the ground", "m", 0.0, 10.0, {}});
  options_.ground_height_m =
      DeclareParameter<double>("ground_height_m", options_.ground_height_m,
                               {"world z (ENU) of the ground plane", "m", -1000.0, 10000.0, {}});
  options_.size_tolerance = DeclareParameter<double>(
      "size_tolerance", options_.size_tolerance,
      {"max |object height - expected| as a fraction of the camera's height above it",
       "",
       1e-6,
       10.0,
       {}});
  options_.border_margin_px = DeclareParameter<int>(
      "border_margin_px", options_.border_margin_px,
      {"blobs closer to the image border are not fully in view and rejected", "px", 0, 100, {}});
  options_.edge_variance_px2 = DeclareParameter<double>(
      "edge_variance_px2", options_.edge_variance_px2,
      {"variance the imaging adds to a blob's second moments per axis (1/12 ideal pixels; add "
       "the lens PSF variance; 5/48 for the simulator's 1-px anti-aliasing ramp)",
       "px^2",
       0.0,
       4.0,
       {}});
  options_.plane_fusion = DeclareParameter<bool>(
      "plane_fusion", options_.plane_fusion,
      {"fuse the size-derived depth with the ray's intersection with the object plane (false: "
       "the paper's size-only inverse projection)",
       "",
       {},
       {},
       {}});
  options_.diameter_sigma_px = DeclareParameter<double>(
      "diameter_sigma_px", options_.diameter_sigma_px,
      {"1-sigma of the measured diameter chord (weight of the size-derived depth)", "px", 1e-6,
       10.0, {}});
  options_.plane_height_sigma_m = DeclareParameter<double>(
      "plane_height_sigma_m", options_.plane_height_sigma_m,
      {"1-sigma of the camera height above the object plane: altitude estimate and ground "
       "flatness (weight of the plane depth)",
       "m",
       1e-6,
       100.0,
       {}});
  const std::string mask_file = DeclareParameter<std::string>(
      "occlusion_mask_file", "",
      {"8-bit image of the camera's size, non-zero where the gripper hides the ground; blobs "
       "touching it are rejected as not fully in view (empty: none)",
       "path",
       {},
       {},
       {}});
  const double max_pose_age_s = DeclareParameter<double>(
      "max_pose_age_s", 0.1,
      {"max time between the image stamp and the nearest odometry sample", "s", 1e-4, 10.0, {}});
  const double pose_buffer_s = DeclareParameter<double>(
      "pose_buffer_s", 2.0,
      {"odometry history kept for the image stamp lookup", "s", 0.1, 60.0, {}});

  if (colors_file.empty()) {
    throw ParameterError(
        "colors_file: required (a colour classes YAML, e.g. "
        "bringup/config/colors.yaml)");
  }
  colors_ = ColorTable();
  if (std::string e = LoadColorTableYaml(colors_file, &colors_); !e.empty()) {
    throw ParameterError("colors_file: " + e);
  }
  if (!mask_file.empty()) {
    std::error_code ec;
    if (std::filesystem::is_regular_file(mask_file, ec)) {
      options_.occlusion_mask = cv::imread(mask_file, cv::IMREAD_GRAYSCALE);
    }
    if (options_.occlusion_mask.empty()) {
      throw ParameterError("occlusion_mask_file: " + mask_file +
                           ": cannot read (expected an 8-bit image of the camera's size)");
    }
  }
  if (std::string e = options_.Validate(); !e.empty()) throw ParameterError(e);
  T_BC_ = CameraMountT_BC(p_BC, rpy);
  max_pose_age_ns_ = runtime::SToNs(max_pose_age_s);
  poses_ = PoseBuffer(runtime::SToNs(pose_buffer_s));
  detector_.reset();
  camera_.reset();
  counters_ = ObjectDetectionCounters();

  detections_pub_ = CreatePublisher<magpie_msgs::msg::ObjectDetections>(
      AgentTopic("object_detections"), "sensor");
  info_sub_ = CreateSubscription<sensor_msgs::msg::CameraInfo>(
      AgentTopic("camera/camera_info"), "latched",
      [this](const sensor_msgs::msg::CameraInfo& m) { OnCameraInfo(m); });
  odometry_sub_ = CreateSubscription<nav_msgs::msg::Odometry>(
      AgentTopic("odometry"), "sensor",
      [this](const nav_msgs::msg::Odometry& m) { OnOdometry(m); });
  image_sub_ = CreateSubscription<sensor_msgs::msg::Image>(
      AgentTopic("camera/image_raw"), "sensor",
      [this](const sensor_msgs::msg::Image& m) { OnImage(m); });
  log().Info() << "colors " << colors_file << " (" << colors_.classes.size()
               << " classes), camera at [" << p_BC.transpose() << "] m in base_link, waiting for "
               << AgentTopic("camera/camera_info");
  return CallbackReturn::kSuccess;
}

CallbackReturn ObjectDetectionComponent::OnCleanup() {
  image_sub_.reset();
  info_sub_.reset();
  odometry_sub_.reset();
  detections_pub_.reset();
  detector_.reset();
  camera_.reset();
  poses_.Clear();
  return CallbackReturn::kSuccess;
}

bool ObjectDetectionComponent::Throttle(int64_t* last_ns) const {
  const int64_t now = NowNs();
  if (*last_ns != INT64_MIN && now - *last_ns < runtime::kNsPerS) return false;
  *last_ns = now;
  return true;
}

void ObjectDetectionComponent::OnCameraInfo(const sensor_msgs::msg::CameraInfo& info) {
  ++counters_.camera_infos;
  CameraIntrinsics camera;
  if (std::string e = IntrinsicsFromCameraInfo(info, &camera); !e.empty()) {
    ++counters_.rejected_camera_infos;
    if (Throttle(&last_info_log_ns_)) log().Warn() << "camera_info rejected: " << e;
    return;
  }
  if (camera_ && SameIntrinsics(*camera_, camera) && detector_) return;
  auto detector = std::make_unique<Detector>(colors_, camera, T_BC_, options_);
  if (!detector->ok()) {
    ++counters_.rejected_camera_infos;
    if (Throttle(&last_info_log_ns_)) log().Warn() << "detector: " << detector->error();
    return;
  }
  detector_ = std::move(detector);
  camera_ = camera;
  ++counters_.detector_builds;
  log().Info() << "detector built for " << camera.width << "x" << camera.height << " fx "
               << camera.fx << " fy " << camera.fy;
}

void ObjectDetectionComponent::OnOdometry(const nav_msgs::msg::Odometry& m) {
  const auto& p = m.pose().pose().position();
  const auto& q = m.pose().pose().orientation();
  if (!poses_.Add(StampNs(m.header().stamp()), Eigen::Vector3d(p.x(), p.y(), p.z()),
                  Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z()))) {
    ++counters_.rejected_odometry;
  }
}

void ObjectDetectionComponent::OnImage(const sensor_msgs::msg::Image& image) {
  ++counters_.images;
  if (!detector_) {
    ++counters_.skipped_no_camera_info;
    return;
  }
  const int64_t stamp = StampNs(image.header().stamp());
  Eigen::Isometry3d T_WB;
  if (!poses_.Lookup(stamp, max_pose_age_ns_, &T_WB)) {
    ++counters_.skipped_no_pose;
    if (Throttle(&last_pose_log_ns_)) {
      log().Warn() << "image at " << runtime::NsToS(stamp) << " s skipped: no odometry within "
                   << runtime::NsToS(max_pose_age_ns_) << " s (" << counters_.skipped_no_pose
                   << " so far)";
    }
    return;
  }
  ImageView view;
  view.width = static_cast<int>(image.width());
  view.height = static_cast<int>(image.height());
  view.step = image.step();
  view.encoding = image.encoding();
  view.data = image.data().empty() ? nullptr : image.data().data();
  view.size = image.data().size();
  std::string message;
  if (!detector_->Detect(view, T_WB, &detections_, nullptr, &message)) {
    ++counters_.rejected_images;
    if (Throttle(&last_image_log_ns_)) {
      log().Warn() << "image rejected: " << message << " (" << counters_.rejected_images
                   << " so far)";
    }
    return;
  }
  const Eigen::Isometry3d T_WC = T_WB * T_BC_;
  const double expected_z = options_.ground_height_m + options_.object_height_m;
  const double camera_above = T_WC.translation().z() - expected_z;
  message_.header().stamp(image.header().stamp());
  message_.header().frame_id(agent_id() + "/camera");
  message_.camera_altitude(T_WC.translation().z() - options_.ground_height_m);
  auto& out = message_.detections();
  out.clear();
  for (const Detection& d : detections_) {
    if (out.size() == kMaxDetectionsPerMessage) {
      ++counters_.truncated;
      continue;
    }
    magpie_msgs::msg::ObjectDetection o;
    o.color(d.color);
    o.shape(ShapeCode(d.shape));
    o.u(d.center_px.x());
    o.v(d.center_px.y());
    o.diameter_px((d.u1_px - d.u2_px).norm());
    SetPoint(o.position_camera(), d.p_C);
    SetPoint(o.position_world(), d.p_W);
    // Confidence: how well the blob fits its class, 1 = perfect. The contour's solidity times
    // the altitude-size agreement (1 - |height error| / the tolerated error).
    const double tolerated = options_.size_tolerance * camera_above;
    const double size_fit =
        tolerated > 0.0 ? std::clamp(1.0 - std::abs(d.height_error_m) / tolerated, 0.0, 1.0) : 0.0;
    o.confidence(static_cast<float>(std::clamp(d.solidity, 0.0, 1.0) * size_fit));
    out.push_back(std::move(o));
  }
  if (detections_pub_->Publish(message_)) {
    ++counters_.published;
    counters_.detections += out.size();
  }
}

}  // namespace magpie::perception
