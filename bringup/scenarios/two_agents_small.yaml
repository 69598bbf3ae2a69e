# Two MAVs, a few static and one moving disc, a pole, gusty wind and scheduled faults: a GPS
# float episode, a multipath jump, a VIO outage and a VIO divergence.
name: two_agents_small
seed: 3
time_limit_s: 600
arena:
  boundary: [[0, 0], [30, 0], [30, 20], [0, 20]]
  regions:
    - [[0, 0], [15, 0], [15, 20], [0, 20]]
    - [[15, 0], [30, 0], [30, 20], [15, 20]]
drop_zone: {center: [15, -3], size: [3, 3]}
agents:
  - {id: mav1, start: [12, -5, 0]}
  - {id: mav2, start: [18, -5, 0], sensors: {gps: {rate_hz: 5.0}}}
objects:
  - {kind: static, color: green, diameter_m: 0.2, position: [5, 5]}
  - {random: {count: 3, kind: static, colors: [red, blue], diameter_m: 0.2}}
  - {kind: moving, color: yellow, diameter_m: 0.2, position: [20, 10], speed_mps: 0.28}
obstacles:
  - {cylinder: {center: [15, 10], radius_m: 0.2, height_m: 5.0}}
environment:
  wind: {mean_mps: [1.0, 0.5, 0.0], gust_std_mps: 0.8}
gripper: {paint_failure_probability: 0.1}
events:
  - {t_s: 60, agent: mav1, gps_mode: float, duration_s: 30}
  - {t_s: 120, agent: mav2, gps_jump_m: [1.0, 0.0, 0.0], duration_s: 2}
  - {t_s: 150, agent: mav2, vio_outage_s: 3}
  - {t_s: 200, agent: mav1, vio_divergence_s: 5}
