# Ten MAVs on a small field (issue 19, the ctest's): 60 x 40 m split automatically into ten
# equal-area regions, 10 static discs placed from the seed and 2 moving at 1 km/h, light wind,
# 10 % paint failures. Agents start in a row 3 m apart south of the drop box.
name: ten_agents_small
seed: 1
time_limit_s: 600
arena:
  boundary: [[0, 0], [60, 0], [60, 40], [0, 40]]
drop_zone: {center: [30, -4], size: [3, 3], height_m: 0.5}
agents:
  - {id: mav1, start: [16.5, -8, 0]}
  - {id: mav2, start: [19.5, -8, 0]}
  - {id: mav3, start: [22.5, -8, 0]}
  - {id: mav4, start: [25.5, -8, 0]}
  - {id: mav5, start: [28.5, -8, 0]}
  - {id: mav6, start: [31.5, -8, 0]}
  - {id: mav7, start: [34.5, -8, 0]}
  - {id: mav8, start: [37.5, -8, 0]}
  - {id: mav9, start: [40.5, -8, 0]}
  - {id: mav10, start: [43.5, -8, 0]}
objects:
  - {random: {count: 10, kind: static, colors: [red, green, blue], diameter_m: 0.2,
              min_separation_m: 3.0, margin_m: 2.0}}
  - {kind: moving, color: yellow, diameter_m: 0.2, position: [15, 20], speed_mps: 0.28}
  - {kind: moving, color: yellow, diameter_m: 0.2, position: [45, 20], speed_mps: 0.28}
moving_objects: {turn_rate_std_radps: 0.2, turn_rate_tau_s: 5.0, boundary_margin_m: 2.0}
environment:
  wind: {mean_mps: [1.0, 0.5, 0.0], gust_std_mps: 0.3}
gripper: {paint_failure_probability: 0.1}
