# Ten MAVs (issue 19): a 120 x 80 m field split automatically into ten equal-area regions,
# MBZIRC-like objects in proportion (20 static discs placed from the seed, 4 moving at 1 km/h),
# one drop box, wind with gusts, 20 % paint failures. The agents start in a row 4 m apart
# south of the box.
name: ten_agents
seed: 1
time_limit_s: 1200
arena:
  boundary: [[0, 0], [120, 0], [120, 80], [0, 80]]
drop_zone: {center: [60, -4], size: [3, 3], height_m: 0.5}
agents:
  - {id: mav1, start: [42, -8, 0]}
  - {id: mav2, start: [46, -8, 0]}
  - {id: mav3, start: [50, -8, 0]}
  - {id: mav4, start: [54, -8, 0]}
  - {id: mav5, start: [58, -8, 0]}
  - {id: mav6, start: [62, -8, 0]}
  - {id: mav7, start: [66, -8, 0]}
  - {id: mav8, start: [70, -8, 0]}
  - {id: mav9, start: [74, -8, 0]}
  - {id: mav10, start: [78, -8, 0]}
objects:
  - {random: {count: 20, kind: static, colors: [red, green, blue], diameter_m: 0.2,
              min_separation_m: 3.0, margin_m: 2.0}}
  - {kind: moving, color: yellow, diameter_m: 0.2, position: [30, 20], speed_mps: 0.28}
  - {kind: moving, color: yellow, diameter_m: 0.2, position: [90, 20], speed_mps: 0.28}
  - {kind: moving, color: yellow, diameter_m: 0.2, position: [30, 60], speed_mps: 0.28}
  - {kind: moving, color: yellow, diameter_m: 0.2, position: [90, 60], speed_mps: 0.28}
moving_objects: {turn_rate_std_radps: 0.2, turn_rate_tau_s: 5.0, boundary_margin_m: 2.0}
environment:
  wind: {mean_mps: [2.0, 0.0, 0.0], gust_std_mps: 0.5}
gripper: {paint_failure_probability: 0.2}
