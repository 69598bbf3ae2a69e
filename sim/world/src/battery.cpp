#include "magpie/sim/battery.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "check.hpp"

namespace magpie::sim {
namespace {

// A typical LiPo cell discharge curve at low rate: open-circuit voltage vs state of charge.
constexpr std::array<double, 11> kSoc{0.0, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 1.0};
constexpr std::array<double, 11> kOcv{3.27, 3.61, 3.69, 3.73, 3.77, 3.79,
                                      3.82, 3.87, 3.92, 3.98, 4.20};

}  // namespace

std::string BatteryOptions::Validate() const {
  internal::Checker c;
  c.Range("cells", cells, 1, 14);
  c.Range("capacity_ah", capacity_ah, 0.1, 100.0);
  c.Range("initial_soc", initial_soc, 0.0, 1.0);
  c.Range("internal_resistance_ohm", internal_resistance_ohm, 0.0, 1.0);
  c.Range("polarization_resistance_ohm", polarization_resistance_ohm, 0.0, 1.0);
  c.Range("polarization_tau_s", polarization_tau_s, 1.0, 1000.0);
  c.Range("avionics_power_w", avionics_power_w, 0.0, 1000.0);
  c.Range("low_voltage_per_cell_v", low_voltage_per_cell_v, 3.0, 4.2);
  c.Range("cutoff_voltage_per_cell_v", cutoff_voltage_per_cell_v, 2.5, 4.2);
  c.Condition(cutoff_voltage_per_cell_v < low_voltage_per_cell_v, "cutoff_voltage_per_cell_v",
              cutoff_voltage_per_cell_v, "a number below low_voltage_per_cell_v");
  return c.str();
}

double LipoCellOpenCircuitVoltage(double soc) {
  if (!std::isfinite(soc)) return kOcv.front();
  soc = std::clamp(soc, 0.0, 1.0);
  for (size_t i = 1; i < kSoc.size(); ++i) {
    if (soc <= kSoc[i]) {
      const double t = (soc - kSoc[i - 1]) / (kSoc[i] - kSoc[i - 1]);
      return kOcv[i - 1] + t * (kOcv[i] - kOcv[i - 1]);
    }
  }
  return kOcv.back();
}

Battery::Battery(const BatteryOptions& options)
    : options_(options.Validate().empty() ? options : BatteryOptions()),
      soc_(options_.initial_soc),
      voltage_v_(open_circuit_voltage_v()) {}

double Battery::open_circuit_voltage_v() const {
  return options_.cells * LipoCellOpenCircuitVoltage(soc_);
}

bool Battery::low() const {
  return depleted_ || voltage_v_ < options_.cells * options_.low_voltage_per_cell_v;
}

void Battery::Step(double dt_s, double motor_power_w) {
  if (!std::isfinite(dt_s) || dt_s <= 0.0) return;
  if (!std::isfinite(motor_power_w) || motor_power_w < 0.0) motor_power_w = 0.0;
  const double power =
      depleted_ ? options_.avionics_power_w : motor_power_w + options_.avionics_power_w;
  const double e = open_circuit_voltage_v() - polarization_v_;
  const double r0 = options_.internal_resistance_ohm;
  double current;
  if (r0 <= 1e-9) {
    current = e > 0.0 ? power / e : 0.0;
  } else {
    const double disc = e * e - 4.0 * r0 * power;
    // Beyond the maximum deliverable power the pack sits at its maximum power point.
    current = disc >= 0.0 ? (e - std::sqrt(disc)) / (2.0 * r0) : e / (2.0 * r0);
  }
  current = std::max(0.0, current);
  const double a = std::exp(-dt_s / options_.polarization_tau_s);
  polarization_v_ = current * options_.polarization_resistance_ohm +
                    (polarization_v_ - current * options_.polarization_resistance_ohm) * a;
  soc_ = std::max(0.0, soc_ - current * dt_s / (3600.0 * options_.capacity_ah));
  current_a_ = current;
  voltage_v_ = open_circuit_voltage_v() - polarization_v_ - current * r0;
  if (soc_ <= 0.0 || voltage_v_ < options_.cells * options_.cutoff_voltage_per_cell_v) {
    depleted_ = true;
  }
}

}  // namespace magpie::sim
