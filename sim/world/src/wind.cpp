#include "magpie/sim/wind.hpp"

#include <cmath>

#include "check.hpp"

namespace magpie::sim {

std::string WindOptions::Validate() const {
  internal::Checker c;
  c.Finite("mean_mps", mean_mps);
  c.Range("mean_mps", mean_mps.allFinite() ? mean_mps.norm() : NAN, 0.0, 30.0);
  c.Range("gust_std_mps", gust_std_mps, 0.0, 10.0);
  c.Range("gust_tau_s", gust_tau_s, 0.1, 100.0);
  c.Range("vertical_ratio", vertical_ratio, 0.0, 1.0);
  return c.str();
}

WindModel::WindModel(const WindOptions& options, uint64_t seed)
    : options_(options.Validate().empty() ? options : WindOptions()), rng_(seed) {
  const Eigen::Vector3d std(options_.gust_std_mps, options_.gust_std_mps,
                            options_.gust_std_mps * options_.vertical_ratio);
  gust_ = rng_.Gaussian3(std);
}

void WindModel::Step(double dt_s) {
  if (!std::isfinite(dt_s) || dt_s <= 0.0) return;
  const double a = std::exp(-dt_s / options_.gust_tau_s);
  const double s = std::sqrt(1.0 - a * a);
  const Eigen::Vector3d std(options_.gust_std_mps, options_.gust_std_mps,
                            options_.gust_std_mps * options_.vertical_ratio);
  gust_ = a * gust_ + s * rng_.Gaussian3(std);
}

}  // namespace magpie::sim
