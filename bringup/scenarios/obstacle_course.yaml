# Five MAVs on an L-shaped (non-convex) 80 x 60 m field with a 10 m tall block (taller than the
# 8 m sweep) inside it, two light poles, fast discs (5 km/h) that start beside the block and
# wander past it, a 1 km/h disc in the open, and 3.6 m/s gusty wind. No manual regions: the
# field is split automatically.
# The case of the safety work (docs/control.md "Static obstacles and the ground", docs/mission.md
# "Pick-ups next to obstacles"): the position controller keeps every mode clear of the block, the
# mission does not descend on a disc beside it, and the discs cannot drive through it.
name: obstacle_course
seed: 1
time_limit_s: 900
arena:
  boundary: [[0, 0], [80, 0], [80, 30], [40, 30], [40, 60], [0, 60]]
drop_zone: {center: [40, -4], size: [3, 3], height_m: 0.5}
agents:
  - {id: mav1, start: [32, -7, 0]}
  - {id: mav2, start: [36, -7, 0]}
  - {id: mav3, start: [40, -8, 0]}
  - {id: mav4, start: [44, -7, 0]}
  - {id: mav5, start: [48, -7, 0]}
objects:
  - {random: {count: 10, kind: static, colors: [red, green, blue], diameter_m: 0.2,
              min_separation_m: 3.0, margin_m: 2.0}}
  - {kind: static, color: red, diameter_m: 0.2, position: [16.7, 40.0]}     # 1.3 m from the block
  - {kind: static, color: blue, diameter_m: 0.2, position: [20.0, 35.5]}    # 1.5 m from it
  - {kind: moving, color: yellow, diameter_m: 0.2, position: [19.0, 46.0], speed_mps: 1.39,
     heading_rad: -1.5708}                                                  # along its west wall
  - {kind: moving, color: yellow, diameter_m: 0.2, position: [24.0, 35.8], speed_mps: 1.39,
     heading_rad: 0.0}                                                      # along its south wall
  - {kind: moving, color: yellow, diameter_m: 0.2, position: [60.0, 15.0], speed_mps: 0.28}   # 1 km/h, in the open
moving_objects: {turn_rate_std_radps: 0.2, turn_rate_tau_s: 5.0, boundary_margin_m: 1.0}
obstacles:
  - {box: {center: [21.0, 40.0, 5.0], size: [6.0, 6.0, 10.0]}}       # the block, x 18..24, y 37..43
  - {cylinder: {center: [60, 20], radius_m: 0.15, height_m: 6.0}}     # light poles
  - {cylinder: {center: [10, 15], radius_m: 0.15, height_m: 6.0}}
octomap_resolution_m: 0.2
environment:
  wind: {mean_mps: [3.4, 1.2, 0.0], gust_std_mps: 0.8, gust_tau_s: 3.0}
gripper: {paint_failure_probability: 0.1}
