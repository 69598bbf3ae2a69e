// A JSON summary of a run: score, crashes, collisions, separations and the achieved sensor
// rates, for `magpie_sim --report FILE.json` and scenario tests. Plain text, no JSON library.
#pragma once

#include <string>

#include "magpie/sim/world.hpp"

namespace magpie::sim {

// {"scenario": ..., "seed": ..., "sim_time_s": ..., "finished": ..., "objects_total": ...,
//  "delivered": ..., "delivered_by_color": {...}, "delivered_by_kind": {...},
//  "deliveries": [{"object": 3, "color": "red", "kind": "static", "agent": "mav1", "t_s": 12.5}],
//  "mission_time_s": ..., "dropped_outside": ..., "grasp_attempts": ..., "grasp_failures": ...,
//  "collisions": [{"t_s": ..., "agent": "mav1", "other": "mav2" | "obstacle"}],
//  "crashes": [{"t_s": ..., "agent": "mav1", "reason": "..."}],
//  "min_separation_m": x | null, "min_separation_airborne_m": x | null (null: never two),
//  "agents": {"mav1": {"battery_soc": ..., "crashed": ..., "sensor_rates_hz": {"imu": ...}}}}
// Sensor rates are the samples handed out by TakeSensorSamples divided by the simulated time.
std::string ReportJson(const World& world);

}  // namespace magpie::sim
