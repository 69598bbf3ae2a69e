#include "magpie/sim/objects.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "check.hpp"

namespace magpie::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Is the point at least `clearance` inside the arena?
bool InsideWithClearance(const Polygon2d& arena, const Eigen::Vector2d& p, double clearance) {
  return Contains(arena, p) && DistanceToBoundary(arena, p) >= clearance;
}

}  // namespace

const char* ObjectKindName(ObjectKind kind) {
  return kind == ObjectKind::kMoving ? "moving" : "static";
}

const char* ObjectStatusName(ObjectStatus status) {
  switch (status) {
    case ObjectStatus::kOnGround:
      return "on_ground";
    case ObjectStatus::kCarried:
      return "carried";
    case ObjectStatus::kFalling:
      return "falling";
    case ObjectStatus::kDelivered:
      return "delivered";
  }
  return "on_ground";
}

const char* DistractorKindName(DistractorKind kind) {
  switch (kind) {
    case DistractorKind::kSquare:
      return "square";
    case DistractorKind::kRectangle:
      return "rectangle";
    case DistractorKind::kTriangle:
      return "triangle";
    case DistractorKind::kStripe:
      return "stripe";
  }
  return "square";
}

const std::vector<std::string>& KnownDistractorColors() {
  // Kept in sync with sim/render's ColorTable().
  static const std::vector<std::string> kColors{
      "red",       "green", "blue",  "yellow", "orange", "white",   "light_grey", "grey",
      "dark_grey", "black", "metal", "brown",  "sand",   "asphalt", "grass",      "concrete"};
  return kColors;
}

const std::vector<std::string>& KnownColors() {
  static const std::vector<std::string> kColors{"red", "green", "blue", "yellow", "orange"};
  return kColors;
}

bool IsKnownColor(const std::string& color) {
  const auto& c = KnownColors();
  return std::find(c.begin(), c.end(), color) != c.end();
}

std::string MovingObjectOptions::Validate() const {
  internal::Checker c;
  c.Range("turn_rate_std_radps", turn_rate_std_radps, 0.0, 5.0);
  c.Range("turn_rate_tau_s", turn_rate_tau_s, 0.1, 100.0);
  c.Range("boundary_margin_m", boundary_margin_m, 0.0, 20.0);
  c.Range("lookahead_s", lookahead_s, 0.01, 100.0);
  c.Range("max_turn_rate_radps", max_turn_rate_radps, 0.01, 10.0);
  return c.str();
}

void StepMovingObject(const MovingObjectOptions& options, const Polygon2d& arena, double dt_s,
                      common::Rng& rng, ObjectState* object, const Obstacles* obstacles) {
  if (!object->moving() || !(dt_s > 0.0)) return;
  const double speed = object->spec.speed_mps;
  const double clearance = 0.5 * object->spec.diameter_m + options.boundary_margin_m;
  // Smooth random turning (exact OU update).
  const double a = std::exp(-dt_s / options.turn_rate_tau_s);
  object->turn_rate_radps = a * object->turn_rate_radps +
                            options.turn_rate_std_radps * std::sqrt(1.0 - a * a) * rng.Gaussian();
  const Eigen::Vector2d p = object->p_W.head<2>();
  const Eigen::Vector2d dir(std::cos(object->heading_rad), std::sin(object->heading_rad));
  const Eigen::Vector2d ahead = p + dir * speed * options.lookahead_s;
  const double z = object->p_W.z();
  // Distance of a ground point to the nearest obstacle (+inf without obstacles).
  auto obstacle_distance = [&](const Eigen::Vector2d& q) {
    return obstacles == nullptr || obstacles->empty()
               ? std::numeric_limits<double>::infinity()
               : obstacles->Distance(Eigen::Vector3d(q.x(), q.y(), z));
  };
  const double radius = 0.5 * object->spec.diameter_m;
  if (obstacle_distance(ahead) < clearance || obstacle_distance(p) < clearance) {
    // Steer away from the obstacle: along the gradient of its distance (central differences).
    constexpr double kStep = 0.05;
    const Eigen::Vector2d away(
        obstacle_distance(p + Eigen::Vector2d(kStep, 0)) - obstacle_distance(p - Eigen::Vector2d(kStep, 0)),
        obstacle_distance(p + Eigen::Vector2d(0, kStep)) - obstacle_distance(p - Eigen::Vector2d(0, kStep)));
    const Eigen::Vector2d to = away.norm() > 1e-9 ? away : Eigen::Vector2d(-dir);
    const double desired = std::atan2(to.y(), to.x());
    const double error = std::remainder(desired - object->heading_rad, 2.0 * kPi);
    object->turn_rate_radps =
        std::copysign(std::min(options.max_turn_rate_radps, std::abs(error) / dt_s), error);
  } else if (!InsideWithClearance(arena, ahead, clearance) ||
             !InsideWithClearance(arena, p, clearance)) {
    // Steer inwards: away from the nearest boundary point (works for non-convex arenas too).
    const Eigen::Vector2d inward = p - ClosestBoundaryPoint(arena, p);
    const Eigen::Vector2d to = inward.norm() > 1e-9 ? inward : Centroid(arena) - p;
    const double desired = std::atan2(to.y(), to.x());
    const double error = std::remainder(desired - object->heading_rad, 2.0 * kPi);
    object->turn_rate_radps =
        std::copysign(std::min(options.max_turn_rate_radps, std::abs(error) / dt_s), error);
  }
  object->turn_rate_radps = std::clamp(object->turn_rate_radps, -options.max_turn_rate_radps,
                                       options.max_turn_rate_radps);
  object->heading_rad =
      std::remainder(object->heading_rad + object->turn_rate_radps * dt_s, 2.0 * kPi);
  const Eigen::Vector2d new_dir(std::cos(object->heading_rad), std::sin(object->heading_rad));
  const Eigen::Vector2d next = p + new_dir * speed * dt_s;
  // Hard guarantee: the disc never overlaps the boundary or an obstacle (it waits and turns).
  if (InsideWithClearance(arena, next, radius) && obstacle_distance(next) >= radius) {
    object->p_W.head<2>() = next;
    object->v_W = Eigen::Vector3d(new_dir.x() * speed, new_dir.y() * speed, 0.0);
    return;
  }
  object->v_W.setZero();
}

}  // namespace magpie::sim
