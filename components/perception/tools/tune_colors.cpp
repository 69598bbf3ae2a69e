// magpie_tune_colors: the on-site colour tuning tool (the paper's team found one mandatory).
//
//   magpie_tune_colors --input FILE|DIR|VIDEO [--colors colors.yaml] [--out DIR]
//       [--fit NAME:x,y,w,h[:x,y,w,h...]]... [--fit-margin LAB] [--fit-slices N]
//       [--fit-diameter M]
//       [--fit-shape disc|square|any] [--write-colors FILE]
//       [--camera-info camera.yaml (--pose x,y,z,roll,pitch,yaw | --altitude H)] [--json FILE]
//       [--max-frames N] [--stride N]
//
// For every image: classifies pixels with the thresholds (the same LUT as the detector), runs
// the detector, prints per-colour mask pixels / detections / rejections, and (with --out)
// writes <stem>_mask.png (class map) and <stem>_overlay.png (mask tint, accepted detections in
// green with their diameter chord, rejected ones in red with the reason).
// --fit NAME:rects: Lab boxes fitted to the pixels inside the rectangles (pixels, in every
// input image): the 0.5 % .. 99.5 % quantiles of L*, a*, b* widened by --fit-margin; with
// --fit-slices N the samples are split into N slices of equal count along L*, one box each (a
// stack that follows the colour's chroma as brightness changes). The class replaces or extends
// the table, which is written to --write-colors (or printed).
// With --camera-info and a pose, every accepted detection is written as a JSON line to --json:
// {"frame", "image", "color", "shape", "center_px", "u1_px", "u2_px", "p_C", "p_W"}.
// --pose is the MAV body pose (ENU metres, FLU body, roll/pitch/yaw in radians, ZYX) with the
// camera mounted looking down (image top = body front); --altitude H is --pose 0,0,H,0,0,0.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "magpie/perception/camera_model.hpp"
#include "magpie/perception/color_table.hpp"
#include "magpie/perception/detector.hpp"
#include "tool_common.hpp"

namespace fs = std::filesystem;
using namespace magpie::perception;  // NOLINT: tool main

namespace {

struct FitRequest {
  std::string name;
  std::vector<cv::Rect> rects;
};

int Usage(const char* msg) {
  std::fprintf(stderr,
               "magpie_tune_colors: %s\n(see the header of tools/tune_colors.cpp or "
               "components/perception/README.md for usage)\n",
               msg);
  return 2;
}

bool IsImageFile(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp" || ext == ".ppm" ||
         ext == ".tif" || ext == ".tiff";
}

// Yields RGB frames with a name from a file, a folder (sorted) or a video.
class FrameSource {
public:
  std::string Open(const std::string& input) {
    const fs::path p(input);
    if (fs::is_directory(p)) {
      for (const auto& e : fs::directory_iterator(p)) {
        if (e.is_regular_file() && IsImageFile(e.path())) files_.push_back(e.path().string());
      }
      std::sort(files_.begin(), files_.end());
      if (files_.empty()) return input + ": folder holds no images (png, jpg, bmp, ppm, tif)";
      return "";
    }
    if (!fs::exists(p)) return input + ": no such file or folder";
    if (IsImageFile(p)) {
      files_.push_back(input);
      return "";
    }
    video_.open(input);
    if (!video_.isOpened()) return input + ": not an image and cannot be opened as a video";
    video_name_ = p.stem().string();
    return "";
  }
  bool Next(cv::Mat* rgb, std::string* name) {
    cv::Mat bgr;
    if (video_.isOpened()) {
      if (!video_.read(bgr)) return false;
      char buf[32];
      std::snprintf(buf, sizeof(buf), "_%06d", index_++);
      *name = video_name_ + buf;
    } else {
      while (index_ < static_cast<int>(files_.size())) {
        const std::string f = files_[static_cast<size_t>(index_++)];
        bgr = cv::imread(f, cv::IMREAD_COLOR);
        if (!bgr.empty()) {
          *name = fs::path(f).stem().string();
          break;
        }
        std::fprintf(stderr, "warning: %s: cannot read image, skipped\n", f.c_str());
      }
      if (bgr.empty()) return false;
    }
    cv::cvtColor(bgr, *rgb, cv::COLOR_BGR2RGB);
    return true;
  }

private:
  std::vector<std::string> files_;
  cv::VideoCapture video_;
  std::string video_name_;
  int index_ = 0;
};

double Quantile(std::vector<double>* v, double q) {
  const size_t k = static_cast<size_t>(q * static_cast<double>(v->size() - 1) + 0.5);
  std::nth_element(v->begin(), v->begin() + static_cast<long>(k), v->end());
  return (*v)[k];
}

cv::Scalar DisplayColor(int cls) {
  static const cv::Scalar kPalette[] = {{255, 0, 255}, {0, 255, 255}, {255, 255, 0},
                                        {255, 128, 0}, {128, 0, 255}, {0, 128, 255}};
  return kPalette[static_cast<size_t>(cls - 1) % 6];
}

}  // namespace

int main(int argc, char** argv) {
  std::string input, colors_path, out_dir, write_colors, camera_info, json_path;
  std::vector<FitRequest> fits;
  double fit_margin = 5.0, fit_diameter = 0.2, altitude = -1.0;
  int fit_slices = 1;
  std::string fit_shape = "disc";
  std::vector<double> pose;
  int max_frames = 1 << 30, stride = 4;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](std::string* out) {
      if (i + 1 >= argc) return false;
      *out = argv[++i];
      return true;
    };
    std::string v;
    if (a == "--input" && value(&v)) {
      input = v;
    } else if (a == "--colors" && value(&v)) {
      colors_path = v;
    } else if (a == "--out" && value(&v)) {
      out_dir = v;
    } else if (a == "--write-colors" && value(&v)) {
      write_colors = v;
    } else if (a == "--camera-info" && value(&v)) {
      camera_info = v;
    } else if (a == "--json" && value(&v)) {
      json_path = v;
    } else if (a == "--fit" && value(&v)) {
      const size_t colon = v.find(':');
      if (colon == std::string::npos || colon == 0) return Usage("--fit expects NAME:x,y,w,h");
      FitRequest f;
      f.name = v.substr(0, colon);
      std::stringstream ss(v.substr(colon + 1));
      std::string rect;
      while (std::getline(ss, rect, ':')) {
        std::vector<double> r;
        if (!tools::ParseNumbers(rect, 4, &r) || r[2] < 1 || r[3] < 1) {
          return Usage(("--fit " + v + ": rectangle '" + rect + "' expected x,y,w,h").c_str());
        }
        f.rects.emplace_back(static_cast<int>(r[0]), static_cast<int>(r[1]), static_cast<int>(r[2]),
                             static_cast<int>(r[3]));
      }
      fits.push_back(f);
    } else if (a == "--fit-margin" && value(&v)) {
      fit_margin = std::atof(v.c_str());
    } else if (a == "--fit-slices" && value(&v)) {
      fit_slices = std::clamp(std::atoi(v.c_str()), 1, 16);
    } else if (a == "--fit-diameter" && value(&v)) {
      fit_diameter = std::atof(v.c_str());
    } else if (a == "--fit-shape" && value(&v)) {
      fit_shape = v;
    } else if (a == "--pose" && value(&v)) {
      if (!tools::ParseNumbers(v, 6, &pose)) {
        return Usage("--pose expects x,y,z,roll,pitch,yaw (m, rad)");
      }
    } else if (a == "--altitude" && value(&v)) {
      altitude = std::atof(v.c_str());
      if (!(altitude > 0.0)) return Usage("--altitude expects a height > 0 [m]");
    } else if (a == "--max-frames" && value(&v)) {
      max_frames = std::atoi(v.c_str());
    } else if (a == "--stride" && value(&v)) {
      stride = std::atoi(v.c_str());
    } else if (a == "--help" || a == "-h") {
      return Usage("help");
    } else {
      return Usage(("unknown or incomplete argument '" + a + "'").c_str());
    }
  }
  if (input.empty()) return Usage("--input is required");
  if (colors_path.empty() && fits.empty()) return Usage("--colors or --fit is required");
  if (fit_shape != "disc" && fit_shape != "square" && fit_shape != "any") {
    return Usage("--fit-shape expects disc, square or any");
  }
  if (!json_path.empty() && (camera_info.empty() || (pose.empty() && altitude <= 0.0))) {
    return Usage("--json needs --camera-info and --pose or --altitude");
  }

  ColorTable table;
  if (!colors_path.empty()) {
    if (std::string e = LoadColorTableYaml(colors_path, &table); !e.empty()) {
      std::fprintf(stderr, "%s\n", e.c_str());
      return 1;
    }
  }
  FrameSource source;
  if (std::string e = source.Open(input); !e.empty()) {
    std::fprintf(stderr, "%s\n", e.c_str());
    return 1;
  }
  if (!out_dir.empty()) fs::create_directories(out_dir);

  // ---- Fitting: collect Lab samples from all frames first. ----
  std::vector<cv::Mat> frames;
  std::vector<std::string> names;
  {
    cv::Mat rgb;
    std::string name;
    int count = 0;
    while (count < max_frames && source.Next(&rgb, &name)) {
      frames.push_back(rgb.clone());
      names.push_back(name);
      ++count;
    }
  }
  if (frames.empty()) {
    std::fprintf(stderr, "%s: no frames\n", input.c_str());
    return 1;
  }
  for (const FitRequest& f : fits) {
    std::vector<double> l, a, b;
    for (const cv::Mat& rgb : frames) {
      cv::Mat lab;
      cv::cvtColor(rgb, lab, cv::COLOR_RGB2Lab);
      for (const cv::Rect& r0 : f.rects) {
        const cv::Rect r = r0 & cv::Rect(0, 0, rgb.cols, rgb.rows);
        for (int y = r.y; y < r.y + r.height; ++y) {
          for (int x = r.x; x < r.x + r.width; ++x) {
            const cv::Vec3b v = lab.at<cv::Vec3b>(y, x);
            l.push_back(v[0] * 100.0 / 255.0);
            a.push_back(v[1] - 128.0);
            b.push_back(v[2] - 128.0);
          }
        }
      }
    }
    if (l.size() < 10) {
      std::fprintf(stderr, "--fit %s: fewer than 10 pixels inside the rectangles\n",
                   f.name.c_str());
      return 1;
    }
    ColorClass c;
    const int existing = table.Find(f.name);
    if (existing >= 0) c = table.classes[static_cast<size_t>(existing)];
    c.name = f.name;
    c.boxes.clear();
    // Slices of equal sample count along L*: each gets its own a*/b* range, so the class follows
    // the colour's chroma-brightness line instead of one big box.
    std::vector<size_t> order(l.size());
    for (size_t k = 0; k < order.size(); ++k) order[k] = k;
    std::sort(order.begin(), order.end(), [&](size_t x, size_t y) { return l[x] < l[y]; });
    const int slices = std::max(1, std::min(fit_slices, static_cast<int>(l.size() / 50)));
    for (int sl = 0; sl < slices; ++sl) {
      const size_t k0 = order.size() * static_cast<size_t>(sl) / static_cast<size_t>(slices);
      const size_t k1 = order.size() * static_cast<size_t>(sl + 1) / static_cast<size_t>(slices);
      std::vector<double> ls, as, bs;
      for (size_t k = k0; k < k1; ++k) {
        ls.push_back(l[order[k]]);
        as.push_back(a[order[k]]);
        bs.push_back(b[order[k]]);
      }
      LabBox box;
      // Outer ends at the 0.5 % / 99.5 % quantiles, inner slice borders exact (no gaps).
      const double lo = sl == 0 ? Quantile(&ls, 0.005) : ls.front();
      const double hi = sl == slices - 1 ? Quantile(&ls, 0.995) : ls.back();
      box.l_min = std::clamp(lo - (sl == 0 ? fit_margin : 0.5), 0.0, 100.0);
      box.l_max = std::clamp(hi + (sl == slices - 1 ? fit_margin : 0.5), 0.0, 100.0);
      box.a_min = std::clamp(Quantile(&as, 0.005) - fit_margin, -128.0, 127.0);
      box.a_max = std::clamp(Quantile(&as, 0.995) + fit_margin, -128.0, 127.0);
      box.b_min = std::clamp(Quantile(&bs, 0.005) - fit_margin, -128.0, 127.0);
      box.b_max = std::clamp(Quantile(&bs, 0.995) + fit_margin, -128.0, 127.0);
      c.boxes.push_back(box);
      std::printf("fit %s slice %d/%d from %zu px: L [%.1f, %.1f] a [%.1f, %.1f] b [%.1f, %.1f]\n",
                  f.name.c_str(), sl + 1, slices, ls.size(), box.l_min, box.l_max, box.a_min,
                  box.a_max, box.b_min, box.b_max);
    }
    if (existing < 0) {
      c.diameter_m = fit_diameter;
      c.shape = fit_shape == "disc" ? Shape::kDisc
                                    : (fit_shape == "square" ? Shape::kSquare : Shape::kUnknown);
      table.classes.push_back(c);
    } else {
      table.classes[static_cast<size_t>(existing)] = c;
    }
  }
  if (std::string e = table.Validate(); !e.empty()) {
    std::fprintf(stderr, "colour table: %s\n", e.c_str());
    return 1;
  }
  if (!fits.empty()) {
    if (write_colors.empty()) {
      std::printf("%s", ColorTableToYaml(table).c_str());
    } else {
      std::ofstream(write_colors) << ColorTableToYaml(table);
      std::printf("wrote %s\n", write_colors.c_str());
    }
  }
  for (size_t k = 0; k < table.classes.size(); ++k) {
    for (size_t j = 0; j < k; ++j) {
      for (const LabBox& p : table.classes[j].boxes) {
        for (const LabBox& q : table.classes[k].boxes) {
          if (p.l_min <= q.l_max && q.l_min <= p.l_max && p.a_min <= q.a_max &&
              q.a_min <= p.a_max && p.b_min <= q.b_max && q.b_min <= p.b_max) {
            std::printf("warning: boxes of %s and %s overlap; %s wins there (file order)\n",
                        table.classes[j].name.c_str(), table.classes[k].name.c_str(),
                        table.classes[j].name.c_str());
          }
        }
      }
    }
  }

  // ---- Camera and pose. ----
  CameraIntrinsics camera;
  const bool have_3d = !camera_info.empty() && (!pose.empty() || altitude > 0.0);
  if (!camera_info.empty()) {
    if (std::string e = LoadCameraInfoYaml(camera_info, &camera); !e.empty()) {
      std::fprintf(stderr, "%s\n", e.c_str());
      return 1;
    }
  } else {
    camera.width = frames[0].cols;
    camera.height = frames[0].rows;
    camera.fx = camera.fy = frames[0].cols;
    camera.cx = 0.5 * (frames[0].cols - 1);
    camera.cy = 0.5 * (frames[0].rows - 1);
  }
  Eigen::Isometry3d T_WB = tools::PoseFromXyzRpy(0, 0, altitude > 0 ? altitude : 5.0, 0, 0, 0);
  if (!pose.empty())
    T_WB = tools::PoseFromXyzRpy(pose[0], pose[1], pose[2], pose[3], pose[4], pose[5]);
  DetectorOptions options;
  options.candidate_stride = std::clamp(stride, 1, 16);
  if (!have_3d) {
    // No geometry known: only the 2D rules (shape, shape-colour, border) apply.
    options.size_tolerance = 10.0;
    options.aspect_tolerance = 1.0;
  }
  Detector detector(table, camera, tools::DownwardCameraMount(), options);
  if (!detector.ok()) {
    std::fprintf(stderr, "detector: %s\n", detector.error().c_str());
    return 1;
  }
  std::ofstream json;
  if (!json_path.empty()) {
    json.open(json_path);
    if (!json) {
      std::fprintf(stderr, "%s: cannot write\n", json_path.c_str());
      return 1;
    }
  }

  // ---- Per frame: mask, detections, counts, overlays, JSON. ----
  const size_t n_cls = table.classes.size();
  std::vector<long> total_px(n_cls, 0), total_det(n_cls, 0), total_rej(n_cls, 0);
  std::printf("%-28s", "frame");
  for (const auto& c : table.classes) std::printf(" %12s(px/det/rej)", c.name.c_str());
  std::printf("\n");
  for (size_t f = 0; f < frames.size(); ++f) {
    const cv::Mat& rgb = frames[f];
    if (camera_info.empty() || (rgb.cols == camera.width && rgb.rows == camera.height)) {
      // ok
    } else {
      std::fprintf(stderr, "%s: image %dx%d differs from the CameraInfo %dx%d, skipped\n",
                   names[f].c_str(), rgb.cols, rgb.rows, camera.width, camera.height);
      continue;
    }
    const ImageView view = ViewOf(rgb, "rgb8");
    cv::Mat classes;
    detector.Classify(view, &classes);
    std::vector<Detection> accepted, rejected;
    std::string msg;
    if (!detector.Detect(view, T_WB, &accepted, &rejected, &msg)) {
      std::fprintf(stderr, "%s: %s\n", names[f].c_str(), msg.c_str());
      continue;
    }
    std::vector<long> px(n_cls, 0), det(n_cls, 0), rej(n_cls, 0);
    for (int y = 0; y < classes.rows; ++y) {
      const std::uint8_t* row = classes.ptr<std::uint8_t>(y);
      for (int x = 0; x < classes.cols; ++x) {
        if (row[x]) ++px[row[x] - 1u];
      }
    }
    for (const auto& d : accepted) ++det[static_cast<size_t>(d.color_index)];
    for (const auto& d : rejected) ++rej[static_cast<size_t>(d.color_index)];
    std::printf("%-28s", names[f].c_str());
    for (size_t k = 0; k < n_cls; ++k) {
      std::printf(" %12ld/%ld/%ld        ", px[k], det[k], rej[k]);
      total_px[k] += px[k];
      total_det[k] += det[k];
      total_rej[k] += rej[k];
    }
    std::printf("\n");
    if (!out_dir.empty()) {
      cv::Mat mask_vis(classes.size(), CV_8UC3, cv::Scalar(0, 0, 0));
      cv::Mat overlay;
      cv::cvtColor(rgb, overlay, cv::COLOR_RGB2BGR);
      for (int y = 0; y < classes.rows; ++y) {
        for (int x = 0; x < classes.cols; ++x) {
          const int c = classes.at<std::uint8_t>(y, x);
          if (!c) continue;
          const cv::Scalar s = DisplayColor(c);
          mask_vis.at<cv::Vec3b>(y, x) = cv::Vec3b(
              static_cast<uchar>(s[0]), static_cast<uchar>(s[1]), static_cast<uchar>(s[2]));
          cv::Vec3b& o = overlay.at<cv::Vec3b>(y, x);
          for (int ch = 0; ch < 3; ++ch) {
            o[ch] = static_cast<uchar>(0.5 * o[ch] + 0.5 * s[ch]);
          }
        }
      }
      for (const auto& d : accepted) {
        const cv::Point2d c(d.ellipse_center_px.x(), d.ellipse_center_px.y());
        cv::ellipse(overlay,
                    cv::RotatedRect(c, cv::Size2d(d.major_px, d.minor_px),
                                    static_cast<float>(d.angle_rad * 180.0 / M_PI)),
                    cv::Scalar(0, 255, 0), 1, cv::LINE_AA);
        cv::line(overlay, cv::Point2d(d.u1_px.x(), d.u1_px.y()),
                 cv::Point2d(d.u2_px.x(), d.u2_px.y()), cv::Scalar(0, 255, 0), 1, cv::LINE_AA);
        char label[96];
        std::snprintf(label, sizeof(label), "%s %s", d.color.c_str(), ShapeName(d.shape));
        cv::putText(overlay, label, cv::Point(d.bbox.x, d.bbox.y - 3), cv::FONT_HERSHEY_SIMPLEX,
                    0.4, cv::Scalar(0, 255, 0), 1, cv::LINE_AA);
      }
      for (const auto& d : rejected) {
        cv::rectangle(overlay, d.bbox, cv::Scalar(0, 0, 255), 1);
        char label[96];
        std::snprintf(label, sizeof(label), "%s: %s", d.color.c_str(), RejectReasonName(d.reject));
        cv::putText(overlay, label, cv::Point(d.bbox.x, d.bbox.y + d.bbox.height + 12),
                    cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 255), 1, cv::LINE_AA);
      }
      cv::imwrite((fs::path(out_dir) / (names[f] + "_mask.png")).string(), mask_vis);
      cv::imwrite((fs::path(out_dir) / (names[f] + "_overlay.png")).string(), overlay);
    }
    if (json.is_open() && have_3d) {
      for (const auto& d : accepted) {
        json << "{\"frame\": " << f << ", \"image\": " << tools::JsonString(names[f])
             << ", \"color\": " << tools::JsonString(d.color)
             << ", \"shape\": " << tools::JsonString(ShapeName(d.shape))
             << ", \"center_px\": " << tools::JsonVector(d.center_px)
             << ", \"u1_px\": " << tools::JsonVector(d.u1_px)
             << ", \"u2_px\": " << tools::JsonVector(d.u2_px)
             << ", \"p_C\": " << tools::JsonVector(d.p_C)
             << ", \"p_W\": " << tools::JsonVector(d.p_W) << "}\n";
      }
    }
  }
  std::printf("%-28s", "total");
  for (size_t k = 0; k < n_cls; ++k) {
    std::printf(" %12ld/%ld/%ld        ", total_px[k], total_det[k], total_rej[k]);
  }
  std::printf("\n");
  const DetectorStats& s = detector.stats();
  std::printf("frames %llu, detections %llu; rejected: ", static_cast<unsigned long long>(s.frames),
              static_cast<unsigned long long>(s.detections));
  for (int r = 1; r < 8; ++r) {
    std::printf("%s %llu  ", RejectReasonName(static_cast<RejectReason>(r)),
                static_cast<unsigned long long>(s.rejected[r]));
  }
  std::printf("\n");
  return 0;
}
