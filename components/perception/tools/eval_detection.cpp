// magpie_eval_detection: the detector on frames rendered by the simulator's camera renderer
// (sim/render), reproducing the paper's Fig. "detection error".
//
//   magpie_eval_detection --seed N --frames K --resolution WxH --report FILE.json
//       [--plot FILE.png] [--colors bringup/config/colors.yaml] [--altitude-min 3]
//       [--altitude-max 10] [--tilt-deg 15] [--stride S] [--band B] [--edge-variance PX2]
//       [--samples DIR] [--write-gripper-mask FILE.png] [--plane-fusion 0|1] [--pose-sigma-m S] [--attitude-sigma-deg D]
//       [--ground-contrast C] [--noise-sigma S] [--vignetting V]   (renderer overrides)
//       [--true-mount X,Y,Z,R,P,Y] [--mount X,Y,Z,R,P,Y]
//
// Each frame: a random MAV pose (altitude uniform in [altitude-min, altitude-max] m, roll and
// pitch uniform within +-tilt-deg, any yaw), the standard downward camera (CameraModel::Default,
// 90 deg HFOV, barrel distortion, vignetting, noise, gripper in view), 6 discs (diameter 0.2 m,
// red/green/blue/yellow) anywhere in or partly outside the image, 6 distractors (squares,
// rectangles, triangles, stripes in disc and other colours), one of four ground textures.
// Ground truth: a disc is "fully in view" if its whole rim projects at least 3 px inside the
// image and clear of the gripper. A detection is a true positive if it lies within the image
// radius of a same-coloured disc's projected centre, otherwise a false positive.
//   precision = TP / detections, recall = TP(fully in view) / discs fully in view,
//   error = |p_W - truth| (3D), split by whether the disc centre is in the central third of the
//   image (both axes), p95 over frames;
//   ms_per_frame / baseline_ms_per_frame: mean thread CPU time of Detector::Detect and of the
//   plain OpenCV pipeline (BaselineDetect: cvtColor Lab, inRange, open, contours, moments) on
//   the same frames, one thread (cv::setNumThreads(1)); wall-clock means are reported too.
// The detector fuses the size-derived depth with the ray-plane depth (DetectorOptions::
// plane_fusion); the paper's size-only errors are reported alongside (`*_size_only`) from the same
// detections. --pose-sigma-m / --attitude-sigma-deg perturb the pose handed to the detector (not
// the rendering) by Gaussian noise per axis, as a state estimate would (default 0: the detector's
// own error, as in the paper's figure). --true-mount is the camera mount the frames are rendered
// with, --mount the one the detector is given (object_detection's camera_position_B_m and
// camera_rpy_offset_rad; default: both nadir at the body's origin): a miscalibrated camera, or a
// calibration's result (docs/hardware.md "Calibration").
// --write-gripper-mask FILE.png writes the gripper's footprint in the simulated camera at
// --resolution (non-zero = hidden, dilated by 4 px) for object_detection's occlusion_mask_file,
// and exits.
// --samples DIR writes a colour-fitting image and prints the magpie_tune_colors command that fits
// colors.yaml to the renderer's colour table (see components/perception/README.md).
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "magpie/common/cli.hpp"
#include "magpie/object_detection/camera_mount.hpp"
#include "magpie/perception/color_table.hpp"
#include "magpie/perception/detector.hpp"
#include "magpie/sim/camera_model.hpp"
#include "magpie/sim/renderer.hpp"
#include "tool_common.hpp"

namespace fs = std::filesystem;
using namespace magpie::perception;  // NOLINT: tool main
namespace sim = magpie::sim;

namespace {

const char* kDiscColors[] = {"red", "green", "blue", "yellow"};
const char* kDistractorColors[] = {"white",     "orange", "brown", "grey", "black",  "light_grey",
                                   "dark_grey", "red",    "green", "blue", "yellow", "metal"};
const char* kGrounds[] = {"sand", "grass", "asphalt", "concrete"};
constexpr double kDiscDiameterM = 0.2;

double ThreadCpuMs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

double WallMs() {
  return std::chrono::duration<double, std::milli>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

double Mean(const std::vector<double>& v) {
  if (v.empty()) return std::nan("");
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

CameraIntrinsics ToIntrinsics(const sim::CameraModel& c) {
  CameraIntrinsics k;
  k.width = c.width;
  k.height = c.height;
  k.fx = c.fx;
  k.fy = c.fy;
  k.cx = c.cx;
  k.cy = c.cy;
  k.k1 = c.d[0];
  k.k2 = c.d[1];
  k.p1 = c.d[2];
  k.p2 = c.d[3];
  k.k3 = c.d[4];
  return k;
}

struct Truth {
  Eigen::Vector3d p_W;
  std::string color;
  Eigen::Vector2d center_px;
  double radius_px = 0;
  bool full = false;     // fully in view
  bool visible = false;  // centre projects into the image
  bool matched = false;
};

struct ErrorSample {
  double altitude_m, u, v, error_m;
  bool center;
  double error_size_m;  // the paper's size-only estimate
};

int Usage(const char* msg) {
  std::fprintf(stderr,
               "magpie_eval_detection: %s\nusage: magpie_eval_detection --seed N --frames K "
               "--resolution WxH --report FILE.json [--plot FILE.png] [--colors FILE] "
               "[--altitude-min M] [--altitude-max M] [--tilt-deg D] [--stride S] "
               "[--samples DIR]\n",
               msg);
  return 2;
}

// Heatmap of the median error over the image plane, one panel per altitude band.
void WritePlot(const std::string& path, const std::vector<ErrorSample>& samples, int width,
               int height, const std::vector<std::pair<double, double>>& bands) {
  constexpr int kCellsX = 16, kCellsY = 12, kPanelW = 480, kPanelH = 360, kMarginL = 70,
                kMarginT = 50, kMarginB = 60, kGap = 90, kBarW = 110;
  const int panels = static_cast<int>(bands.size());
  const int cols = std::min(panels, 2);
  const int rows = (panels + cols - 1) / cols;
  const int img_w = kMarginL + cols * (kPanelW + kGap) + kBarW;
  const int img_h = rows * (kMarginT + kPanelH + kMarginB) + 40;
  cv::Mat img(img_h, img_w, CV_8UC3, cv::Scalar(255, 255, 255));
  // Colour scale: 0 .. 50 mm (errors above are saturated), jet colour map.
  constexpr double kMaxMm = 50.0;
  auto color_of = [&](double mm) {
    cv::Mat v(1, 1, CV_8U, cv::Scalar(static_cast<int>(std::clamp(mm / kMaxMm, 0.0, 1.0) * 255)));
    cv::Mat c;
    cv::applyColorMap(v, c, cv::COLORMAP_JET);
    const cv::Vec3b b = c.at<cv::Vec3b>(0, 0);
    return cv::Scalar(b[0], b[1], b[2]);
  };
  const auto font = cv::FONT_HERSHEY_SIMPLEX;
  cv::putText(img, "Detection error |p_W - truth| [mm], median per image cell (blank: none)",
              cv::Point(kMarginL, 25), font, 0.55, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  for (int p = 0; p < panels; ++p) {
    const int ox = kMarginL + (p % cols) * (kPanelW + kGap);
    const int oy = 40 + (p / cols) * (kMarginT + kPanelH + kMarginB) + kMarginT;
    std::vector<std::vector<double>> cells(kCellsX * kCellsY);
    for (const ErrorSample& s : samples) {
      if (s.altitude_m < bands[p].first || s.altitude_m >= bands[p].second) continue;
      const int cx = std::clamp(static_cast<int>(s.u / width * kCellsX), 0, kCellsX - 1);
      const int cy = std::clamp(static_cast<int>(s.v / height * kCellsY), 0, kCellsY - 1);
      cells[static_cast<size_t>(cy * kCellsX + cx)].push_back(1e3 * s.error_m);
    }
    for (int cy = 0; cy < kCellsY; ++cy) {
      for (int cx = 0; cx < kCellsX; ++cx) {
        const auto& c = cells[static_cast<size_t>(cy * kCellsX + cx)];
        const cv::Rect r(ox + cx * kPanelW / kCellsX, oy + cy * kPanelH / kCellsY,
                         kPanelW / kCellsX, kPanelH / kCellsY);
        if (c.empty()) continue;
        cv::rectangle(img, r, color_of(Percentile(c, 0.5)), cv::FILLED);
      }
    }
    cv::rectangle(img, cv::Rect(ox, oy, kPanelW, kPanelH), cv::Scalar(0, 0, 0), 1);
    // Axes: u to the right, v down, pixel units.
    for (int k = 0; k <= 4; ++k) {
      const int x = ox + k * kPanelW / 4, y = oy + k * kPanelH / 4;
      cv::line(img, cv::Point(x, oy + kPanelH), cv::Point(x, oy + kPanelH + 5),
               cv::Scalar(0, 0, 0));
      cv::putText(img, std::to_string(k * width / 4), cv::Point(x - 14, oy + kPanelH + 20), font,
                  0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
      cv::line(img, cv::Point(ox - 5, y), cv::Point(ox, y), cv::Scalar(0, 0, 0));
      cv::putText(img, std::to_string(k * height / 4), cv::Point(ox - 45, y + 4), font, 0.4,
                  cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    }
    cv::putText(img, "u [px]", cv::Point(ox + kPanelW / 2 - 20, oy + kPanelH + 42), font, 0.45,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    cv::putText(img, "v [px]", cv::Point(ox - 65, oy - 24), font, 0.45, cv::Scalar(0, 0, 0), 1,
                cv::LINE_AA);
    char title[96];
    std::snprintf(title, sizeof(title), "altitude %.1f - %.1f m", bands[p].first, bands[p].second);
    cv::putText(img, title, cv::Point(ox + kPanelW / 2 - 70, oy - 10), font, 0.5,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  // Colour bar.
  const int bx = img_w - kBarW + 20, by = 40 + kMarginT, bh = kPanelH;
  for (int y = 0; y < bh; ++y) {
    cv::line(img, cv::Point(bx, by + y), cv::Point(bx + 20, by + y),
             color_of(kMaxMm * (1.0 - static_cast<double>(y) / bh)));
  }
  cv::rectangle(img, cv::Rect(bx, by, 20, bh), cv::Scalar(0, 0, 0), 1);
  for (int k = 0; k <= 5; ++k) {
    const int y = by + bh - k * bh / 5;
    char label[16];
    std::snprintf(label, sizeof(label), "%s%d", k == 5 ? ">=" : "",
                  static_cast<int>(k * kMaxMm / 5));
    cv::putText(img, label, cv::Point(bx + 25, y + 4), font, 0.4, cv::Scalar(0, 0, 0), 1,
                cv::LINE_AA);
  }
  cv::putText(img, "mm", cv::Point(bx, by - 8), font, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::imwrite(path, img);
}

// Gripper footprint in the image (dilated by 4 px): an empty scene rendered on black ground
// without noise; the gripper is whatever is not black.
cv::Mat GripperMask(const sim::CameraModel& camera, const Eigen::Isometry3d& T_BC) {
  sim::RenderOptions ro;
  ro.ground_color = "black";
  ro.noise_sigma = 0.0;
  ro.ground_contrast = 0.0;
  sim::Renderer r(camera, ro);
  cv::Mat rgb, gray, mask;
  r.Render(tools::PoseFromXyzRpy(0, 0, 5.0, 0, 0, 0) * T_BC, sim::Scene(), 0, &rgb);
  cv::cvtColor(rgb, gray, cv::COLOR_RGB2GRAY);
  mask = gray > 25;
  cv::dilate(mask, mask, cv::Mat(), cv::Point(-1, -1), 4);
  return mask;
}

}  // namespace

int main(int argc, char** argv) {
  std::uint64_t seed = 1;
  int frames = 200, width = 1024, height = 768, stride = 0, band = -1;
  double altitude_min = 3.0, altitude_max = 10.0, tilt_deg = 15.0;
  double pose_sigma_m = 0.0, attitude_sigma_deg = 0.0;
  int plane_fusion = 1;
  // Renderer overrides for diagnostics (negative: the renderer's defaults).
  double ground_contrast = -1.0, noise_sigma = -1.0, vignetting = -1.0, edge_variance = -1.0;
  std::string report, plot, samples_dir, mask_out;
  // Camera mounts as x,y,z [m], roll,pitch,yaw offset [rad] (object_detection's parameters):
  // the renderer's (the true one) and the detector's (what it was told); empty: nadir at B's origin.
  std::string true_mount_text, mount_text;
  std::string colors_path = std::string(MAGPIE_SOURCE_DIR) + "/bringup/config/colors.yaml";
  // Strict numbers (magpie/common/cli.hpp): the whole value, finite, in range, else a usage
  // error naming the option.
  std::string bad_value;
  auto real = [&](const std::string& name, const std::string& v, double lo, double hi,
                  double* out) {
    if (magpie::common::ParseDoubleArg(v, lo, hi, out)) return true;
    std::ostringstream m;
    m << name << ": expected a number in [" << lo << ", " << hi << "], got '" << v << "'";
    bad_value = m.str();
    return false;
  };
  auto integer = [&](const std::string& name, const std::string& v, long long lo, long long hi,
                     int* out) {
    long long x = 0;
    if (magpie::common::ParseIntArg(v, lo, hi, &x)) {
      *out = static_cast<int>(x);
      return true;
    }
    bad_value = name + ": expected an integer in [" + std::to_string(lo) + ", " +
                std::to_string(hi) + "], got '" + v + "'";
    return false;
  };
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) return Usage(("missing value for " + a).c_str());
    const std::string v = argv[++i];
    if (a == "--seed") {
      long long s = 0;
      if (!magpie::common::ParseIntArg(v, 0, std::numeric_limits<long long>::max(), &s)) {
        return Usage(("--seed: expected an integer >= 0, got '" + v + "'").c_str());
      }
      seed = static_cast<std::uint64_t>(s);
    } else if (a == "--frames") {
      if (!integer(a, v, 1, 1000000, &frames)) return Usage(bad_value.c_str());
    } else if (a == "--resolution") {
      if (std::sscanf(v.c_str(), "%dx%d", &width, &height) != 2) {
        return Usage("--resolution expects WxH");
      }
    } else if (a == "--report") {
      report = v;
    } else if (a == "--plot") {
      plot = v;
    } else if (a == "--colors") {
      colors_path = v;
    } else if (a == "--altitude-min") {
      if (!real(a, v, 0.1, 1000.0, &altitude_min)) return Usage(bad_value.c_str());
    } else if (a == "--altitude-max") {
      if (!real(a, v, 0.1, 1000.0, &altitude_max)) return Usage(bad_value.c_str());
    } else if (a == "--tilt-deg") {
      if (!real(a, v, 0.0, 89.0, &tilt_deg)) return Usage(bad_value.c_str());
    } else if (a == "--stride") {
      if (!integer(a, v, 0, 1000, &stride)) return Usage(bad_value.c_str());
    } else if (a == "--edge-variance") {
      if (!real(a, v, -1.0, 1e6, &edge_variance)) return Usage(bad_value.c_str());
    } else if (a == "--band") {
      if (!integer(a, v, -1, 10000, &band)) return Usage(bad_value.c_str());
    } else if (a == "--ground-contrast") {
      if (!real(a, v, -1.0, 1.0, &ground_contrast)) return Usage(bad_value.c_str());
    } else if (a == "--noise-sigma") {
      if (!real(a, v, -1.0, 255.0, &noise_sigma)) return Usage(bad_value.c_str());
    } else if (a == "--vignetting") {
      if (!real(a, v, -1.0, 1.0, &vignetting)) return Usage(bad_value.c_str());
    } else if (a == "--plane-fusion") {
      if (!integer(a, v, 0, 1, &plane_fusion)) return Usage(bad_value.c_str());
    } else if (a == "--pose-sigma-m") {
      if (!real(a, v, 0.0, 10.0, &pose_sigma_m)) return Usage(bad_value.c_str());
    } else if (a == "--attitude-sigma-deg") {
      if (!real(a, v, 0.0, 90.0, &attitude_sigma_deg)) return Usage(bad_value.c_str());
    } else if (a == "--write-gripper-mask") {
      mask_out = v;
    } else if (a == "--samples") {
      samples_dir = v;
    } else if (a == "--true-mount") {
      true_mount_text = v;
    } else if (a == "--mount") {
      mount_text = v;
    } else {
      return Usage(("unknown argument " + a).c_str());
    }
  }
  if (frames < 1) return Usage("--frames expects >= 1");
  if (!(altitude_min > 0.5 && altitude_max >= altitude_min)) {
    return Usage("--altitude-min/--altitude-max expect 0.5 < min <= max [m]");
  }
  if (report.empty() && samples_dir.empty() && mask_out.empty()) {
    return Usage("--report is required");
  }
  if (!(pose_sigma_m >= 0.0 && pose_sigma_m <= 10.0) ||
      !(attitude_sigma_deg >= 0.0 && attitude_sigma_deg <= 10.0)) {
    return Usage("--pose-sigma-m expects [0, 10] m, --attitude-sigma-deg [0, 10] deg");
  }
  if (plane_fusion != 0 && plane_fusion != 1) return Usage("--plane-fusion expects 0 or 1");
  cv::setNumThreads(1);

  const sim::CameraModel sim_camera = sim::CameraModel::Default(width, height);
  if (std::string e = sim_camera.Validate(); !e.empty()) return Usage(e.c_str());
  const CameraIntrinsics camera = ToIntrinsics(sim_camera);
  Eigen::Isometry3d T_BC_true = tools::DownwardCameraMount(), T_BC = T_BC_true;
  for (auto [text, out, name] : {std::tuple{&true_mount_text, &T_BC_true, "--true-mount"},
                                 std::tuple{&mount_text, &T_BC, "--mount"}}) {
    if (text->empty()) continue;
    std::vector<double> v;
    std::stringstream in(*text);
    std::string part;
    bool bad = false;
    while (std::getline(in, part, ',')) {
      double x = 0.0;
      bad |= !magpie::common::ParseDoubleArg(part, -4.0, 4.0, &x);
      v.push_back(x);
    }
    if (bad || v.size() != 6) {
      return Usage((std::string(name) + " expects x,y,z [m],roll,pitch,yaw [rad], each in [-4, 4]").c_str());
    }
    *out = magpie::perception::CameraMountT_BC({v[0], v[1], v[2]}, {v[3], v[4], v[5]});
  }
  if (mount_text.empty()) T_BC = T_BC_true;  // the detector told the truth unless --mount
  if (!mask_out.empty()) {
    const cv::Mat mask = GripperMask(sim_camera, T_BC_true);
    if (!cv::imwrite(mask_out, mask)) {
      std::fprintf(stderr, "%s: cannot write\n", mask_out.c_str());
      return 1;
    }
    std::printf("wrote %s (%dx%d, %d px hidden by the gripper)\n", mask_out.c_str(), mask.cols,
                mask.rows, cv::countNonZero(mask));
    return 0;
  }

  // ---- Colour-fitting samples: large discs of every colour spread over the image. ----
  if (!samples_dir.empty()) {
    fs::create_directories(samples_dir);
    sim::RenderOptions ro;
    sim::Renderer renderer(sim_camera, ro);
    const Eigen::Isometry3d T_WB = tools::PoseFromXyzRpy(0, 0, 3.0, 0, 0, 0);
    const Eigen::Isometry3d T_WC = T_WB * T_BC_true;
    sim::Scene scene;
    std::map<std::string, std::string> rects;
    // A grid over the whole image, corners included (vignetting is strongest there), skipping
    // the gripper.
    const cv::Mat gripper = GripperMask(sim_camera, T_BC_true);
    const int nx = 10, ny = 8, margin = 16;
    int k = 0;
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        const double u = margin + i * (width - 1.0 - 2 * margin) / (nx - 1);
        const double v = margin + j * (height - 1.0 - 2 * margin) / (ny - 1);
        const int half = std::max(2, static_cast<int>(0.15 * camera.fx * 0.2 / 3.0));
        const cv::Rect area(static_cast<int>(u) - 3 * half, static_cast<int>(v) - 3 * half,
                            6 * half, 6 * half);
        if (cv::countNonZero(gripper(area & cv::Rect(0, 0, width, height))) > 0) continue;
        Eigen::Vector2d g;
        if (!renderer.GroundPointAtPixel(T_WC, u, v, false, &g)) continue;
        sim::Disc d;
        d.center_W = Eigen::Vector3d(g.x(), g.y(), 0.0);
        d.diameter_m = 0.2;
        d.color = kDiscColors[k++ % 4];
        scene.discs.push_back(d);
        const auto uv = sim_camera.Project(T_WC.inverse() * d.center_W);
        char r[64];
        std::snprintf(r, sizeof(r), ":%d,%d,%d,%d", static_cast<int>(uv->x()) - half,
                      static_cast<int>(uv->y()) - half, 2 * half, 2 * half);
        rects[d.color] += r;
      }
    }
    cv::Mat rgb, bgr;
    renderer.Render(T_WC, scene, seed, &rgb);
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    const std::string path = (fs::path(samples_dir) / "color_samples.png").string();
    cv::imwrite(path, bgr);
    // The camera as a ROS camera_info YAML, so magpie_tune_colors can check the 3D positions
    // (the samples are taken from --altitude 3, nadir, yaw 0).
    const std::string info = (fs::path(samples_dir) / "camera_info.yaml").string();
    {
      std::ofstream ci(info);
      ci << std::setprecision(12) << "image_width: " << width << "\nimage_height: " << height
         << "\ncamera_name: sim_down\ncamera_matrix: {rows: 3, cols: 3, data: [" << camera.fx
         << ", 0, " << camera.cx << ", 0, " << camera.fy << ", " << camera.cy
         << ", 0, 0, 1]}\ndistortion_model: plumb_bob\ndistortion_coefficients: {rows: 1, "
            "cols: 5, data: ["
         << camera.k1 << ", " << camera.k2 << ", " << camera.p1 << ", " << camera.p2 << ", "
         << camera.k3 << "]}\n";
    }
    std::printf("wrote %s and %s (discs at 3 m, nadir); fit with:\nmagpie_tune_colors --input %s",
                path.c_str(), info.c_str(), path.c_str());
    for (const auto& [name, r] : rects) std::printf(" --fit %s%s", name.c_str(), r.c_str());
    std::printf(" --fit-margin 4 --fit-slices 4 --write-colors colors.yaml\n");
    if (report.empty()) return 0;
  }

  ColorTable table;
  if (std::string e = LoadColorTableYaml(colors_path, &table); !e.empty()) {
    std::fprintf(stderr, "%s\n", e.c_str());
    return 1;
  }
  const cv::Mat gripper_mask = GripperMask(sim_camera, T_BC_true);
  DetectorOptions options;
  if (stride > 0) options.candidate_stride = stride;
  // The gripper's footprint is known on the real MAV too (fixed in the camera frame).
  options.occlusion_mask = gripper_mask;
  if (band >= 0) options.subpixel_band_px = band;
  // The renderer anti-aliases with a linear coverage ramp 1 px wide across each edge
  // (sim/render: coverage = clamp(0.5 + signed distance)); for a disc it adds 5/48 px^2 to the
  // second moments instead of an ideal pixel's 1/12 (derivation in docs/perception.md). This
  // is the simulated camera's edge-spread calibration, as a real camera's PSF would be.
  options.edge_variance_px2 = edge_variance >= 0 ? edge_variance : 5.0 / 48.0;
  options.plane_fusion = plane_fusion == 1;
  Detector detector(table, camera, T_BC, options);
  if (!detector.ok()) {
    std::fprintf(stderr, "detector: %s\n", detector.error().c_str());
    return 1;
  }
  std::vector<std::unique_ptr<sim::Renderer>> renderers;
  for (const char* ground : kGrounds) {
    sim::RenderOptions ro;
    ro.ground_color = ground;
    if (ground_contrast >= 0) ro.ground_contrast = ground_contrast;
    if (noise_sigma >= 0) ro.noise_sigma = noise_sigma;
    if (vignetting >= 0) ro.vignetting_strength = vignetting;
    renderers.push_back(std::make_unique<sim::Renderer>(sim_camera, ro));
  }
  std::mt19937_64 rng(seed);
  std::mt19937_64 pose_rng(seed + 0x5eed);  // separate stream: the scenes do not change with it
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double tilt = tilt_deg * M_PI / 180.0;
  std::vector<ErrorSample> errors;
  std::vector<double> ms, ms_wall, base_ms, base_wall;
  long tp = 0, fp = 0, gt_full = 0, tp_full = 0;
  std::map<std::string, long> fp_by_color;
  struct GroundStats {
    int frames = 0;
    double ms = 0.0, candidates = 0.0;
  };
  std::map<std::string, GroundStats> ground_stats;
  std::uint64_t candidates_before = 0;
  std::vector<double> height_errors, horizontal_errors;
  cv::Mat rgb;
  std::vector<Detection> detections, rejected;
  std::vector<BaselineBlob> blobs;
  for (int f = 0; f < frames; ++f) {
    const double altitude = altitude_min + (altitude_max - altitude_min) * unit(rng);
    const Eigen::Isometry3d T_WB = tools::PoseFromXyzRpy(
        100.0 * (unit(rng) - 0.5), 100.0 * (unit(rng) - 0.5), altitude, tilt * (2 * unit(rng) - 1),
        tilt * (2 * unit(rng) - 1), M_PI * (2 * unit(rng) - 1));
    const Eigen::Isometry3d T_WC = T_WB * T_BC_true;
    const Eigen::Isometry3d T_CW = T_WC.inverse();
    sim::Renderer& renderer = *renderers[static_cast<size_t>(f) % renderers.size()];
    // Objects at random pixels (10 % beyond the border so some are cut), kept apart.
    sim::Scene scene;
    std::vector<std::pair<Eigen::Vector2d, double>> placed;  // ground xy, keep-out radius
    auto place = [&](double radius_m, Eigen::Vector2d* g) {
      for (int attempt = 0; attempt < 50; ++attempt) {
        const double u = (1.2 * unit(rng) - 0.1) * width, v = (1.2 * unit(rng) - 0.1) * height;
        if (!renderer.GroundPointAtPixel(T_WC, u, v, false, g)) continue;
        bool clear = true;
        for (const auto& [p, r] : placed) clear = clear && (p - *g).norm() > r + radius_m + 0.05;
        if (!clear) continue;
        placed.emplace_back(*g, radius_m);
        return true;
      }
      return false;
    };
    for (int k = 0; k < 6; ++k) {
      Eigen::Vector2d g;
      if (!place(0.5 * kDiscDiameterM, &g)) continue;
      sim::Disc d;
      d.center_W = Eigen::Vector3d(g.x(), g.y(), 0.0);
      d.diameter_m = kDiscDiameterM;
      d.color = kDiscColors[static_cast<size_t>(unit(rng) * 4) % 4];
      scene.discs.push_back(d);
    }
    for (int k = 0; k < 6; ++k) {
      sim::Distractor d;
      d.kind = static_cast<sim::Distractor::Kind>(static_cast<int>(unit(rng) * 4) % 4);
      d.size_m = 0.15 + 0.35 * unit(rng);
      d.aspect =
          d.kind == sim::Distractor::kStripe ? 0.05 + 0.1 * unit(rng) : 0.3 + 0.5 * unit(rng);
      d.yaw_rad = M_PI * unit(rng);
      d.color = kDistractorColors[static_cast<size_t>(unit(rng) * 12) % 12];
      Eigen::Vector2d g;
      if (!place(0.75 * d.size_m, &g)) continue;
      d.center_W = Eigen::Vector3d(g.x(), g.y(), 0.0);
      scene.distractors.push_back(d);
    }
    renderer.Render(T_WC, scene, seed * 1000003u + static_cast<std::uint64_t>(f), &rgb);

    if (const char* dump = std::getenv("MAGPIE_EVAL_DUMP");
        dump != nullptr && std::atoi(dump) == f) {
      cv::Mat bgr;
      cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
      cv::imwrite("eval_frame.png", bgr);
    }
    // Ground truth in the image.
    std::vector<Truth> truth;
    for (const sim::Disc& d : scene.discs) {
      Truth t;
      t.p_W = d.center_W;
      t.color = d.color;
      const auto c = sim_camera.Project(T_CW * d.center_W);
      if (!c) continue;
      t.center_px = *c;
      t.visible = c->x() >= 0 && c->y() >= 0 && c->x() <= width - 1 && c->y() <= height - 1;
      bool full = true;
      double r_px = 0.0;
      for (int k = 0; k < 32; ++k) {
        const double a = 2.0 * M_PI * k / 32.0;
        const Eigen::Vector3d rim =
            d.center_W + 0.5 * d.diameter_m * Eigen::Vector3d(std::cos(a), std::sin(a), 0.0);
        const auto uv = sim_camera.Project(T_CW * rim);
        if (!uv) {
          full = false;
          continue;
        }
        r_px = std::max(r_px, (*uv - *c).norm());
        const int ui = static_cast<int>(std::lround(uv->x())),
                  vi = static_cast<int>(std::lround(uv->y()));
        if (ui < 3 || vi < 3 || ui > width - 4 || vi > height - 4 ||
            gripper_mask.at<std::uint8_t>(vi, ui)) {
          full = false;
        }
      }
      t.full = full;
      t.radius_px = r_px;
      truth.push_back(t);
    }

    const ImageView view = ViewOf(rgb, "rgb8");
    // The pose the detector is given: the truth, or a state estimate's noisy version of it.
    Eigen::Isometry3d T_WB_est = T_WB;
    {
      const double a = attitude_sigma_deg * M_PI / 180.0;
      const Eigen::Vector3d dtheta(a * gauss(pose_rng), a * gauss(pose_rng), a * gauss(pose_rng));
      const Eigen::Vector3d dp(pose_sigma_m * gauss(pose_rng), pose_sigma_m * gauss(pose_rng),
                               pose_sigma_m * gauss(pose_rng));
      if (dtheta.norm() > 0.0) {
        T_WB_est.linear() =
            T_WB.linear() * Eigen::AngleAxisd(dtheta.norm(), dtheta.normalized()).toRotationMatrix();
      }
      T_WB_est.translation() += dp;
    }
    const Eigen::Isometry3d T_WC_est = T_WB_est * T_BC;
    double c0 = ThreadCpuMs(), w0 = WallMs();
    detector.Detect(view, T_WB_est, &detections, &rejected);
    ms.push_back(ThreadCpuMs() - c0);
    {
      GroundStats& g = ground_stats[kGrounds[static_cast<size_t>(f) % renderers.size()]];
      ++g.frames;
      g.ms += ms.back();
      g.candidates += static_cast<double>(detector.stats().candidates - candidates_before);
      candidates_before = detector.stats().candidates;
    }
    ms_wall.push_back(WallMs() - w0);
    c0 = ThreadCpuMs();
    w0 = WallMs();
    BaselineDetect(rgb, table, 10.0, &blobs);
    base_ms.push_back(ThreadCpuMs() - c0);
    base_wall.push_back(WallMs() - w0);

    for (const Detection& d : detections) {
      Truth* best = nullptr;
      double best_px = 1e18;
      for (Truth& t : truth) {
        if (t.color != d.color || t.matched) continue;
        const double dist = (t.center_px - d.center_px).norm();
        if (dist <= std::max(t.radius_px, 2.0) && dist < best_px) {
          best = &t;
          best_px = dist;
        }
      }
      if (best == nullptr) {
        ++fp;
        ++fp_by_color[d.color];
        continue;
      }
      best->matched = true;
      ++tp;
      if (best->full) ++tp_full;
      const bool center =
          best->center_px.x() >= width / 3.0 && best->center_px.x() < 2.0 * width / 3.0 &&
          best->center_px.y() >= height / 3.0 && best->center_px.y() < 2.0 * height / 3.0;
      if (std::getenv("MAGPIE_EVAL_VERBOSE") != nullptr && (d.p_W - best->p_W).norm() > 0.015) {
        std::fprintf(stderr,
                     "error %.3f m frame %d %s at (%.1f, %.1f) major %.2f minor %.2f dz %.3f "
                     "area %.1f ground %s\n",
                     (d.p_W - best->p_W).norm(), f, d.color.c_str(), d.center_px.x(),
                     d.center_px.y(), d.major_px, d.minor_px, d.p_W.z() - best->p_W.z(), d.area_px,
                     kGrounds[static_cast<size_t>(f) % renderers.size()]);
      }
      height_errors.push_back(d.p_W.z() - best->p_W.z());
      horizontal_errors.push_back((d.p_W - best->p_W).head<2>().norm());
      errors.push_back({altitude, best->center_px.x(), best->center_px.y(),
                        (d.p_W - best->p_W).norm(), center,
                        (T_WC_est * d.p_C_size - best->p_W).norm()});
    }
    for (const Truth& t : truth) {
      gt_full += t.full ? 1 : 0;
      if (t.full && !t.matched && std::getenv("MAGPIE_EVAL_VERBOSE") != nullptr) {
        std::fprintf(stderr,
                     "missed frame %d %s at (%.1f, %.1f) r %.1f px altitude %.2f ground %s\n", f,
                     t.color.c_str(), t.center_px.x(), t.center_px.y(), t.radius_px, altitude,
                     kGrounds[static_cast<size_t>(f) % renderers.size()]);
        for (const Detection& d : rejected) {
          if ((d.ellipse_center_px - t.center_px).norm() > 2.0 * t.radius_px + 3.0) continue;
          std::fprintf(stderr,
                       "  rejected %s %s: %s major %.2f minor %.2f residual %.3f "
                       "solidity %.3f height_error %.3f\n",
                       d.color.c_str(), ShapeName(d.shape), RejectReasonName(d.reject), d.major_px,
                       d.minor_px, d.residual, d.solidity, d.height_error_m);
        }
      }
    }
  }

  std::vector<double> e_center, e_border, s_center, s_border;
  for (const ErrorSample& e : errors) {
    (e.center ? e_center : e_border).push_back(e.error_m);
    (e.center ? s_center : s_border).push_back(e.error_size_m);
  }
  const double precision =
      tp + fp > 0 ? static_cast<double>(tp) / static_cast<double>(tp + fp) : 1.0;
  const double recall =
      gt_full > 0 ? static_cast<double>(tp_full) / static_cast<double>(gt_full) : 1.0;
  const double ms_mean = Mean(ms), base_mean = Mean(base_ms);
  // Altitude bands for the plot and the report.
  std::vector<std::pair<double, double>> bands;
  {
    const double edges[] = {0.0, 4.5, 6.0, 8.0, 1e9};
    for (int k = 0; k < 4; ++k) {
      const double lo = std::max(edges[k], altitude_min);
      const double hi = std::min(edges[k + 1], altitude_max + 1e-6);
      if (hi > lo) bands.emplace_back(lo, hi);
    }
  }
  std::string band_json = "[";
  for (size_t b = 0; b < bands.size(); ++b) {
    std::vector<double> c, o, cs, os;
    for (const ErrorSample& e : errors) {
      if (e.altitude_m < bands[b].first || e.altitude_m >= bands[b].second) continue;
      (e.center ? c : o).push_back(e.error_m);
      (e.center ? cs : os).push_back(e.error_size_m);
    }
    char buf[480];
    std::snprintf(buf, sizeof(buf),
                  "%s{\"altitude_min_m\": %.2f, \"altitude_max_m\": %.2f, \"n_center\": %zu, "
                  "\"n_border\": %zu, \"error_center_m_p95\": %s, \"error_border_m_p95\": %s, "
                  "\"error_center_m_p95_size_only\": %s, \"error_border_m_p95_size_only\": %s}",
                  b ? ", " : "", bands[b].first, bands[b].second, c.size(), o.size(),
                  tools::JsonNumber(Percentile(c, 0.95)).c_str(),
                  tools::JsonNumber(Percentile(o, 0.95)).c_str(),
                  tools::JsonNumber(Percentile(cs, 0.95)).c_str(),
                  tools::JsonNumber(Percentile(os, 0.95)).c_str());
    band_json += buf;
  }
  band_json += "]";
  std::string fp_json = "{";
  for (const auto& [name, n] : fp_by_color) {
    fp_json +=
        (fp_json.size() > 1 ? ", " : "") + tools::JsonString(name) + ": " + std::to_string(n);
  }
  fp_json += "}";
  const DetectorStats& s = detector.stats();
  std::string rej_json = "{";
  for (int r = 1; r < 8; ++r) {
    rej_json += std::string(r > 1 ? ", " : "") + "\"" +
                RejectReasonName(static_cast<RejectReason>(r)) +
                "\": " + std::to_string(s.rejected[r]);
  }
  rej_json += "}";

  std::vector<double> abs_height;
  for (double h : height_errors) abs_height.push_back(std::abs(h));
  std::string ground_json = "{";
  for (const auto& [name, g] : ground_stats) {
    char buf[160];
    std::snprintf(buf, sizeof(buf),
                  "%s\"%s\": {\"frames\": %d, \"ms_per_frame\": %.4f, "
                  "\"candidates_per_frame\": %.2f}",
                  ground_json.size() > 1 ? ", " : "", name.c_str(), g.frames,
                  g.ms / std::max(g.frames, 1), g.candidates / std::max(g.frames, 1));
    ground_json += buf;
  }
  ground_json += "}";
  std::ofstream out(report);
  if (!out) {
    std::fprintf(stderr, "%s: cannot write\n", report.c_str());
    return 1;
  }
  out << "{\n"
      << "  \"seed\": " << seed << ",\n  \"frames\": " << frames << ",\n  \"resolution\": \""
      << width << "x" << height << "\",\n"
      << "  \"altitude_m\": [" << altitude_min << ", " << altitude_max << "],\n"
      << "  \"tilt_deg\": " << tilt_deg << ",\n"
      << "  \"candidate_stride\": " << options.candidate_stride << ",\n"
      << "  \"precision\": " << tools::JsonNumber(precision) << ",\n"
      << "  \"recall\": " << tools::JsonNumber(recall) << ",\n"
      << "  \"true_positives\": " << tp << ",\n  \"false_positives\": " << fp << ",\n"
      << "  \"false_positives_by_color\": " << fp_json << ",\n"
      << "  \"discs_fully_in_view\": " << gt_full << ",\n"
      << "  \"detected_fully_in_view\": " << tp_full << ",\n"
      << "  \"error_center_m_p95\": " << tools::JsonNumber(Percentile(e_center, 0.95)) << ",\n"
      << "  \"error_center_m_p50\": " << tools::JsonNumber(Percentile(e_center, 0.5)) << ",\n"
      << "  \"error_border_m_p95\": " << tools::JsonNumber(Percentile(e_border, 0.95)) << ",\n"
      << "  \"error_border_m_p50\": " << tools::JsonNumber(Percentile(e_border, 0.5)) << ",\n"
      << "  \"plane_fusion\": " << (options.plane_fusion ? "true" : "false") << ",\n"
      << "  \"pose_sigma_m\": " << pose_sigma_m << ",\n"
      << "  \"attitude_sigma_deg\": " << attitude_sigma_deg << ",\n"
      << "  \"error_center_m_p95_size_only\": " << tools::JsonNumber(Percentile(s_center, 0.95))
      << ",\n"
      << "  \"error_border_m_p95_size_only\": " << tools::JsonNumber(Percentile(s_border, 0.95))
      << ",\n"
      << "  \"n_center\": " << e_center.size() << ",\n  \"n_border\": " << e_border.size() << ",\n"
      << "  \"by_altitude\": " << band_json << ",\n"
      << "  \"ms_per_frame\": " << tools::JsonNumber(ms_mean) << ",\n"
      << "  \"ms_per_frame_p99\": " << tools::JsonNumber(Percentile(ms, 0.99)) << ",\n"
      << "  \"ms_per_frame_wall\": " << tools::JsonNumber(Mean(ms_wall)) << ",\n"
      << "  \"baseline_ms_per_frame\": " << tools::JsonNumber(base_mean) << ",\n"
      << "  \"baseline_ms_per_frame_wall\": " << tools::JsonNumber(Mean(base_wall)) << ",\n"
      << "  \"speedup\": " << tools::JsonNumber(base_mean / ms_mean) << ",\n"
      << "  \"height_error_m_mean\": " << tools::JsonNumber(Mean(height_errors)) << ",\n"
      << "  \"height_error_m_p95_abs\": " << tools::JsonNumber(Percentile(abs_height, 0.95))
      << ",\n"
      << "  \"horizontal_error_m_p95\": " << tools::JsonNumber(Percentile(horizontal_errors, 0.95))
      << ",\n"
      << "  \"by_ground\": " << ground_json << ",\n"
      << "  \"detector_rejections\": " << rej_json << "\n"
      << "}\n";
  out.close();
  std::printf(
      "precision %.4f recall %.4f (%ld/%ld) fp %ld | error p95 centre %.4f m border %.4f m "
      "(size only: %.4f / %.4f) | %.3f ms/frame (baseline %.3f ms, speedup %.1fx) -> %s\n",
      precision, recall, tp_full, gt_full, fp, Percentile(e_center, 0.95),
      Percentile(e_border, 0.95), Percentile(s_center, 0.95), Percentile(s_border, 0.95), ms_mean, base_mean, base_mean / ms_mean, report.c_str());
  if (!plot.empty()) WritePlot(plot, errors, width, height, bands);
  return 0;
}
