// The mission plot: arena (regions, drop box), each agent's path, objects (delivered: filled,
// missed: cross), and a strip of the minimum separation between airborne vehicles over time.
#include <algorithm>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "magpie/sim/mission_runner.hpp"

namespace magpie::sim {
namespace {

cv::Scalar AgentColor(size_t i) {
  static const cv::Scalar colors[] = {{200, 80, 20}, {30, 140, 30}, {30, 30, 200},
                                      {160, 30, 160}, {20, 160, 200}, {100, 100, 100}};
  return colors[i % 6];
}

cv::Scalar ObjectColor(const std::string& c) {
  if (c == "red") return {40, 40, 220};
  if (c == "green") return {40, 170, 40};
  if (c == "blue") return {200, 60, 30};
  if (c == "yellow") return {20, 200, 230};
  return {90, 90, 90};
}

std::string Fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

}  // namespace

bool WriteMissionPlot(const MissionReport& r, const std::string& path, std::string* error) {
  const int W = 1200, map_h = 820, strip_h = 260, H = map_h + strip_h;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  // World extent: arena + drop box + paths, with a margin.
  Eigen::Vector2d lo = r.boundary.empty() ? Eigen::Vector2d(0, 0) : r.boundary.front(), hi = lo;
  auto grow = [&](const Eigen::Vector2d& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  };
  for (const auto& p : r.boundary) grow(p);
  grow(r.drop_center - r.drop_size);
  grow(r.drop_center + r.drop_size);
  for (const auto& a : r.agents) {
    for (const auto& p : a.path) grow(p.head<2>());
  }
  lo -= Eigen::Vector2d(3, 3);
  hi += Eigen::Vector2d(3, 3);
  const int left = 80, top = 75, right = 30, bottom = 60;
  const double scale = std::min((W - left - right) / (hi.x() - lo.x()),
                                (map_h - top - bottom) / (hi.y() - lo.y()));
  auto px = [&](const Eigen::Vector2d& p) {
    return cv::Point(static_cast<int>(left + (p.x() - lo.x()) * scale),
                     static_cast<int>(map_h - bottom - (p.y() - lo.y()) * scale));
  };
  const auto font = cv::FONT_HERSHEY_SIMPLEX;
  cv::putText(img, "magpie mission: " + r.scenario + "  seed " + std::to_string(r.seed) + "  " +
                       r.outcome + "  " + std::to_string(r.objects_delivered) + "/" +
                       std::to_string(r.objects_total) + " delivered, " +
                       Fmt("%.0f s", r.sim_time_s),
              {left, 30}, font, 0.65, {0, 0, 0}, 1, cv::LINE_AA);
  // Regions, arena, drop box.
  for (size_t k = 0; k < r.regions.size(); ++k) {
    std::vector<cv::Point> poly;
    for (const auto& p : r.regions[k]) poly.push_back(px(p));
    cv::Mat overlay = img.clone();
    cv::fillPoly(overlay, std::vector<std::vector<cv::Point>>{poly},
                 k % 2 ? cv::Scalar(235, 245, 235) : cv::Scalar(245, 235, 225));
    cv::addWeighted(overlay, 0.8, img, 0.2, 0, img);
    cv::polylines(img, poly, true, {170, 170, 170}, 1, cv::LINE_AA);
  }
  std::vector<cv::Point> arena;
  for (const auto& p : r.boundary) arena.push_back(px(p));
  cv::polylines(img, arena, true, {0, 0, 0}, 2, cv::LINE_AA);
  cv::rectangle(img, px(r.drop_center - 0.5 * r.drop_size), px(r.drop_center + 0.5 * r.drop_size),
                {0, 120, 200}, 2);
  cv::putText(img, "drop box", px(r.drop_center + Eigen::Vector2d(2.0, 0.0)), font, 0.45,
              {0, 120, 200}, 1, cv::LINE_AA);
  // Axes ticks every 10 m.
  for (double x = std::ceil(lo.x() / 10) * 10; x <= hi.x(); x += 10) {
    cv::line(img, px({x, lo.y()}), px({x, lo.y()}) + cv::Point(0, 6), {0, 0, 0});
    cv::putText(img, Fmt("%.0f", x), px({x, lo.y()}) + cv::Point(-10, 22), font, 0.4, {0, 0, 0});
  }
  for (double y = std::ceil(lo.y() / 10) * 10; y <= hi.y(); y += 10) {
    cv::line(img, px({lo.x(), y}), px({lo.x(), y}) - cv::Point(6, 0), {0, 0, 0});
    cv::putText(img, Fmt("%.0f", y), px({lo.x(), y}) + cv::Point(-40, 5), font, 0.4, {0, 0, 0});
  }
  cv::putText(img, "x east [m]", {W / 2 - 40, map_h - 15}, font, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
  cv::putText(img, "y north [m]", px({lo.x(), hi.y()}) + cv::Point(-75, -12), font, 0.5, {0, 0, 0}, 1,
              cv::LINE_AA);
  // Paths.
  for (size_t i = 0; i < r.agents.size(); ++i) {
    const auto& a = r.agents[i];
    for (size_t k = 1; k < a.path.size(); ++k) {
      cv::line(img, px(a.path[k - 1].head<2>()), px(a.path[k].head<2>()), AgentColor(i), 1,
               cv::LINE_AA);
    }
    cv::putText(img, a.id + ": " + std::to_string(a.delivered) + " delivered",
                {W - 260, top + 20 + 20 * static_cast<int>(i)}, font, 0.5, AgentColor(i), 1,
                cv::LINE_AA);
  }
  // Objects: start position; delivered filled, missed crossed (drawn at the final position).
  for (const auto& o : r.objects) {
    const cv::Scalar c = ObjectColor(o.color);
    if (o.delivered) {
      cv::circle(img, px(o.start), 5, c, cv::FILLED, cv::LINE_AA);
    } else {
      const cv::Point p = px(o.final);
      cv::line(img, p - cv::Point(6, 6), p + cv::Point(6, 6), c, 2, cv::LINE_AA);
      cv::line(img, p - cv::Point(6, -6), p + cv::Point(6, -6), c, 2, cv::LINE_AA);
    }
    if (o.kind == "moving") cv::circle(img, px(o.start), 8, c, 1, cv::LINE_AA);
  }
  cv::putText(img, "objects: filled = delivered (at start), x = missed (final), ring = moving",
              {left, 52}, font, 0.45, {60, 60, 60}, 1, cv::LINE_AA);
  // Separation strip.
  const int s_top = map_h + 30, s_bottom = H - 45;
  const double t_max = std::max(1.0, r.sim_time_s);
  double d_max = 5.0;
  for (const auto& [t, d] : r.separation) {
    if (d < 1e8) d_max = std::max(d_max, std::min(d, 60.0));
  }
  auto spx = [&](double t, double d) {
    return cv::Point(static_cast<int>(left + t / t_max * (W - left - right)),
                     static_cast<int>(s_bottom - std::min(d, d_max) / d_max * (s_bottom - s_top)));
  };
  cv::rectangle(img, spx(0, d_max), spx(t_max, 0), {0, 0, 0}, 1);
  cv::line(img, spx(0, 1.0), spx(t_max, 1.0), {0, 0, 220}, 1, cv::LINE_AA);
  cv::putText(img, "1 m", spx(0, 1.0) + cv::Point(-35, 5), font, 0.4, {0, 0, 220});
  for (size_t k = 1; k < r.separation.size(); ++k) {
    cv::line(img, spx(r.separation[k - 1].first, r.separation[k - 1].second),
             spx(r.separation[k].first, r.separation[k].second), {0, 0, 0}, 1, cv::LINE_AA);
  }
  cv::putText(img, Fmt("%.0f m", d_max), spx(0, d_max) + cv::Point(-50, 5), font, 0.4, {0, 0, 0});
  cv::putText(img, "minimum distance between any two MAVs [m] vs time [s] (0 .. " +
                       Fmt("%.0f", t_max) + " s)",
              {left, s_top - 8}, font, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
  cv::putText(img, "time [s]", {W / 2 - 30, H - 12}, font, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
  if (!cv::imwrite(path, img)) {
    if (error) *error = path + ": cannot write the PNG";
    return false;
  }
  return true;
}

}  // namespace magpie::sim
