# A calibration flight (docs/hardware.md "Calibration"): one MAV over eight surveyed static discs,
# its camera mounted 3 degrees and 5 cm off the nominal mounting of bringup/common.yaml
# (rpy_offset_rad of 1.732 deg about each axis; the optical centre 2.887 cm off along each axis).
# Every grasp fails (the paint layer, probability 1), so the discs never move and the MAV comes
# down over each of them again and again: sightings from the 8 m sweep down to 1 m, in gusty
# wind. magpie_eval_calibration records it and recovers the mounting (results.md).
name: calibration_flight
seed: 1
time_limit_s: 300
arena:
  boundary: [[0, 0], [24, 0], [24, 16], [0, 16]]
drop_zone: {center: [12, -3], size: [3, 3]}
agents:
  - id: mav1
    start: [12, -5, 0]
    camera: {p_BC_m: [0.128868, -0.028868, -0.071132], rpy_offset_rad: [0.030230, -0.030230, 0.030230]}
objects:
  - {kind: static, color: red, position: [4, 3]}
  - {kind: static, color: green, position: [10, 4]}
  - {kind: static, color: blue, position: [17, 3]}
  - {kind: static, color: yellow, position: [21, 6]}
  - {kind: static, color: green, position: [20, 12]}
  - {kind: static, color: red, position: [14, 11]}
  - {kind: static, color: blue, position: [7, 13]}
  - {kind: static, color: yellow, position: [3, 9]}
environment:
  wind: {mean_mps: [1.0, 0.5, 0.0], gust_std_mps: 0.5}
gripper: {paint_failure_probability: 1.0}
