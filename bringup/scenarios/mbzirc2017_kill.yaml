# mbzirc2017.yaml with one agent lost: mav3's flight stack is killed at 120 s (in --processes
# mode its container gets SIGKILL). Its FCU's failsafe lands it; mav1 and mav2 take over the
# unswept part of its region (docs/mission.md §4b). Everything else is mbzirc2017.yaml.
name: mbzirc2017_kill
seed: 1                       # RNG seed; --seed overrides
time_limit_s: 1200            # 20 minutes, as in the competition
physics_rate_hz: 400
geodetic_origin: {latitude_deg: 24.4175, longitude_deg: 54.4390, altitude_m: 5.0}  # Abu Dhabi
arena:
  boundary: [[0, 0], [90, 0], [90, 60], [0, 60]]   # ENU metres, counter-clockwise
  regions:                                          # one convex region per agent
    - [[0, 0], [30, 0], [30, 60], [0, 60]]
    - [[30, 0], [60, 0], [60, 60], [30, 60]]
    - [[60, 0], [90, 0], [90, 60], [60, 60]]
drop_zone: {center: [45, -4], size: [3, 3], height_m: 0.5}
agents:                                             # on the ground at the start zone
  - {id: mav1, start: [39, -6, 0], start_yaw_rad: 1.5708}
  - {id: mav2, start: [45, -8, 0], start_yaw_rad: 1.5708}
  - {id: mav3, start: [51, -6, 0], start_yaw_rad: 1.5708}
objects:
  - {kind: static, color: red, diameter_m: 0.2, position: [12.0, 30.5]}
  - {kind: static, color: green, diameter_m: 0.2, position: [47.5, 12.0]}
  - {kind: static, color: blue, diameter_m: 0.2, position: [78.0, 48.0]}
  - {kind: static, color: red, diameter_m: 0.2, position: [65.0, 8.5]}
  - {random: {count: 8, kind: static, colors: [red, green, blue], diameter_m: 0.2,
              min_separation_m: 3.0, margin_m: 2.0}}
  - {kind: moving, color: yellow, diameter_m: 0.2, position: [60, 20], speed_mps: 0.28}
  - {kind: moving, color: yellow, diameter_m: 0.2, position: [25, 40], speed_mps: 0.28,
     heading_rad: 3.1}
  - {kind: moving, color: yellow, diameter_m: 0.2, position: [45, 50], speed_mps: 0.28,
     heading_rad: -1.5}
moving_objects: {turn_rate_std_radps: 0.2, turn_rate_tau_s: 5.0, boundary_margin_m: 2.0}
obstacles:                                          # surveyed; exported as an OctoMap
  - {cylinder: {center: [30, 30], radius_m: 0.15, height_m: 6.0}}   # light poles
  - {cylinder: {center: [60, 30], radius_m: 0.15, height_m: 6.0}}
  - {cylinder: {center: [45, 58], radius_m: 0.15, height_m: 6.0}}
  - {box: {center: [88.5, 30, 2.0], size: [1.0, 8.0, 4.0]}}         # a camera tower
octomap_resolution_m: 0.2
environment:
  wind: {mean_mps: [2.0, 0.0, 0.0], gust_std_mps: 0.5, gust_tau_s: 3.0}
gripper: {paint_failure_probability: 0.2}           # the paint layer defeated the EPM at times
sensors:
  gps: {refix_time_s: 5.0}                          # RTK float for 5 s after an outage
  vio: {drift_altitude_scale_m: 10.0}               # VIO drift doubles at 10 m altitude
distractors:                                        # painted lines and litter for the camera
  - {kind: stripe, color: white, position: [45, 30], size_m: 60.0, aspect: 0.005, yaw_rad: 1.5708}
  - {kind: rectangle, color: dark_grey, position: [20, 10], size_m: 1.2, aspect: 0.6}
  - {random: {count: 30, kinds: [square, triangle, rectangle], colors: [white, grey, brown, black],
              size_m: [0.1, 0.6]}}
events:
  - {t_s: 120, agent: mav3, kill: true}   # exploring then (seed 1): it carries no disc
