#include <gtest/gtest.h>

#include "closed_loop.hpp"
#include "magpie/position_control/options_yaml.hpp"

namespace magpie::control {
namespace {

TEST(OptionsYaml, BringupFileMatchesTheTunedDefaults) {
  PositionControllerOptions o;
  const std::string path = std::string(MAGPIE_SOURCE_DIR) + "/bringup/config/position_control.yaml";
  ASSERT_EQ(LoadPositionControllerYaml(path, &o), "");
  const PositionControllerOptions d = DefaultControllerOptions();
  EXPECT_DOUBLE_EQ(o.model.mass_kg, d.model.mass_kg);
  EXPECT_DOUBLE_EQ(o.model.roll_gain, d.model.roll_gain);
  EXPECT_DOUBLE_EQ(o.model.roll_time_constant_s, d.model.roll_time_constant_s);
  EXPECT_LT((o.model.drag_coefficients_ps - d.model.drag_coefficients_ps).norm(), 1e-3);
  EXPECT_EQ(o.nmpc.horizon_nodes, d.nmpc.horizon_nodes);
  EXPECT_DOUBLE_EQ(o.nmpc.max_thrust_n, d.nmpc.max_thrust_n);
  EXPECT_DOUBLE_EQ(o.nmpc.min_thrust_n, d.nmpc.min_thrust_n);
  EXPECT_DOUBLE_EQ(o.nmpc.obstacle_penalty, d.nmpc.obstacle_penalty);
  EXPECT_EQ(o.nmpc.q_position, d.nmpc.q_position);
  EXPECT_EQ(o.nmpc.r_input, d.nmpc.r_input);
  EXPECT_EQ(o.nmpc.hard_obstacle_constraints, d.nmpc.hard_obstacle_constraints);
  EXPECT_DOUBLE_EQ(o.observer.force_random_walk_n, d.observer.force_random_walk_n);
  EXPECT_DOUBLE_EQ(o.min_distance_m, 1.0);
  EXPECT_DOUBLE_EQ(o.yield_margin_m, d.yield_margin_m);
  EXPECT_DOUBLE_EQ(o.agents.lifespan_s, d.agents.lifespan_s);
  EXPECT_DOUBLE_EQ(o.observer.max_upward_force_n, d.observer.max_upward_force_n);
}

TEST(OptionsYaml, LayersAndRejectsBadInputNamingTheKey) {
  PositionControllerOptions o = DefaultControllerOptions();
  ASSERT_EQ(ApplyPositionControllerYaml("position_control: {own_id: 3, own_priority: 2}", "mav3",
                                        &o),
            "");
  EXPECT_EQ(o.own_id, 3u);
  EXPECT_EQ(o.own_priority, 2);
  EXPECT_DOUBLE_EQ(o.model.mass_kg, 3.6);  // untouched
  std::string err = ApplyPositionControllerYaml("position_control: {nmpc: {horizon_nodez: 3}}",
                                                "f.yaml", &o);
  EXPECT_NE(err.find("f.yaml: unknown key position_control.nmpc.horizon_nodez"),
            std::string::npos)
      << err;
  err = ApplyPositionControllerYaml("position_control: {min_distance_m: abc}", "f.yaml", &o);
  EXPECT_NE(err.find("position_control.min_distance_m = 'abc'"), std::string::npos) << err;
  err = ApplyPositionControllerYaml("position_control: {model: {drag_coefficients_ps: [1, 2]}}",
                                    "f.yaml", &o);
  EXPECT_NE(err.find("drag_coefficients_ps"), std::string::npos) << err;
  err = ApplyPositionControllerYaml("position_control: {nmpc: {max_tilt_rad: 3.0}}", "f.yaml",
                                    &o);
  EXPECT_NE(err.find("max_tilt_rad"), std::string::npos) << err;
  EXPECT_DOUBLE_EQ(o.nmpc.max_tilt_rad, 0.6);  // unchanged on error
  EXPECT_NE(ApplyPositionControllerYaml("other: 1", "f.yaml", &o).find("missing"),
            std::string::npos);
}

}  // namespace
}  // namespace magpie::control
