# Six MAVs on a non-rectangular (L-shaped, so non-convex) field with no manual regions: the
# arena is split automatically into six equal-area parts. Static and moving discs, wind.
name: six_agents
seed: 2
time_limit_s: 900
arena:
  boundary: [[0, 0], [80, 0], [80, 30], [40, 30], [40, 60], [0, 60]]
drop_zone: {center: [40, -4], size: [3, 3], height_m: 0.5}
agents:
  - {id: mav1, start: [30, -6, 0]}
  - {id: mav2, start: [34, -6, 0]}
  - {id: mav3, start: [38, -6, 0]}
  - {id: mav4, start: [42, -6, 0]}
  - {id: mav5, start: [46, -6, 0]}
  - {id: mav6, start: [50, -6, 0]}
objects:
  - {random: {count: 10, kind: static, colors: [red, green, blue], diameter_m: 0.2,
              min_separation_m: 3.0, margin_m: 2.0}}
  - {kind: moving, color: yellow, diameter_m: 0.2, position: [60, 15], speed_mps: 0.28}
  - {kind: moving, color: yellow, diameter_m: 0.2, position: [20, 45], speed_mps: 0.28}
moving_objects: {turn_rate_std_radps: 0.2, turn_rate_tau_s: 5.0, boundary_margin_m: 2.0}
environment:
  wind: {mean_mps: [1.5, 0.5, 0.0], gust_std_mps: 0.5}
gripper: {paint_failure_probability: 0.1}
