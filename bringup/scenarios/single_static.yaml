# Smallest useful scenario: one MAV, one red disc in a 20 x 20 m field, calm air.
name: single_static
seed: 7
time_limit_s: 300
arena:
  boundary: [[0, 0], [20, 0], [20, 20], [0, 20]]
drop_zone: {center: [2, 2], size: [2, 2]}
agents:
  - {id: mav1, start: [5, 2, 0]}
objects:
  - {kind: static, color: red, diameter_m: 0.2, position: [10, 10]}
