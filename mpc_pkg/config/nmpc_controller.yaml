# Parameters of mpc_pkg/nmpc_controller (ros2 run mpc_pkg nmpc_controller --ros-args --params-file this).
# OCP values are the paper's Table 1; frames at the ROS interface: map = ENU, base_link = FLU.
/**/nmpc_controller:
  ros__parameters:
    mode: path                    # path | spiral (Section 4.1 helix, no planner)
    horizon: 25                   # N_p = N_c
    dt: 0.05                      # [s]
    q_diag: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]   # Q = I12
    r_diag: [1.0, 1.0, 1.0, 1.0]  # R = I4
    du_max: 1.96                  # [N]
    v_max: 5.0                    # [m/s]
    omega_max: 2.0                # [rad/s]
    tracking_error_max: 2.5       # [m] per axis
    euler_max: 1.2                # [rad] roll and pitch
    d_safe: 1.0                   # [m]
    n_obstacles: 6                # k nearest obstacle points
    sqp_iterations: 2             # at most; 1 = real-time iteration
    sqp_step_tolerance: 0.05      # no 2nd iteration once max |step| is below this
    compiled: true                # compiled solver, cached under cache_dir
    cache_dir: ''                 # '' = ~/.cache/quadrotor_nmpc
    v_cruise: 2.0                 # [m/s]
    a_max: 1.0                    # [m/s^2]
    a_lat_max: 1.5                # [m/s^2]
    corner_distance: 1.5          # [m]
    max_lead: 1.5                 # [m]
    smoothing_resolution: 0.25    # [m]
    goal_tolerance: 0.3           # [m]
    odom_timeout: 0.5             # [s] node clock (sim time with use_sim_time)
    obstacle_spacing: 0.3         # [m]
    spiral_radius: 3.0            # [m]
    spiral_angular_speed: 0.4     # [rad/s]
    spiral_climb_rate: 0.1        # [m/s]
    spiral_duration: 60.0         # [s]
    spiral_center: [0.0, 0.0, 0.0]
    spiral_center_from_start: true
    frame_id: map
