# Two MAVs and a single disc between them: both may go for it. The paper reports 1 m kept
# between two MAVs servoing the same object; score.min_separation_airborne_m measures it.
name: two_agents_one_object
seed: 5
time_limit_s: 300
arena:
  boundary: [[0, 0], [20, 0], [20, 20], [0, 20]]
drop_zone: {center: [10, -3], size: [3, 3]}
agents:
  - {id: mav1, start: [7, -4, 0], start_yaw_rad: 1.5708}
  - {id: mav2, start: [13, -4, 0], start_yaw_rad: 1.5708}
objects:
  - {kind: static, color: red, diameter_m: 0.2, position: [10, 10]}
