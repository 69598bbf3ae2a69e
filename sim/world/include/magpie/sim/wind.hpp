// Wind: a mean plus Ornstein-Uhlenbeck gusts, uniform over the arena.
//
// Each gust component g follows dg = -g / tau dt + sigma sqrt(2 / tau) dW, a first-order
// Gauss-Markov process with stationary standard deviation sigma and correlation time tau. It is
// integrated exactly: g_{k+1} = a g_k + sigma sqrt(1 - a^2) n_k, a = exp(-dt / tau), so the
// statistics do not depend on the step size. The vertical component has sigma scaled by
// vertical_ratio. Wind velocity is the air velocity in W (ENU) [m/s].
#pragma once

#include <cstdint>
#include <string>

#include <Eigen/Core>

#include "magpie/common/rng.hpp"

namespace magpie::sim {

struct WindOptions {
  Eigen::Vector3d mean_mps = Eigen::Vector3d::Zero();  // mean air velocity in W [m/s], |.| <= 30
  double gust_std_mps = 0.0;    // stationary std of each horizontal gust component, [0, 10]
  double gust_tau_s = 3.0;      // gust correlation time [s], [0.1, 100]
  double vertical_ratio = 0.3;  // vertical gust std / horizontal, [0, 1]

  std::string Validate() const;
  template <class V>
  void VisitFields(V&& v) {
    v("mean_mps", mean_mps);
    v("gust_std_mps", gust_std_mps);
    v("gust_tau_s", gust_tau_s);
    v("vertical_ratio", vertical_ratio);
  }
};

class WindModel {
public:
  // Gusts start from a draw of their stationary distribution.
  WindModel(const WindOptions& options, uint64_t seed);
  void Step(double dt_s);
  Eigen::Vector3d wind_W_mps() const { return options_.mean_mps + gust_; }
  const Eigen::Vector3d& gust_W_mps() const { return gust_; }
  const WindOptions& options() const { return options_; }

private:
  WindOptions options_;
  common::Rng rng_;
  Eigen::Vector3d gust_ = Eigen::Vector3d::Zero();
};

}  // namespace magpie::sim
