# Two MAVs whose regions are on the far side from where they start: both fly across the arena
# at the same altitude, head-on, right after take-off (the avoidance test of the full stack).
name: crossing
seed: 5
time_limit_s: 400
arena:
  boundary: [[0, 0], [30, 0], [30, 20], [0, 20]]
  regions:
    - [[0, 0], [15, 0], [15, 20], [0, 20]]      # mav1's, but mav1 starts on the right
    - [[15, 0], [30, 0], [30, 20], [15, 20]]    # mav2's, but mav2 starts on the left
drop_zone: {center: [15, -3], size: [3, 3]}
agents:
  - {id: mav1, start: [26, 3, 0]}
  - {id: mav2, start: [4, 3, 0]}
objects:
  - {kind: static, color: red, diameter_m: 0.2, position: [4, 15]}
  - {kind: static, color: blue, diameter_m: 0.2, position: [26, 15]}
environment:
  wind: {mean_mps: [1.0, 0.0, 0.0], gust_std_mps: 0.3}
