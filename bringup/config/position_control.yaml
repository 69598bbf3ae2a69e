# Position control (components/position_control): NMPC + EKF disturbance observer + reactive
# avoidance. Units are in the key names (SI: m, s, rad, N, kg). A per-MAV file overrides this
# common one key by key (own_id and own_priority at least). Ranges are checked at configure
# time (PositionControllerOptions::Validate); see docs/control.md for the tuning guide.
# Values below are identified for the simulator's hexacopter (sim::Multicopter defaults).
position_control:
  own_id: 0                   # this agent's id; its own AgentState is ignored
  own_priority: 0             # larger wins same-goal conflicts; ties: smaller id wins
  enable_disturbance_observer: true
  enable_avoidance: true      # false only for negative-control experiments
  min_distance_m: 1.0         # separation kept to every agent, (0, 20]
  safety_margin_m: 0.1        # added to the constraint for transients and noise, [0, 5]
  yield_margin_m: 0.3         # extra distance an outranked agent keeps, [0, 5]
  avoidance_range_m: 8.0      # agents further away are ignored, (0, 1000]
  max_obstacles: 5            # closest agents used as constraints, [0, 16]
  yaw_gain_ps: 1.5            # yaw rate per rad of yaw error, (0, 20]
  max_yaw_rate_radps: 1.0     # (0, 10]
  reference_extrapolation_s: 2.0  # p + v t without trajectory, t up to this, [0, 60]
  max_speed_mps: 0.0          # default approach speed limit (PositionReference.max_speed = 0),
                              # 0 = none (the tilt bound limits), [0, 30]
  max_speed_direct_s: 0.5     # under a speed limit, goals within max_speed * this are flown to
                              # directly (no carrot), [0, 5]
  max_vertical_speed_mps: 1.0 # under a speed limit, the carrot climbs/sinks at most this fast
                              # (servo approach from the sweep altitude), 0 = 3D limit only, [0, 30]
  hold_last_command_s: 0.1    # solver failure: repeat last good command this long, [0, 5]
  odometry_timeout_s: 0.1     # odometry older than this is lost (MRS: 0.1 s), (0, 5]
  odometry_hover_s: 1.0       # then hover level this long before descending, [0, 60]
  descend_speed_mps: 0.5      # open-loop descent speed, (0, 5]
  descend_accel_mps2: 0.5     # acceleration used to reach it, (0, 5]
  hand_over_on_odometry_loss: true  # after the hover: no command, the FCU's failsafe lands it
                                    # (false: the open-loop descent above)
  # Static constraints in every mode (docs/control.md "Static obstacles and the ground"): the
  # surveyed map (the component's octomap_file, merged into boxes) and a floor above the ground.
  enable_static_constraints: true  # false only for negative-control experiments
  static_clearance_m: 1.0     # vehicle centre to any mapped obstacle surface, [0, 20]; below the
                              # planner's 1.5 m so planned paths never lean on it
  static_range_m: 8.0         # boxes nearer than this are constraints, (0, 1000]
  max_static_boxes: 8         # nearest boxes used, [0, 64]
  ground_z_m: 0.0             # ground height in the world frame, [-1e4, 1e4]
  min_height_m: 1.0           # floor above the ground outside planned descents, [0, 100]
  floor_slack_m: 0.3          # floor kept this far below the plan's lowest point, [0, 10]
  model:
    mass_kg: 3.6              # nominal mass (sim::MulticopterParams::mass_kg), (0, 100]
    gravity_mps2: 9.80665     # (0, 20]
    roll_time_constant_s: 0.26   # first-order attitude loop tau (ETH identified 0.26), (0.01, 2]
    pitch_time_constant_s: 0.26
    roll_gain: 1.0            # steady-state attitude / command (ETH's vehicle: 0.77; the sim's
    pitch_gain: 1.0           # flight controller model: 1.0), [0.3, 2]
    drag_coefficients_ps: [0.0972, 0.0972, 0.1667]  # linear drag / mass, 1/s, each [0, 5]
  nmpc:
    horizon_nodes: 20         # N, [15, 40]
    node_dt_s: 0.1            # N * node_dt_s >= 1.5 s, (0.02, 0.5]
    q_position: [12.0, 12.0, 20.0]   # 1/m^2
    q_velocity: [4.0, 4.0, 6.0]      # (s/m)^2
    q_attitude: [1.0, 1.0]           # 1/rad^2
    r_input: [20.0, 20.0, 0.5]       # roll_ref, pitch_ref 1/rad^2; thrust 1/(m/s^2)^2; > 0
    r_input_rate: [10.0, 10.0, 0.2]  # per node change of the inputs, >= 0
    terminal_weight_factor: 4.0      # [1, 100]
    max_tilt_rad: 0.6         # hard bound on |roll_ref|, |pitch_ref|, (0, 1.2]
    min_thrust_n: 12.0        # hard thrust bounds, 0 <= min < max; a third of hover keeps
                              # rotor headroom for yaw (the mixer gives yaw what is left)
    max_thrust_n: 60.0        # >= 1.1 * mass * g; sim maximum 66 N
    sqp_iterations: 1         # Gauss-Newton iterations per tick (1 = real-time iteration)
    max_qp_iterations: 30     # [1, 200]
    obstacle_penalty: 500.0   # augmented-Lagrangian rho, 1/m^2, (0, 1e6]
    max_multiplier: 5000.0    # (0, 1e7]
    pass_right_angle_rad: 0.35   # rotation of the constraint normal for approaching agents, [0, 0.8]
    pass_right_speed_mps: 1.0    # closing speed giving the full rotation, (0, 20]
    obstacle_vertical_scale: 1.0 # 1 = spheres, 0 = vertical cylinders, [0, 1]
    hard_obstacle_constraints: true  # hard QP constraints when feasible, else soft (AL)
    static_activation_margin_m: 1.0  # static constraints kept by more than this at every node
                                     # stay out of the QP, [0, 100]
  observer:
    position_std_m: 0.05      # odometry noise, (0, 10]
    velocity_std_mps: 0.1     # (0, 10]
    attitude_std_rad: 0.02    # (0, 1]
    accel_noise_mps2: 0.5     # unmodelled acceleration, (0, 50]
    attitude_noise_rad: 0.05  # (0, 10]
    force_random_walk_n: 5.0  # how fast F_ext may change, N/sqrt(s), (0, 1000]
    initial_force_std_n: 5.0  # (0, 1000]
    max_force_n: 30.0         # |F_ext| clamp, (0, 1000]
    max_upward_force_n: 5.0   # upward F_ext clamp (ground reaction before take-off), [0, 1000]
    max_gap_s: 0.5            # longer odometry gaps reset the filter, (0, 10]
  agents:
    lifespan_s: 0.5           # AgentState older than this is dropped, (0, 10]
    max_future_s: 0.1         # tolerated clock skew, [0, 1]
    max_speed_mps: 15.0       # plausible agent speed, (0, 100]
    max_abs_position_m: 10000.0  # plausible |p_W|, (0, 1e7]
    jump_allowance_m: 0.5     # [0, 100]
    jump_confirm_samples: 3   # consistent samples that confirm a jump, [1, 100]
