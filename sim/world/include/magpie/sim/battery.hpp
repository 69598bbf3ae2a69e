// LiPo battery pack: open-circuit voltage from the state of charge, an ohmic resistance and one
// RC polarisation branch (voltage sag that deepens under sustained load and recovers at rest).
//
//   E(soc) = cells * OCV_cell(soc)                (piecewise-linear LiPo discharge curve)
//   V = E - V_p - I R0,   dV_p/dt = (I R_p - V_p) / tau_p
//   P = V I   ->   I = ((E - V_p) - sqrt((E - V_p)^2 - 4 R0 P)) / (2 R0)
//   dsoc/dt = -I / (3600 capacity_ah)
// The load P is the motors' electrical power plus avionics_power_w. When the terminal voltage
// falls below cells * cutoff_voltage_per_cell_v (or the charge is gone) the pack is depleted,
// latched: the flight controller cuts the motors. low() is what an operator or mission sees.
#pragma once

#include <string>

namespace magpie::sim {

struct BatteryOptions {
  int cells = 6;                              // series cells, [1, 14]
  double capacity_ah = 5.0;                   // [0.1, 100]
  double initial_soc = 1.0;                   // state of charge at start, [0, 1]
  double internal_resistance_ohm = 0.03;      // pack ohmic resistance R0, [0, 1]
  double polarization_resistance_ohm = 0.02;  // R_p, [0, 1]
  double polarization_tau_s = 30.0;           // tau_p, [1, 1000]
  double avionics_power_w = 40.0;             // computer, sensors, radio [W], [0, 1000]
  double low_voltage_per_cell_v = 3.55;       // low() below cells * this [V], [3.0, 4.2]
  double cutoff_voltage_per_cell_v = 3.2;     // depleted below cells * this [V], [2.5, low)

  std::string Validate() const;
  template <class V>
  void VisitFields(V&& v) {
    v("cells", cells);
    v("capacity_ah", capacity_ah);
    v("initial_soc", initial_soc);
    v("internal_resistance_ohm", internal_resistance_ohm);
    v("polarization_resistance_ohm", polarization_resistance_ohm);
    v("polarization_tau_s", polarization_tau_s);
    v("avionics_power_w", avionics_power_w);
    v("low_voltage_per_cell_v", low_voltage_per_cell_v);
    v("cutoff_voltage_per_cell_v", cutoff_voltage_per_cell_v);
  }
};

// Open-circuit voltage of one LiPo cell at a state of charge in [0, 1] [V].
double LipoCellOpenCircuitVoltage(double soc);

class Battery {
public:
  explicit Battery(const BatteryOptions& options);
  // Draws `motor_power_w` (>= 0; NaN counts as 0) plus the avionics for dt_s.
  void Step(double dt_s, double motor_power_w);

  double voltage_v() const { return voltage_v_; }  // terminal voltage
  double current_a() const { return current_a_; }
  double soc() const { return soc_; }  // [0, 1]
  double charge_ah() const { return soc_ * options_.capacity_ah; }
  double open_circuit_voltage_v() const;
  bool low() const;
  bool depleted() const { return depleted_; }
  const BatteryOptions& options() const { return options_; }

private:
  BatteryOptions options_;
  double soc_;
  double polarization_v_ = 0.0;
  double current_a_ = 0.0;
  double voltage_v_;
  bool depleted_ = false;
};

}  // namespace magpie::sim
