#include "magpie/position_control/options_yaml.hpp"

#include <fstream>
#include <functional>
#include <map>
#include <sstream>

#include <yaml-cpp/yaml.h>

namespace magpie::control {
namespace {

using Setter = std::function<void(const YAML::Node&)>;

template <typename T>
Setter Scalar(T* field) {
  return [field](const YAML::Node& n) { *field = n.as<T>(); };
}

template <int N>
Setter Vector(Eigen::Matrix<double, N, 1>* field) {
  return [field](const YAML::Node& n) {
    if (!n.IsSequence() || static_cast<int>(n.size()) != N) {
      throw YAML::Exception(n.Mark(), "expected a sequence of " + std::to_string(N) + " numbers");
    }
    for (int i = 0; i < N; ++i) (*field)[i] = n[i].as<double>();
  };
}

std::map<std::string, Setter> Setters(PositionControllerOptions* o) {
  std::map<std::string, Setter> s;
  s["own_id"] = Scalar(&o->own_id);
  s["own_priority"] = Scalar(&o->own_priority);
  s["enable_disturbance_observer"] = Scalar(&o->enable_disturbance_observer);
  s["enable_avoidance"] = Scalar(&o->enable_avoidance);
  s["min_distance_m"] = Scalar(&o->min_distance_m);
  s["safety_margin_m"] = Scalar(&o->safety_margin_m);
  s["yield_margin_m"] = Scalar(&o->yield_margin_m);
  s["avoidance_range_m"] = Scalar(&o->avoidance_range_m);
  s["max_obstacles"] = Scalar(&o->max_obstacles);
  s["yaw_gain_ps"] = Scalar(&o->yaw_gain_ps);
  s["max_yaw_rate_radps"] = Scalar(&o->max_yaw_rate_radps);
  s["reference_extrapolation_s"] = Scalar(&o->reference_extrapolation_s);
  s["max_speed_mps"] = Scalar(&o->max_speed_mps);
  s["max_speed_direct_s"] = Scalar(&o->max_speed_direct_s);
  s["max_vertical_speed_mps"] = Scalar(&o->max_vertical_speed_mps);
  s["hold_last_command_s"] = Scalar(&o->hold_last_command_s);
  s["odometry_timeout_s"] = Scalar(&o->odometry_timeout_s);
  s["odometry_hover_s"] = Scalar(&o->odometry_hover_s);
  s["descend_speed_mps"] = Scalar(&o->descend_speed_mps);
  s["descend_accel_mps2"] = Scalar(&o->descend_accel_mps2);
  s["hand_over_on_odometry_loss"] = Scalar(&o->hand_over_on_odometry_loss);
  s["enable_static_constraints"] = Scalar(&o->enable_static_constraints);
  s["static_clearance_m"] = Scalar(&o->static_clearance_m);
  s["static_range_m"] = Scalar(&o->static_range_m);
  s["max_static_boxes"] = Scalar(&o->max_static_boxes);
  s["ground_z_m"] = Scalar(&o->ground_z_m);
  s["min_height_m"] = Scalar(&o->min_height_m);
  s["floor_slack_m"] = Scalar(&o->floor_slack_m);
  ModelParams* m = &o->model;
  s["model.mass_kg"] = Scalar(&m->mass_kg);
  s["model.gravity_mps2"] = Scalar(&m->gravity_mps2);
  s["model.roll_time_constant_s"] = Scalar(&m->roll_time_constant_s);
  s["model.pitch_time_constant_s"] = Scalar(&m->pitch_time_constant_s);
  s["model.roll_gain"] = Scalar(&m->roll_gain);
  s["model.pitch_gain"] = Scalar(&m->pitch_gain);
  s["model.drag_coefficients_ps"] = Vector<3>(&m->drag_coefficients_ps);
  NmpcOptions* n = &o->nmpc;
  s["nmpc.horizon_nodes"] = Scalar(&n->horizon_nodes);
  s["nmpc.node_dt_s"] = Scalar(&n->node_dt_s);
  s["nmpc.q_position"] = Vector<3>(&n->q_position);
  s["nmpc.q_velocity"] = Vector<3>(&n->q_velocity);
  s["nmpc.q_attitude"] = Vector<2>(&n->q_attitude);
  s["nmpc.r_input"] = Vector<3>(&n->r_input);
  s["nmpc.r_input_rate"] = Vector<3>(&n->r_input_rate);
  s["nmpc.terminal_weight_factor"] = Scalar(&n->terminal_weight_factor);
  s["nmpc.max_tilt_rad"] = Scalar(&n->max_tilt_rad);
  s["nmpc.min_thrust_n"] = Scalar(&n->min_thrust_n);
  s["nmpc.max_thrust_n"] = Scalar(&n->max_thrust_n);
  s["nmpc.sqp_iterations"] = Scalar(&n->sqp_iterations);
  s["nmpc.max_qp_iterations"] = Scalar(&n->max_qp_iterations);
  s["nmpc.obstacle_penalty"] = Scalar(&n->obstacle_penalty);
  s["nmpc.max_multiplier"] = Scalar(&n->max_multiplier);
  s["nmpc.pass_right_angle_rad"] = Scalar(&n->pass_right_angle_rad);
  s["nmpc.pass_right_speed_mps"] = Scalar(&n->pass_right_speed_mps);
  s["nmpc.obstacle_vertical_scale"] = Scalar(&n->obstacle_vertical_scale);
  s["nmpc.hard_obstacle_constraints"] = Scalar(&n->hard_obstacle_constraints);
  s["nmpc.static_activation_margin_m"] = Scalar(&n->static_activation_margin_m);
  DisturbanceObserverOptions* d = &o->observer;
  s["observer.position_std_m"] = Scalar(&d->position_std_m);
  s["observer.velocity_std_mps"] = Scalar(&d->velocity_std_mps);
  s["observer.attitude_std_rad"] = Scalar(&d->attitude_std_rad);
  s["observer.accel_noise_mps2"] = Scalar(&d->accel_noise_mps2);
  s["observer.attitude_noise_rad"] = Scalar(&d->attitude_noise_rad);
  s["observer.force_random_walk_n"] = Scalar(&d->force_random_walk_n);
  s["observer.initial_force_std_n"] = Scalar(&d->initial_force_std_n);
  s["observer.max_force_n"] = Scalar(&d->max_force_n);
  s["observer.max_upward_force_n"] = Scalar(&d->max_upward_force_n);
  s["observer.max_gap_s"] = Scalar(&d->max_gap_s);
  AgentFilterOptions* a = &o->agents;
  s["agents.lifespan_s"] = Scalar(&a->lifespan_s);
  s["agents.max_future_s"] = Scalar(&a->max_future_s);
  s["agents.max_speed_mps"] = Scalar(&a->max_speed_mps);
  s["agents.max_abs_position_m"] = Scalar(&a->max_abs_position_m);
  s["agents.jump_allowance_m"] = Scalar(&a->jump_allowance_m);
  s["agents.jump_confirm_samples"] = Scalar(&a->jump_confirm_samples);
  return s;
}

// Applies every leaf of `node` below `prefix`; throws std::runtime_error naming the key.
void Walk(const YAML::Node& node, const std::string& prefix,
          const std::map<std::string, Setter>& setters, const std::string& source) {
  for (const auto& kv : node) {
    const std::string key = prefix + kv.first.as<std::string>();
    const auto it = setters.find(key);
    if (it == setters.end()) {
      if (kv.second.IsMap()) {
        bool known_group = false;
        for (const auto& s : setters) known_group |= s.first.rfind(key + ".", 0) == 0;
        if (known_group) {
          Walk(kv.second, key + ".", setters, source);
          continue;
        }
      }
      throw std::runtime_error(source + ": unknown key position_control." + key);
    }
    try {
      it->second(kv.second);
    } catch (const YAML::Exception& e) {
      std::ostringstream v;
      v << kv.second;
      throw std::runtime_error(source + ": bad value for position_control." + key + " = '" +
                               v.str() + "' (" + e.msg + ")");
    }
  }
}

}  // namespace

std::string ApplyPositionControllerYaml(const std::string& yaml_text, const std::string& source,
                                        PositionControllerOptions* options) {
  PositionControllerOptions o = *options;
  try {
    const YAML::Node root = YAML::Load(yaml_text);
    const YAML::Node pc = root["position_control"];
    if (!pc || !pc.IsMap()) return source + ": missing map position_control";
    Walk(pc, "", Setters(&o), source);
  } catch (const std::exception& e) {
    return e.what();
  }
  const std::string err = o.Validate();
  if (!err.empty()) return source + ": invalid position_control options: " + err;
  *options = o;
  return "";
}

std::string LoadPositionControllerYaml(const std::string& path,
                                       PositionControllerOptions* options) {
  std::ifstream f(path);
  if (!f) return path + ": cannot open";
  std::stringstream ss;
  ss << f.rdbuf();
  return ApplyPositionControllerYaml(ss.str(), path, options);
}

}  // namespace magpie::control
