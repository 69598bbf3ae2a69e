#include "magpie/perception/detector.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <opencv2/imgproc.hpp>

#include "magpie/perception/inverse_projection.hpp"

namespace magpie::perception {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::string Num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

bool InRange(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

// Reads pixel x of a row as (r, g, b).
inline void Rgb(const std::uint8_t* row, int x, bool bgr, std::uint8_t* r, std::uint8_t* g,
                std::uint8_t* b) {
  const std::uint8_t* p = row + 3 * x;
  if (bgr) {
    *r = p[2];
    *g = p[1];
    *b = p[0];
  } else {
    *r = p[0];
    *g = p[1];
    *b = p[2];
  }
}

int Find(std::vector<int>& parent, int x) {
  while (parent[x] != x) {
    parent[x] = parent[parent[x]];
    x = parent[x];
  }
  return x;
}

void Union(std::vector<int>& parent, int a, int b) {
  a = Find(parent, a);
  b = Find(parent, b);
  if (a < b)
    parent[b] = a;
  else if (b < a)
    parent[a] = b;
}

}  // namespace

std::string DetectorOptions::Validate() const {
  if (auto e = lut.Validate(); !e.empty()) return "lut." + e;
  if (candidate_stride < 1 || candidate_stride > 16) {
    return "candidate_stride: " + std::to_string(candidate_stride) + " expected in [1, 16]";
  }
  if (!InRange(min_diameter_px, 1.0, 1000.0)) {
    return "min_diameter_px: " + Num(min_diameter_px) + " expected in [1, 1000]";
  }
  if (border_margin_px < 0 || border_margin_px > 100) {
    return "border_margin_px: " + std::to_string(border_margin_px) + " expected in [0, 100]";
  }
  if (subpixel_band_px < 0 || subpixel_band_px > 3) {
    return "subpixel_band_px: " + std::to_string(subpixel_band_px) + " expected in [0, 3]";
  }
  if (!InRange(disc_residual_max, 0.0, 1.0)) {
    return "disc_residual_max: " + Num(disc_residual_max) + " expected in [0, 1]";
  }
  if (!InRange(edge_variance_px2, 0.0, 4.0)) {
    return "edge_variance_px2: " + Num(edge_variance_px2) + " expected in [0, 4]";
  }
  if (!InRange(disc_solidity_min, 0.0, 1.0)) {
    return "disc_solidity_min: " + Num(disc_solidity_min) + " expected in [0, 1]";
  }
  if (!InRange(aspect_tolerance, 0.0, 1.0)) {
    return "aspect_tolerance: " + Num(aspect_tolerance) + " expected in [0, 1]";
  }
  if (!InRange(size_tolerance, 1e-6, 10.0)) {
    return "size_tolerance: " + Num(size_tolerance) + " expected in (0, 10]";
  }
  if (!std::isfinite(ground_height_m)) {
    return "ground_height_m: " + Num(ground_height_m) + " expected finite";
  }
  if (!InRange(object_height_m, 0.0, 1e3)) {
    return "object_height_m: " + Num(object_height_m) + " expected in [0, 1000]";
  }
  if (!InRange(diameter_sigma_px, 1e-6, 10.0)) {
    return "diameter_sigma_px: " + Num(diameter_sigma_px) + " expected in (0, 10]";
  }
  if (!InRange(plane_height_sigma_m, 1e-6, 100.0)) {
    return "plane_height_sigma_m: " + Num(plane_height_sigma_m) + " expected in (0, 100]";
  }
  if (refine_iterations < 0 || refine_iterations > 10) {
    return "refine_iterations: " + std::to_string(refine_iterations) + " expected in [0, 10]";
  }
  if (max_candidates < 1 || max_candidates > 10000) {
    return "max_candidates: " + std::to_string(max_candidates) + " expected in [1, 10000]";
  }
  if (!occlusion_mask.empty() && occlusion_mask.type() != CV_8U) {
    return "occlusion_mask: expected an 8-bit single-channel (CV_8U) image or empty";
  }
  return "";
}

const char* RejectReasonName(RejectReason reason) {
  switch (reason) {
    case RejectReason::kNone:
      return "none";
    case RejectReason::kTooSmall:
      return "too_small";
    case RejectReason::kTruncated:
      return "truncated";
    case RejectReason::kShape:
      return "shape";
    case RejectReason::kShapeColor:
      return "shape_color";
    case RejectReason::kAspect:
      return "aspect";
    case RejectReason::kProjection:
      return "projection";
    case RejectReason::kAltitudeSize:
      return "altitude_size";
  }
  return "unknown";
}

ImageView ViewOf(const cv::Mat& image, const std::string& encoding) {
  ImageView v;
  v.width = image.cols;
  v.height = image.rows;
  v.step = image.step[0];
  v.encoding = encoding;
  v.data = image.data;
  v.size = image.empty() ? 0 : image.step[0] * static_cast<size_t>(image.rows);
  return v;
}

Detector::Detector(const ColorTable& colors, const CameraIntrinsics& camera,
                   const Eigen::Isometry3d& T_BC, const DetectorOptions& options)
    : colors_(colors), camera_(camera), T_BC_(T_BC), options_(options) {
  if (auto e = colors_.Validate(); !e.empty()) {
    error_ = "colors: " + e;
  } else if (auto e2 = camera_.Validate(); !e2.empty()) {
    error_ = "camera: " + e2;
  } else if (auto e3 = options_.Validate(); !e3.empty()) {
    error_ = "options: " + e3;
  } else if (!T_BC_.matrix().allFinite()) {
    error_ = "T_BC: expected a finite rigid transform";
  } else if (!options_.occlusion_mask.empty() && (options_.occlusion_mask.cols != camera_.width ||
                                                  options_.occlusion_mask.rows != camera_.height)) {
    error_ = "options: occlusion_mask: " + std::to_string(options_.occlusion_mask.cols) + "x" +
             std::to_string(options_.occlusion_mask.rows) + " expected the camera size " +
             std::to_string(camera_.width) + "x" + std::to_string(camera_.height);
  }
  if (ok()) lut_ = ColorLut(colors_, options_.lut);
}

bool Detector::Classify(const ImageView& image, cv::Mat* classes) const {
  if (!ok() || CheckImage(image) != ImageError::kNone) return false;
  const bool bgr = image.encoding == "bgr8";
  classes->create(image.height, image.width, CV_8U);
  for (int y = 0; y < image.height; ++y) {
    const std::uint8_t* row = image.data + image.step * static_cast<size_t>(y);
    std::uint8_t* out = classes->ptr<std::uint8_t>(y);
    for (int x = 0; x < image.width; ++x) {
      std::uint8_t r, g, b;
      Rgb(row, x, bgr, &r, &g, &b);
      out[x] = lut_.Classify(r, g, b);
    }
  }
  return true;
}

bool Detector::Detect(const ImageView& image, const Eigen::Isometry3d& T_WB,
                      std::vector<Detection>* detections, std::vector<Detection>* rejected,
                      std::string* message) {
  detections->clear();
  if (rejected != nullptr) rejected->clear();
  if (!ok()) {
    if (message != nullptr) *message = error_;
    return false;
  }
  const ImageError err = CheckImage(image, message);
  if (err != ImageError::kNone) {
    ++stats_.rejected_images;
    if (err == ImageError::kEncoding) ++stats_.bad_encoding;
    if (err == ImageError::kZeroSize) ++stats_.bad_size;
    if (err == ImageError::kStep) ++stats_.bad_step;
    return false;
  }
  const Eigen::Matrix3d R_WB = T_WB.linear();
  if (!T_WB.matrix().allFinite() ||
      !(R_WB.transpose() * R_WB).isApprox(Eigen::Matrix3d::Identity(), 1e-6)) {
    ++stats_.bad_pose;
    if (message != nullptr) *message = "T_WB: expected a finite rigid transform";
    return false;
  }
  ++stats_.frames;
  const bool bgr = image.encoding == "bgr8";
  const Eigen::Isometry3d T_WC = T_WB * T_BC_;

  std::vector<Candidate> candidates;
  FindCandidates(image, bgr, &candidates);
  std::vector<Detection> accepted, dropped;
  for (const Candidate& c : candidates) {
    ++stats_.candidates;
    Refine(image, bgr, c, T_WC, &accepted, &dropped);
  }
  // A blob split into two coarse components yields the same detection twice: keep the larger.
  std::sort(accepted.begin(), accepted.end(),
            [](const Detection& a, const Detection& b) { return a.area_px > b.area_px; });
  for (const Detection& d : accepted) {
    bool duplicate = false;
    for (const Detection& kept : *detections) {
      if (kept.color_index == d.color_index &&
          (kept.ellipse_center_px - d.ellipse_center_px).norm() < 0.5 * kept.minor_px) {
        duplicate = true;
        break;
      }
    }
    if (!duplicate) detections->push_back(d);
  }
  for (const Detection& d : dropped) ++stats_.rejected[static_cast<int>(d.reject)];
  stats_.detections += detections->size();
  if (rejected != nullptr) *rejected = std::move(dropped);
  return true;
}

void Detector::FindCandidates(const ImageView& image, bool bgr,
                              std::vector<Candidate>* candidates) {
  int s = options_.candidate_stride;
  if (image.width < s || image.height < s) s = 1;
  const int cw = image.width / s, ch = image.height / s, half = s / 2;
  coarse_.resize(static_cast<size_t>(cw) * ch);
  for (int j = 0; j < ch; ++j) {
    const std::uint8_t* row = image.data + image.step * static_cast<size_t>(j * s + half);
    std::uint8_t* out = coarse_.data() + static_cast<size_t>(j) * cw;
    for (int i = 0; i < cw; ++i) {
      std::uint8_t r, g, b;
      Rgb(row, i * s + half, bgr, &r, &g, &b);
      out[i] = lut_.Classify(r, g, b);
    }
  }
  // Connected components (8-connectivity, same class) with union-find.
  labels_.assign(coarse_.size(), -1);
  parent_.clear();
  for (int j = 0; j < ch; ++j) {
    for (int i = 0; i < cw; ++i) {
      const size_t idx = static_cast<size_t>(j) * cw + i;
      const std::uint8_t c = coarse_[idx];
      if (c == 0) continue;
      int label = -1;
      auto visit = [&](int ni, int nj) {
        if (ni < 0 || ni >= cw || nj < 0) return;
        const size_t n = static_cast<size_t>(nj) * cw + ni;
        if (coarse_[n] != c) return;
        if (label < 0)
          label = labels_[n];
        else
          Union(parent_, label, labels_[n]);
      };
      visit(i - 1, j);
      visit(i - 1, j - 1);
      visit(i, j - 1);
      visit(i + 1, j - 1);
      if (label < 0) {
        label = static_cast<int>(parent_.size());
        parent_.push_back(label);
      }
      labels_[idx] = label;
    }
  }
  struct Box {
    int cls = 0, x0 = 0, y0 = 0, x1 = -1, y1 = -1, n = 0;
  };
  std::vector<Box> boxes(parent_.size());
  for (int j = 0; j < ch; ++j) {
    for (int i = 0; i < cw; ++i) {
      const size_t idx = static_cast<size_t>(j) * cw + i;
      if (labels_[idx] < 0) continue;
      Box& b = boxes[Find(parent_, labels_[idx])];
      if (b.n == 0) {
        b.cls = coarse_[idx];
        b.x0 = b.x1 = i;
        b.y0 = b.y1 = j;
      } else {
        b.x0 = std::min(b.x0, i);
        b.x1 = std::max(b.x1, i);
        b.y0 = std::min(b.y0, j);
        b.y1 = std::max(b.y1, j);
      }
      ++b.n;
    }
  }
  const int margin = s + options_.subpixel_band_px + 3;
  const cv::Rect image_rect(0, 0, image.width, image.height);
  candidates->clear();
  for (const Box& b : boxes) {
    if (b.n == 0) continue;
    const int x0 = b.x0 * s + half - margin, y0 = b.y0 * s + half - margin;
    const int x1 = b.x1 * s + half + margin, y1 = b.y1 * s + half + margin;
    candidates->push_back({b.cls, cv::Rect(x0, y0, x1 - x0 + 1, y1 - y0 + 1) & image_rect, b.n});
  }
  // Merge overlapping ROIs of the same class so one blob is refined once.
  for (bool merged = true; merged;) {
    merged = false;
    for (size_t a = 0; a < candidates->size() && !merged; ++a) {
      for (size_t b = a + 1; b < candidates->size(); ++b) {
        Candidate& ca = (*candidates)[a];
        const Candidate& cb = (*candidates)[b];
        if (ca.cls == cb.cls && (ca.roi & cb.roi).area() > 0) {
          ca.roi |= cb.roi;
          ca.samples += cb.samples;
          candidates->erase(candidates->begin() + static_cast<long>(b));
          merged = true;
          break;
        }
      }
    }
  }
  std::sort(candidates->begin(), candidates->end(),
            [](const Candidate& a, const Candidate& b) { return a.samples > b.samples; });
  if (static_cast<int>(candidates->size()) > options_.max_candidates) {
    candidates->resize(static_cast<size_t>(options_.max_candidates));
  }
}

void Detector::Refine(const ImageView& image, bool bgr, const Candidate& candidate,
                      const Eigen::Isometry3d& T_WC, std::vector<Detection>* accepted,
                      std::vector<Detection>* rejected) {
  const cv::Rect image_rect(0, 0, image.width, image.height);
  cv::Rect roi = candidate.roi;
  cv::Mat mask;
  std::vector<std::vector<cv::Point>> contours;
  const double min_area = 0.25 * kPi * 0.25 * options_.min_diameter_px * options_.min_diameter_px;
  for (int attempt = 0; attempt < 4; ++attempt) {
    mask.create(roi.height, roi.width, CV_8U);
    for (int y = 0; y < roi.height; ++y) {
      const std::uint8_t* row = image.data + image.step * static_cast<size_t>(roi.y + y);
      std::uint8_t* out = mask.ptr<std::uint8_t>(y);
      for (int x = 0; x < roi.width; ++x) {
        std::uint8_t r, g, b;
        Rgb(row, roi.x + x, bgr, &r, &g, &b);
        out[x] = lut_.Classify(r, g, b) == candidate.cls ? 255 : 0;
      }
    }
    contours.clear();
    cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    // A blob reaching the ROI edge (not the image edge) was under-sampled by the coarse pass:
    // grow the ROI on that side and classify again.
    int grow_l = 0, grow_t = 0, grow_r = 0, grow_b = 0;
    const int step = 2 * options_.candidate_stride + 4;
    for (const auto& c : contours) {
      const cv::Rect b = cv::boundingRect(c);
      if (b.x == 0 && roi.x > 0) grow_l = step;
      if (b.y == 0 && roi.y > 0) grow_t = step;
      if (b.x + b.width == roi.width && roi.x + roi.width < image.width) grow_r = step;
      if (b.y + b.height == roi.height && roi.y + roi.height < image.height) grow_b = step;
    }
    if (grow_l + grow_t + grow_r + grow_b == 0) break;
    roi = cv::Rect(roi.x - grow_l, roi.y - grow_t, roi.width + grow_l + grow_r,
                   roi.height + grow_t + grow_b) &
          image_rect;
  }
  const int m = options_.border_margin_px;
  for (const auto& contour : contours) {
    if (contour.size() < 4) continue;
    const cv::Rect b = cv::boundingRect(contour) + roi.tl();
    if (b.width * b.height < min_area) continue;  // speckle, not worth a measurement
    Detection d;
    d.color_index = candidate.cls - 1;
    d.color = colors_.classes[static_cast<size_t>(d.color_index)].name;
    d.bbox = b;
    if (b.x < m || b.y < m || b.x + b.width > image.width - m ||
        b.y + b.height > image.height - m) {
      d.reject = RejectReason::kTruncated;
      d.ellipse_center_px = Eigen::Vector2d(b.x + 0.5 * (b.width - 1), b.y + 0.5 * (b.height - 1));
      d.center_px = d.ellipse_center_px;
      rejected->push_back(d);
      continue;
    }
    Measure(image, bgr, contour, roi.tl(), T_WC, &d);
    (d.reject == RejectReason::kNone ? accepted : rejected)->push_back(d);
  }
}

bool Detector::Measure(const ImageView& image, bool bgr, const std::vector<cv::Point>& contour,
                       const cv::Point& offset, const Eigen::Isometry3d& T_WC, Detection* d) {
  const int band = options_.subpixel_band_px;
  const cv::Rect image_rect(0, 0, image.width, image.height);
  const int pad = band + 3;
  const cv::Rect e = cv::Rect(d->bbox.x - pad, d->bbox.y - pad, d->bbox.width + 2 * pad,
                              d->bbox.height + 2 * pad) &
                     image_rect;
  // Filled blob (holes such as specular highlights filled) in the local window E.
  cv::Mat blob = cv::Mat::zeros(e.size(), CV_8U);
  const std::vector<std::vector<cv::Point>> one{contour};
  cv::drawContours(blob, one, 0, cv::Scalar(255), cv::FILLED, cv::LINE_8, cv::noArray(), 0,
                   offset - e.tl());

  // Sub-pixel coverage alpha: 1 inside, 0 outside, and inside the edge band the pixel colour's
  // position between the mean object colour and the mean surrounding colour (the anti-aliased
  // or blurred edge mixes the two linearly). Moments of alpha give an edge-unbiased ellipse.
  cv::Mat interior, outer, ring_outer;
  const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3));
  if (!options_.occlusion_mask.empty()) {
    cv::Mat near;
    cv::dilate(blob, near, kernel, cv::Point(-1, -1), 2, cv::BORDER_CONSTANT, 0);
    if (cv::countNonZero(near & options_.occlusion_mask(e)) > 0) {
      d->reject = RejectReason::kTruncated;
      d->ellipse_center_px = d->center_px = Eigen::Vector2d(d->bbox.x + 0.5 * (d->bbox.width - 1),
                                                            d->bbox.y + 0.5 * (d->bbox.height - 1));
      return false;
    }
  }
  if (band > 0) {
    // Pixels more than `band` inside the mask are fully covered (the edge ramp is ~1 px wide);
    // the band pixels on both sides of the mask edge get a colour-derived coverage. (Eroding by
    // band + 1 too was measured: same bias, ~20 % more noise from the extra ring.) Small blobs
    // without such an interior fall back to 1 px inside the mask.
    cv::erode(blob, interior, kernel, cv::Point(-1, -1), band, cv::BORDER_CONSTANT, 0);
    if (cv::countNonZero(interior) < 3) {
      cv::erode(blob, interior, kernel, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, 0);
    }
    cv::dilate(blob, outer, kernel, cv::Point(-1, -1), band, cv::BORDER_CONSTANT, 0);
    cv::dilate(outer, ring_outer, kernel, cv::Point(-1, -1), 2, cv::BORDER_CONSTANT, 0);
  }
  Eigen::Vector3d obj = Eigen::Vector3d::Zero(), bg = Eigen::Vector3d::Zero();
  Eigen::Matrix3d bg_outer = Eigen::Matrix3d::Zero();
  int n_obj = 0, n_bg = 0;
  auto pixel = [&](int x, int y) {
    const std::uint8_t* row = image.data + image.step * static_cast<size_t>(e.y + y);
    std::uint8_t r, g, b;
    Rgb(row, e.x + x, bgr, &r, &g, &b);
    return Eigen::Vector3d(r, g, b);
  };
  bool use_alpha = band > 0;
  if (use_alpha) {
    for (int y = 0; y < e.height; ++y) {
      const std::uint8_t* in = interior.ptr<std::uint8_t>(y);
      const std::uint8_t* ou = outer.ptr<std::uint8_t>(y);
      const std::uint8_t* ro = ring_outer.ptr<std::uint8_t>(y);
      for (int x = 0; x < e.width; ++x) {
        if (in[x]) {
          obj += pixel(x, y);
          ++n_obj;
        } else if (ro[x] && !ou[x]) {
          const Eigen::Vector3d p = pixel(x, y);
          bg += p;
          bg_outer += p * p.transpose();
          ++n_bg;
        }
      }
    }
    if (n_obj < 3 || n_bg < 6) use_alpha = false;
  }
  // Edge pixels mix the object and the local background linearly: c = alpha obj + (1 - alpha)
  // bg_local + noise. The local background varies (ground texture, mostly along its own colour
  // direction, i.e. luminance, plus sensor noise); its covariance S is measured on the ring
  // around the blob. alpha is estimated along w = (S + I)^-1 (obj - bg), the direction in which
  // the object differs most from the background's variability (Fisher's discriminant; for pure
  // luminance texture it is the chroma difference, for a flat background the plain difference).
  Eigen::Vector3d contrast = Eigen::Vector3d::Zero();
  double contrast2 = 0.0;
  if (use_alpha) {
    obj /= n_obj;
    bg /= n_bg;
    const Eigen::Matrix3d bg_cov = bg_outer / n_bg - bg * bg.transpose();
    const Eigen::Vector3d diff = obj - bg;
    contrast = (bg_cov + Eigen::Matrix3d::Identity()).ldlt().solve(diff);
    contrast2 = contrast.dot(diff);  // alpha = 1 at the object colour, 0 at the background
    // Separation below ~3 background standard deviations: colour mixing is meaningless.
    if (!(contrast2 > 9.0) || !contrast.allFinite()) use_alpha = false;
  }
  double m00 = 0, m10 = 0, m01 = 0, m20 = 0, m11 = 0, m02 = 0;
  for (int y = 0; y < e.height; ++y) {
    const std::uint8_t* bl = blob.ptr<std::uint8_t>(y);
    const std::uint8_t* in = use_alpha ? interior.ptr<std::uint8_t>(y) : bl;
    const std::uint8_t* ou = use_alpha ? outer.ptr<std::uint8_t>(y) : bl;
    for (int x = 0; x < e.width; ++x) {
      double a;
      if (in[x]) {
        a = 1.0;
      } else if (ou[x]) {
        // Not clamped to [0, 1]: clamping would turn zero-mean noise into a positive area
        // bias; the wider clamp only bounds texture outliers.
        a = std::clamp((pixel(x, y) - bg).dot(contrast) / contrast2, -0.5, 1.5);
      } else {
        continue;
      }
      const double px = e.x + x, py = e.y + y;
      m00 += a;
      m10 += a * px;
      m01 += a * py;
      m20 += a * px * px;
      m11 += a * px * py;
      m02 += a * py * py;
    }
  }
  if (!(m00 > 1.0)) {
    d->reject = RejectReason::kTooSmall;
    return false;
  }
  const Eigen::Vector2d c(m10 / m00, m01 / m00);
  Eigen::Matrix2d cov;
  cov << m20 / m00 - c.x() * c.x(), m11 / m00 - c.x() * c.y(), m11 / m00 - c.x() * c.y(),
      m02 / m00 - c.y() * c.y();
  // A pixel's value is its coverage (box filter over the pixel): the moments about pixel centres
  // are those of the shape convolved with a unit box, whose variance 1/12 px^2 per axis (more
  // with optical blur: edge_variance_px2) is removed here. A filled ellipse with semi-axes
  // (a, b) has second moments a^2/4, b^2/4.
  if (use_alpha) cov -= options_.edge_variance_px2 * Eigen::Matrix2d::Identity();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
  const double lambda_min = std::max(eig.eigenvalues()[0], 1e-9);
  const double lambda_max = std::max(eig.eigenvalues()[1], 1e-9);
  d->ellipse_center_px = c;
  d->center_px = c;
  d->area_px = m00;
  d->major_px = 4.0 * std::sqrt(lambda_max);
  d->minor_px = 4.0 * std::sqrt(lambda_min);
  const Eigen::Vector2d major_dir = eig.eigenvectors().col(1);
  d->angle_rad = std::atan2(major_dir.y(), major_dir.x());

  // Contour properties. Residual: RMS deviation of the normalised radius
  // r = sqrt((x - c)^T cov^-1 (x - c)) / 2 of contour points (1 on the moment ellipse). Discs
  // (ellipses under any tilt) give ~0 up to pixel quantisation; squares ~0.1, triangles more.
  const Eigen::Matrix2d cov_inv = cov.inverse();
  double sum_r = 0.0, sum_r2 = 0.0;
  for (const cv::Point& p : contour) {
    const Eigen::Vector2d v(p.x + offset.x - c.x(), p.y + offset.y - c.y());
    const double r = 0.5 * std::sqrt(std::max(0.0, v.dot(cov_inv * v)));
    sum_r += r;
    sum_r2 += r * r;
  }
  const double n_pts = static_cast<double>(contour.size());
  const double mean_r = sum_r / n_pts;
  d->residual = std::sqrt(std::max(0.0, sum_r2 / n_pts - mean_r * mean_r)) / mean_r;
  std::vector<cv::Point> hull;
  cv::convexHull(contour, hull);
  const double hull_area = cv::contourArea(hull);
  d->solidity = hull_area > 0.0 ? cv::contourArea(contour) / hull_area : 0.0;

  // Step 3: shape classification.
  if (d->minor_px < options_.min_diameter_px) {
    d->reject = RejectReason::kTooSmall;
    return false;
  }
  if (d->residual <= options_.disc_residual_max + 0.5 / d->minor_px &&
      d->solidity >= options_.disc_solidity_min) {
    d->shape = Shape::kDisc;
  } else {
    std::vector<cv::Point> poly;
    cv::approxPolyDP(contour, poly, 0.06 * cv::arcLength(contour, true), true);
    if (poly.size() == 4 && cv::isContourConvex(poly)) d->shape = Shape::kSquare;
  }
  // Step 4: outliers by classification and by shape-colour inconsistency.
  const ColorClass& color = colors_.classes[static_cast<size_t>(d->color_index)];
  if (d->shape == Shape::kUnknown && color.shape != Shape::kUnknown) {
    d->reject = RejectReason::kShape;
    return false;
  }
  if (color.shape != Shape::kUnknown && d->shape != color.shape) {
    d->reject = RejectReason::kShapeColor;
    return false;
  }

  // Undistort points, not the image: the ellipse centre and the local Jacobian carry the ellipse
  // to normalised image coordinates, cov_n = J cov J^T.
  Eigen::Vector2d c_n;
  if (!PixelToNormalized(camera_, c, &c_n)) {
    d->reject = RejectReason::kProjection;
    return false;
  }
  const Eigen::Matrix2d jac = PixelToNormalizedJacobian(camera_, c);
  const Eigen::Matrix2d cov_n = jac * cov * jac.transpose();
  const Eigen::Matrix2d ellipse_n = (4.0 * cov_n).inverse();  // (x-c)^T E (x-c) = 1
  const Eigen::Matrix3d R_WC = T_WC.linear();
  const Eigen::Vector3d n_C = ObjectNormalInCamera(R_WC);  // n_O = R_CW z_W

  // Step 4: tilt-aspect consistency. A small disc of radius rho at P (ray direction, normalised
  // coordinates (x, y, 1)) on a plane with unit basis e1, e2 (perpendicular to n) images to the
  // ellipse rho^2 A A^T with A = [J e1, J e2], J v = (v_xy P_z - P_xy v_z) / P_z^2 (the
  // derivative of the perspective division). Its axis ratio depends on the ray direction only,
  // and combines the object's tilt to the ray with the image plane's (off-axis stretch).
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig_n(cov_n);
  const double ratio_measured =
      std::sqrt(std::max(eig_n.eigenvalues()[0], 0.0) / std::max(eig_n.eigenvalues()[1], 1e-30));
  const Eigen::Vector3d ray(c_n.x(), c_n.y(), 1.0);
  const Eigen::Vector3d n_unit = n_C.normalized();
  const Eigen::Vector3d e1 = n_unit.unitOrthogonal();
  const Eigen::Vector3d e2 = n_unit.cross(e1);
  auto image_derivative = [&](const Eigen::Vector3d& v) {
    return Eigen::Vector2d(v.x() * ray.z() - ray.x() * v.z(), v.y() * ray.z() - ray.y() * v.z());
  };
  Eigen::Matrix2d a_map;
  a_map.col(0) = image_derivative(e1);
  a_map.col(1) = image_derivative(e2);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig_pred(a_map * a_map.transpose());
  const double ratio_predicted = std::sqrt(std::max(eig_pred.eigenvalues()[0], 0.0) /
                                           std::max(eig_pred.eigenvalues()[1], 1e-30));
  if (std::abs(ratio_measured - ratio_predicted) > options_.aspect_tolerance + 1.5 / d->major_px) {
    d->reject = RejectReason::kAspect;
    return false;
  }

  // Step 5: inverse projection. The diameter used is the one parallel to the image plane,
  // direction n_O x z_C = (n_y, -n_x, 0): its two end points are at the same depth, so its image
  // is an unforeshortened chord of direction (n_y, -n_x) in normalised coordinates whose
  // midpoint is exactly the image of the disc centre (near the image centre and for small tilt
  // this is the ellipse's major axis). Start with the chord through the ellipse centre, then
  // re-centre it on the projection of the estimated 3D centre (the perspective image of the
  // centre is not the ellipse centre; the offset is second order and 2-3 iterations converge).
  Eigen::Vector2d dir(n_C.y(), -n_C.x());
  // Nadir view (n_O along the optical axis): the disc is parallel to the image plane and every
  // diameter qualifies. Take a fixed one: choosing the measured major axis would pick the
  // largest of the noisy diameters and bias the size up (and the depth down).
  if (dir.norm() < 1e-9) dir = Eigen::Vector2d::UnitX();
  dir.normalize();
  const double diameter_m = color.diameter_m;
  Eigen::Vector2d q = c_n, u1 = c_n, u2 = c_n;
  InverseProjection ip;
  bool projected = false;
  for (int it = 0; it <= options_.refine_iterations; ++it) {
    const Eigen::Vector2d off = q - c_n;
    const double qa = dir.dot(ellipse_n * dir);
    const double qb = 2.0 * dir.dot(ellipse_n * off);
    const double qc = off.dot(ellipse_n * off) - 1.0;
    const double disc = qb * qb - 4.0 * qa * qc;
    if (!(disc > 0.0) || !(qa > 0.0)) break;
    const double t1 = (-qb + std::sqrt(disc)) / (2.0 * qa);
    const double t2 = (-qb - std::sqrt(disc)) / (2.0 * qa);
    u1 = q + t1 * dir;
    u2 = q + t2 * dir;
    InverseProjection next;
    if (!InverseProject(Eigen::Vector3d(u1.x(), u1.y(), 1.0), Eigen::Vector3d(u2.x(), u2.y(), 1.0),
                        n_C, diameter_m, &next)) {
      break;
    }
    ip = next;
    projected = true;
    q = ip.p_C.head<2>() / ip.p_C.z();
  }
  if (!projected) {
    d->reject = RejectReason::kProjection;
    return false;
  }
  d->u1_px = NormalizedToPixel(camera_, u1);
  d->u2_px = NormalizedToPixel(camera_, u2);
  d->center_px = NormalizedToPixel(camera_, q);
  d->p_C_size = ip.p_C;
  // Step 6: camera -> world.
  const double expected_z = options_.ground_height_m + options_.object_height_m;
  const double camera_above = T_WC.translation().z() - expected_z;
  d->height_error_m = (T_WC * ip.p_C).z() - expected_z;
  // Step 4: altitude-size consistency: the size-derived depth must put the object on the
  // ground, i.e. the apparent size must match the one expected from the altitude.
  if (!(camera_above > 0.0) ||
      std::abs(d->height_error_m) > options_.size_tolerance * camera_above) {
    d->reject = RejectReason::kAltitudeSize;
    return false;
  }
  // Step 5b: depth fusion along the centre ray r = (q, 1) (p_C_size = Z_size * r, as q is its
  // projection). Size: Z = f l / chord, so sigma_Z = Z sigma_chord / chord. Plane: r_W = R_WC r
  // meets z = expected_z at Z_plane = (expected_z - c_W.z) / r_W.z, sigma = sigma_h / |r_W.z|.
  const Eigen::Vector3d r_C(q.x(), q.y(), 1.0);
  const double z_size = ip.p_C.z();
  const double chord_px = std::max((d->u1_px - d->u2_px).norm(), 1e-3);
  const double var_size = std::pow(z_size * options_.diameter_sigma_px / chord_px, 2);
  double z_fused = z_size, var_fused = var_size;
  const double ray_down = -(T_WC.linear() * r_C).z();
  if (options_.plane_fusion && ray_down > 1e-3) {
    const double z_plane = camera_above / ray_down;
    const double var_plane = std::pow(options_.plane_height_sigma_m / ray_down, 2);
    var_fused = 1.0 / (1.0 / var_size + 1.0 / var_plane);
    z_fused = var_fused * (z_size / var_size + z_plane / var_plane);
  }
  d->p_C = z_fused * r_C;
  d->depth_sigma_m = std::sqrt(var_fused) * r_C.norm();
  d->p_W = T_WC * d->p_C;
  return true;
}

Eigen::Matrix3d DetectionCovarianceWorld(const Detection& d, const Eigen::Matrix3d& R_WC,
                                         double focal_px, double center_sigma_px,
                                         double diameter_sigma_px) {
  const double range = d.p_C.norm();
  const double depth = std::max(d.p_C.z(), 1e-6);
  const Eigen::Vector3d ray = d.p_C / std::max(range, 1e-9);
  const double lateral = depth * center_sigma_px / std::max(focal_px, 1e-9);
  const double along = d.depth_sigma_m > 0.0
                           ? d.depth_sigma_m
                           : range * diameter_sigma_px / std::max(d.major_px, 1e-3);
  const Eigen::Matrix3d along_ray = ray * ray.transpose();
  const Eigen::Matrix3d cov_C =
      along * along * along_ray + lateral * lateral * (Eigen::Matrix3d::Identity() - along_ray);
  return R_WC * cov_C * R_WC.transpose();
}

void BaselineDetect(const cv::Mat& rgb, const ColorTable& colors, double min_area_px,
                    std::vector<BaselineBlob>* blobs) {
  blobs->clear();
  cv::Mat lab, mask;
  cv::cvtColor(rgb, lab, cv::COLOR_RGB2Lab);
  const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3));
  std::vector<std::vector<cv::Point>> contours;
  for (size_t k = 0; k < colors.classes.size(); ++k) {
    // One inRange per colour over the bounding box of the colour's Lab boxes: the plain
    // pipeline as usually written (and its cheapest form, so the speed-up is not flattered).
    LabBox hull = colors.classes[k].boxes[0];
    for (const LabBox& b : colors.classes[k].boxes) {
      hull.l_min = std::min(hull.l_min, b.l_min);
      hull.l_max = std::max(hull.l_max, b.l_max);
      hull.a_min = std::min(hull.a_min, b.a_min);
      hull.a_max = std::max(hull.a_max, b.a_max);
      hull.b_min = std::min(hull.b_min, b.b_min);
      hull.b_max = std::max(hull.b_max, b.b_max);
    }
    const Lab8Box box = ToLab8Box(hull);
    cv::inRange(lab, cv::Scalar(box.l_lo, box.a_lo, box.b_lo),
                cv::Scalar(box.l_hi, box.a_hi, box.b_hi), mask);
    cv::morphologyEx(mask, mask, cv::MORPH_OPEN, kernel);
    cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
    for (const auto& c : contours) {
      const cv::Moments mo = cv::moments(c);
      if (mo.m00 < min_area_px) continue;
      blobs->push_back(
          {static_cast<int>(k), Eigen::Vector2d(mo.m10 / mo.m00, mo.m01 / mo.m00), mo.m00});
    }
  }
}

}  // namespace magpie::perception
