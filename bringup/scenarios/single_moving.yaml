# One MAV and one yellow disc driving at 1 km/h (0.28 m/s), as in the paper's moving pick-up.
name: single_moving
seed: 11
time_limit_s: 300
arena:
  boundary: [[0, 0], [30, 0], [30, 30], [0, 30]]
drop_zone: {center: [3, 3], size: [2, 2]}
agents:
  - {id: mav1, start: [6, 3, 0], start_yaw_rad: 1.5708}
objects:
  - {kind: moving, color: yellow, diameter_m: 0.2, position: [15, 15], speed_mps: 0.28}
moving_objects: {turn_rate_std_radps: 0.2, turn_rate_tau_s: 5.0, boundary_margin_m: 2.0}
environment:
  wind: {mean_mps: [1.0, 0.0, 0.0], gust_std_mps: 0.3}
