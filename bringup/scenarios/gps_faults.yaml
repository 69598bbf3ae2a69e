# One MAV, RTK trouble for the state estimator: float, outage (with re-fix through float),
# single-point, a multipath jump and a VIO divergence, in calm air over an empty field.
name: gps_faults
seed: 13
time_limit_s: 400
arena:
  boundary: [[0, 0], [40, 0], [40, 40], [0, 40]]
drop_zone: {center: [2, 2], size: [2, 2]}
agents:
  - {id: mav1, start: [5, 5, 0]}
objects: []
sensors:
  gps: {refix_time_s: 8.0}
events:
  - {t_s: 30, agent: mav1, gps_mode: float, duration_s: 20}
  - {t_s: 80, agent: mav1, gps_mode: none, duration_s: 15}
  - {t_s: 130, agent: mav1, gps_mode: single, duration_s: 20}
  - {t_s: 180, agent: mav1, gps_jump_m: [2.0, -1.0, 0.5], duration_s: 3}
  - {t_s: 220, agent: mav1, vio_outage_s: 5}
  - {t_s: 260, agent: mav1, vio_divergence_s: 10}
