// Objects to collect: thin ferrous discs lying on the ground (static), driven on smooth random
// paths (moving), carried by a gripper, falling after release, or delivered.
//
// Position convention: p_W is the centre of the disc's top face in W; on the ground
// p_W.z() = thickness_m. Moving discs follow a unicycle path at constant speed whose turn rate
// is an Ornstein-Uhlenbeck process (std turn_rate_std_radps, correlation turn_rate_tau_s); near
// the arena boundary they steer back towards the interior and they never leave the boundary
// inset by their radius plus boundary_margin_m.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "magpie/common/rng.hpp"
#include "magpie/sim/geometry2d.hpp"
#include "magpie/sim/obstacles.hpp"

namespace magpie::sim {

enum class ObjectKind { kStatic, kMoving };
const char* ObjectKindName(ObjectKind kind);

// Colours the scenario may use (MBZIRC 2017: red/green/blue static, yellow moving, orange large).
bool IsKnownColor(const std::string& color);
const std::vector<std::string>& KnownColors();

// Flat clutter on the ground that the camera sees but nobody can pick (painted marks, boards):
// what sim/render draws as Distractor. Colours: KnownDistractorColors() (the renderer's colour
// table names).
enum class DistractorKind { kSquare, kRectangle, kTriangle, kStripe };
const char* DistractorKindName(DistractorKind kind);
const std::vector<std::string>& KnownDistractorColors();

struct DistractorSpec {
  DistractorKind kind = DistractorKind::kSquare;
  std::string color = "white";
  Eigen::Vector2d position = Eigen::Vector2d::Zero();  // centre (triangle: centroid) in W [m]
  double size_m = 0.3;   // square side; rectangle/stripe length; triangle side, (0, 100]
  double aspect = 0.5;   // width / length (rectangle, stripe), (0, 1]
  double yaw_rad = 0.0;  // length axis from W x, [-pi, pi]
};

struct ObjectSpec {
  ObjectKind kind = ObjectKind::kStatic;
  std::string color = "red";
  double diameter_m = 0.2;                             // (0.02, 3]
  double thickness_m = 0.01;                           // (0, 0.5]
  double mass_kg = 0.1;                                // payload when carried, [0, 5]
  Eigen::Vector2d position = Eigen::Vector2d::Zero();  // initial centre in W [m]
  double speed_mps = 0.0;                              // moving only, (0, 5]
  double heading_rad = 0.0;  // initial heading of a moving object, from +x counter-clockwise
};

enum class ObjectStatus { kOnGround, kCarried, kFalling, kDelivered };
const char* ObjectStatusName(ObjectStatus status);

struct ObjectState {
  int id = 0;  // index in the scenario's object list
  ObjectSpec spec;
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();  // centre of the top face
  Eigen::Vector3d v_W = Eigen::Vector3d::Zero();
  double heading_rad = 0.0;
  double turn_rate_radps = 0.0;  // moving objects' current turn rate
  ObjectStatus status = ObjectStatus::kOnGround;
  int carrier = -1;       // agent index while carried, else -1
  int last_carrier = -1;  // who released it (delivery credit)
  bool moving() const {
    return spec.kind == ObjectKind::kMoving && status == ObjectStatus::kOnGround;
  }
};

struct MovingObjectOptions {
  double turn_rate_std_radps = 0.25;  // [0, 5]
  double turn_rate_tau_s = 4.0;       // [0.1, 100]
  double boundary_margin_m = 1.0;     // kept from the boundary in addition to the radius, [0, 20]
  double lookahead_s = 4.0;           // steer inwards when the point this far ahead is near, >0
  double max_turn_rate_radps = 0.6;   // steering limit, (0, 10]

  std::string Validate() const;
  template <class V>
  void VisitFields(V&& v) {
    v("turn_rate_std_radps", turn_rate_std_radps);
    v("turn_rate_tau_s", turn_rate_tau_s);
    v("boundary_margin_m", boundary_margin_m);
    v("lookahead_s", lookahead_s);
    v("max_turn_rate_radps", max_turn_rate_radps);
  }
};

// Advances one moving object lying on the ground by dt_s inside `arena`.
// Obstacles (optional) are treated like the boundary: a disc whose path ahead comes within
// radius + boundary_margin_m of one steers away from it, and it never moves into one (it waits
// and turns instead), as a real ground robot would be stopped.
void StepMovingObject(const MovingObjectOptions& options, const Polygon2d& arena, double dt_s,
                      common::Rng& rng, ObjectState* object,
                      const Obstacles* obstacles = nullptr);

}  // namespace magpie::sim
