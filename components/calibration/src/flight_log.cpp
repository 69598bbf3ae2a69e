#include "magpie/calibration/flight_log.hpp"

#include <fastdds/rtps/common/SerializedPayload.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <iomanip>
#include <map>
#include <opencv2/calib3d.hpp>
#include <sstream>

#include "magpie/recording/mcap_reader.hpp"
#include "magpie_msgs/msg/object_detections.hpp"
#include "nav_msgs/msg/odometry.hpp"
#include "sensor_msgs/msg/camera_info.hpp"

namespace magpie::calibration {

// --- PoseTrack -------------------------------------------------------------------------------

void PoseTrack::Add(int64_t stamp_ns, const Eigen::Isometry3d& T_WB) {
  if (!stamps_.empty() && stamp_ns < stamps_.back()) {
    ++out_of_order_;
    return;
  }
  stamps_.push_back(stamp_ns);
  positions_.push_back(T_WB.translation());
  attitudes_.push_back(Eigen::Quaterniond(T_WB.linear()).normalized());
}

bool PoseTrack::At(int64_t stamp_ns, int64_t max_gap_ns, Eigen::Isometry3d* T_WB) const {
  if (stamps_.empty() || stamp_ns < stamps_.front() || stamp_ns > stamps_.back()) return false;
  const auto it = std::lower_bound(stamps_.begin(), stamps_.end(), stamp_ns);
  const size_t j = static_cast<size_t>(it - stamps_.begin());
  if (stamps_[j] == stamp_ns) {
    T_WB->linear() = attitudes_[j].toRotationMatrix();
    T_WB->translation() = positions_[j];
    return true;
  }
  const size_t i = j - 1;  // stamps_[i] < stamp_ns < stamps_[j]
  const int64_t gap = stamps_[j] - stamps_[i];
  if (gap > max_gap_ns) return false;
  const double a = static_cast<double>(stamp_ns - stamps_[i]) / static_cast<double>(gap);
  *T_WB = Eigen::Isometry3d::Identity();
  T_WB->linear() = attitudes_[i].slerp(a, attitudes_[j]).toRotationMatrix();
  T_WB->translation() = (1.0 - a) * positions_[i] + a * positions_[j];
  return true;
}

// --- Undistortion ----------------------------------------------------------------------------

bool Undistort(const Pinhole& k, const std::string& model, const std::vector<double>& d,
               std::vector<Eigen::Vector2d>* uv, std::string* error) {
  const bool none = model.empty() || std::all_of(d.begin(), d.end(), [](double x) { return x == 0.0; });
  if (none || uv->empty()) return true;
  cv::Mat K = (cv::Mat_<double>(3, 3) << k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
  std::vector<cv::Point2d> in, out;
  for (const auto& p : *uv) in.emplace_back(p.x(), p.y());
  if (model == "plumb_bob" || model == "rational_polynomial") {
    const size_t n = model == "plumb_bob" ? 5 : 8;
    if (d.size() != n) {
      *error = model + " needs " + std::to_string(n) + " coefficients, got " + std::to_string(d.size());
      return false;
    }
    cv::undistortPoints(in, out, K, cv::Mat(d, true), cv::noArray(), K);
  } else if (model == "equidistant") {
    if (d.size() != 4) {
      *error = "equidistant needs 4 coefficients, got " + std::to_string(d.size());
      return false;
    }
    cv::fisheye::undistortPoints(in, out, K, cv::Mat(d, true), cv::noArray(), K);
  } else {
    *error = "distortion model '" + model + "' (expected plumb_bob, rational_polynomial or equidistant)";
    return false;
  }
  for (size_t i = 0; i < out.size(); ++i) (*uv)[i] = {out[i].x, out[i].y};
  return true;
}

// --- The log ---------------------------------------------------------------------------------

namespace {

template <class PubSub, class Msg>
bool Decode(const std::vector<uint8_t>& data, Msg* msg) {
  PubSub type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(data.size()));
  if (!data.empty()) std::memcpy(payload.data, data.data(), data.size());
  payload.length = static_cast<uint32_t>(data.size());
  return type.deserialize(&payload, msg);
}

template <class Stamp>
int64_t Ns(const Stamp& s) {
  return static_cast<int64_t>(s.sec()) * 1000000000LL + static_cast<int64_t>(s.nanosec());
}

}  // namespace

bool ReadFlightLog(const std::string& path, const std::string& agent, const std::string& pose_topic,
                   FlightLog* out, std::string* error) {
  const std::string odometry_topic = pose_topic.empty() ? "rt/" + agent + "/odometry" : pose_topic;
  const std::string detections_topic = "rt/" + agent + "/object_detections";
  const std::string info_topic = "rt/" + agent + "/camera/camera_info";
  recording::McapReader reader;
  if (!reader.Open(path, error)) return false;
  FlightLog log;
  bool have_info = false;
  std::vector<Eigen::Vector2d> pixels;
  recording::McapMessage m;
  while (reader.Next(&m)) {
    // Channels carry the ROS 2 name (/mav1/odometry) of the DDS topic (rt/mav1/odometry).
    std::string topic = reader.channels().at(m.channel_id).topic;
    if (topic.rfind("/", 0) == 0) topic = "rt" + topic;
    if (topic == odometry_topic) {
      nav_msgs::msg::Odometry o;
      if (!Decode<nav_msgs::msg::OdometryPubSubType>(m.data, &o)) {
        ++log.undecodable;
        continue;
      }
      ++log.odometry_messages;
      const auto& p = o.pose().pose().position();
      const auto& q = o.pose().pose().orientation();
      const Eigen::Quaterniond quat(q.w(), q.x(), q.y(), q.z());
      if (!std::isfinite(p.x() + p.y() + p.z()) || !(std::abs(quat.norm() - 1.0) < 1e-3)) {
        ++log.undecodable;
        continue;
      }
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.linear() = quat.normalized().toRotationMatrix();
      T.translation() = Eigen::Vector3d(p.x(), p.y(), p.z());
      log.poses.Add(Ns(o.header().stamp()), T);
    } else if (topic == detections_topic) {
      magpie_msgs::msg::ObjectDetections d;
      if (!Decode<magpie_msgs::msg::ObjectDetectionsPubSubType>(m.data, &d)) {
        ++log.undecodable;
        continue;
      }
      ++log.detection_messages;
      for (const auto& x : d.detections()) {
        if (!std::isfinite(x.u()) || !std::isfinite(x.v())) continue;
        Detection det;
        det.stamp_ns = Ns(d.header().stamp());
        det.color = x.color();
        det.uv_px = {x.u(), x.v()};
        log.detections.push_back(det);
        log.camera_altitude_m.push_back(d.camera_altitude());
      }
    } else if (topic == info_topic && !have_info) {
      sensor_msgs::msg::CameraInfo info;
      if (!Decode<sensor_msgs::msg::CameraInfoPubSubType>(m.data, &info)) {
        ++log.undecodable;
        continue;
      }
      log.camera = {info.k()[0], info.k()[4], info.k()[2], info.k()[5]};
      log.distortion_model = info.distortion_model();
      log.distortion = info.d();
      log.width = static_cast<int>(info.width());
      log.height = static_cast<int>(info.height());
      have_info = true;
    }
  }
  if (!reader.error().empty() && !reader.truncated()) {
    *error = path + ": " + reader.error();
    return false;
  }
  if (!have_info) {
    *error = path + ": no " + info_topic + " (the camera's calibration; record it with the flight)";
    return false;
  }
  if (!(log.camera.fx > 0.0 && log.camera.fy > 0.0)) {
    *error = path + ": " + info_topic + ": fx and fy must be > 0 (got " + std::to_string(log.camera.fx) + ", " +
             std::to_string(log.camera.fy) + ")";
    return false;
  }
  if (log.poses.size() == 0) {
    *error = path + ": no " + odometry_topic + " (the state estimate)";
    return false;
  }
  if (log.detection_messages == 0) {
    *error = path + ": no " + detections_topic + " (the detector's output)";
    return false;
  }
  for (const auto& d : log.detections) pixels.push_back(d.uv_px);
  std::string bad;
  if (!Undistort(log.camera, log.distortion_model, log.distortion, &pixels, &bad)) {
    *error = path + ": " + info_topic + ": " + bad;
    return false;
  }
  for (size_t i = 0; i < pixels.size(); ++i) log.detections[i].uv_px = pixels[i];
  *out = std::move(log);
  return true;
}

// --- The calibration -------------------------------------------------------------------------

bool CalibrateCameraMount(const FlightLog& log, const std::vector<SurveyedDisc>& survey,
                          const CalibrationOptions& options, CalibrationResult* result, std::string* error) {
  CalibrationResult r;
  r.detections = static_cast<int>(log.detections.size());
  std::vector<Detection> used;
  std::vector<Eigen::Isometry3d> poses;
  const int64_t max_gap_ns = static_cast<int64_t>(options.max_pose_gap_s * 1e9);
  for (size_t i = 0; i < log.detections.size(); ++i) {
    if (i < log.camera_altitude_m.size() && !(log.camera_altitude_m[i] >= options.min_altitude_m)) {
      ++r.low;
      continue;
    }
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    if (!log.poses.At(log.detections[i].stamp_ns, max_gap_ns, &T)) {
      ++r.without_pose;
      continue;
    }
    used.push_back(log.detections[i]);
    poses.push_back(T);
  }
  AssociationOptions first;
  first.gate_px = options.first_gate_px;
  std::vector<Sighting> sightings = Associate(used, poses, survey, log.camera, options.initial, first, &r.unmatched_first);
  r.matched_first = static_cast<int>(sightings.size());
  MountSolveResult round1;
  if (!SolveCameraMount(sightings, log.camera, options.initial, options.solve, &round1, error)) {
    if (error) *error = "first round (matched at the initial mount, gate " + std::to_string(options.first_gate_px) + " px): " + *error;
    return false;
  }
  r.rms_initial_px = round1.rms_before_px;
  AssociationOptions second;
  second.gate_px = options.second_gate_px;
  sightings = Associate(used, poses, survey, log.camera, round1.mount, second, &r.unmatched_second);
  if (!SolveCameraMount(sightings, log.camera, round1.mount, options.solve, &r.solve, error)) {
    if (error) *error = "second round (matched at the first round's mount, gate " + std::to_string(options.second_gate_px) + " px): " + *error;
    return false;
  }
  r.per_disc.assign(survey.size(), 0);
  for (const auto& s : sightings) ++r.per_disc[static_cast<size_t>(s.disc)];
  *result = r;
  return true;
}

// --- Survey ----------------------------------------------------------------------------------

bool ReadSurvey(const std::string& path, std::vector<SurveyedDisc>* out, std::string* error) {
  auto at = [&](const YAML::Node& n, const std::string& key, const std::string& expected) {
    std::ostringstream s;
    s << path;
    if (n.IsDefined() && n.Mark().line >= 0) s << ":" << n.Mark().line + 1;
    s << ": " << key << ": expected " << expected;
    *error = s.str();
    return false;
  };
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    *error = path + ": cannot be read";
    return false;
  } catch (const YAML::Exception& e) {
    *error = path + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg;
    return false;
  }
  if (!root.IsMap() || !root["discs"]) return at(root, "discs", "a list of {color, position_m}");
  const YAML::Node discs = root["discs"];
  if (!discs.IsSequence() || discs.size() == 0) return at(discs, "discs", "a non-empty list of {color, position_m}");
  for (const auto& kv : root) {
    if (kv.first.as<std::string>() != "discs") return at(kv.first, kv.first.as<std::string>(), "no other key than discs");
  }
  std::vector<SurveyedDisc> result;
  for (size_t i = 0; i < discs.size(); ++i) {
    const YAML::Node d = discs[i];
    const std::string key = "discs[" + std::to_string(i) + "]";
    if (!d.IsMap()) return at(d, key, "a map {color, position_m}");
    for (const auto& kv : d) {
      const std::string k = kv.first.as<std::string>();
      if (k != "color" && k != "position_m") return at(kv.first, key + "." + k, "only color and position_m");
    }
    SurveyedDisc s;
    if (!d["color"] || !d["color"].IsScalar() || d["color"].as<std::string>().empty()) {
      return at(d["color"].IsDefined() ? d["color"] : d, key + ".color", "a colour name (as the detector's classes)");
    }
    s.color = d["color"].as<std::string>();
    const YAML::Node p = d["position_m"];
    if (!p || !p.IsSequence() || p.size() != 3) {
      return at(p.IsDefined() ? p : d, key + ".position_m", "[x, y, z] in metres (ENU, the top face's centre)");
    }
    for (int j = 0; j < 3; ++j) {
      double v = 0.0;
      try {
        v = p[j].as<double>();
      } catch (const YAML::Exception&) {
        return at(p[j], key + ".position_m[" + std::to_string(j) + "]", "a finite number [m]");
      }
      if (!std::isfinite(v)) return at(p[j], key + ".position_m[" + std::to_string(j) + "]", "a finite number [m]");
      s.p_W_m[j] = v;
    }
    for (size_t k = 0; k < result.size(); ++k) {
      if ((result[k].p_W_m - s.p_W_m).norm() < 1e-6) {
        return at(p, key + ".position_m", "a position not given before (discs[" + std::to_string(k) + "] is there)");
      }
    }
    result.push_back(s);
  }
  *out = std::move(result);
  return true;
}

std::string SurveyYaml(const std::vector<SurveyedDisc>& discs) {
  std::ostringstream y;
  y << std::setprecision(10) << "# Surveyed discs: colour and the centre of the top face in the world frame (ENU) [m].\n"
    << "discs:\n";
  for (const auto& d : discs) {
    y << "  - {color: " << d.color << ", position_m: [" << d.p_W_m.x() << ", " << d.p_W_m.y() << ", " << d.p_W_m.z()
      << "]}\n";
  }
  return y.str();
}

std::string MountYaml(const CameraMount& mount, const std::string& comment) {
  std::ostringstream y;
  y << std::setprecision(8);
  std::istringstream lines(comment);
  std::string line;
  while (std::getline(lines, line)) y << "# " << line << "\n";
  y << "components:\n  object_detection:\n    parameters:\n"
    << "      camera_position_B_m: [" << mount.p_BC_m.x() << ", " << mount.p_BC_m.y() << ", " << mount.p_BC_m.z()
    << "]      # m, optical centre in the body frame\n"
    << "      camera_rpy_offset_rad: [" << mount.rpy_offset_rad.x() << ", " << mount.rpy_offset_rad.y() << ", "
    << mount.rpy_offset_rad.z() << "]  # rad, from the nadir mounting\n";
  return y.str();
}

}  // namespace magpie::calibration
