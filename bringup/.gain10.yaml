# The flight stack every MAV container runs; bringup/mavN.yaml includes this file and overrides
# it key by key. Keys: docs/architecture.md ("Container configuration"); each component's
# parameters with units: its README (components/<name>/README.md) and docs/parameters.md.
# magpie_mission loads this file for every agent of a scenario and sets the scenario-specific
# parameters (agent_index, num_agents, arena, regions, drop zone, map, geodetic origin, camera
# mounting) from the scenario.
domain_id: 42                 # DDS domain of the whole team [0, 232]
qos_profiles: qos_profiles.xml
clock: sim                    # wall on hardware; sim: follow the simulator's rt/clock
log_level: info               # debug | info | warn | error
components:
  state_estimation:           # IMU + VIO + RTK-GNSS error-state EKF -> rt/<a>/odometry
    plugin: magpie_state_estimation_component
    parameters:
      geodetic_origin: [24.4175, 54.4390, 5.0]   # lat deg, lon deg, alt m of the world frame
      gnss_antenna_B_m: [0.0, 0.0, 0.15]          # m, body frame
  position_control:           # NMPC + disturbance observer + avoidance -> attitude/thrust, 100 Hz
    plugin: magpie_position_control_component
    parameters:
      options_file: config/position_control.yaml
      rate_hz: 100.0
  object_detection:           # colour blobs + inverse projection -> rt/<a>/object_detections
    plugin: magpie_object_detection
    parameters:
      colors_file: config/colors.yaml
      camera_position_B_m: [0.10, 0.0, -0.10]     # m, optical centre in the body frame
      camera_rpy_offset_rad: [0.0, 0.0, 0.0]      # rad, from the nadir mounting
      edge_variance_px2: 0.1041667                # px^2, camera edge spread: 5/48 = the
                                                  # simulated camera; measure yours (README)
  object_tracking:            # Kalman filters + Hungarian -> rt/<a>/object_tracks
    plugin: magpie_object_tracking
    parameters:
      accel_std_mps2: 1.0                         # m/s^2: a 5 km/h disc turning at 0.6 rad/s
  gripper:                    # EPM pulses and Hall-sensor contact
    plugin: magpie_gripper
  mission:                    # the decentralized FSM -> references, gripper, AgentState
    plugin: magpie_mission_component
    parameters:
      num_agents: 3
      arena_boundary_m: [0, 0, 90, 0, 90, 60, 0, 60]   # m, ENU, counter-clockwise
      drop_zone_m: [45.0, -4.0, 0.5]                    # m, box centre x, y and top z
      drop_size_m: [3.0, 3.0]                           # m, box x and y extent
      sweep_altitude_m: 8.0                             # m
      takeover_help_min_gain_m: 10.0
      transit_speed_mps: 6.0
                                                        # (the sweep stays at 3 m/s)
      land_fast_speed_mps: 1.5                          # m/s above 2 m, then 0.5 m/s
      require_preflight: true                           # no take-off while the checks below fail
  preflight:                  # pre-flight checks -> rt/<a>/preflight/status (docs/hardware.md)
    plugin: magpie_preflight
    parameters:               # each sensor's least rate over window_s; magpie_mission sets
      min_imu_hz: 100.0       # Hz   half of each simulated sensor's rate
      min_magnetometer_hz: 20.0
      min_vio_hz: 10.0
      min_gnss_hz: 2.5
      min_camera_hz: 4.0
      min_gripper_hz: 20.0
      min_battery_hz: 2.0
      min_gnss_status: 2      # NavSatStatus: 2 = RTK (GBAS)
      max_gnss_sigma_m: 0.1   # m, horizontal 1-sigma: RTK fixed (float is ~0.3 m)
      require_fcu: false      # true on a PX4 (px4_bridge's rt/<a>/fcu/status; --fcu px4 sets it)
