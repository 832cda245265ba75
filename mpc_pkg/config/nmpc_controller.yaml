# Parameters of mpc_pkg/nmpc_controller: exactly the defaults of mpc_pkg/nmpc_params.py
# (NmpcParameters; a test checks it). Meaning, ranges and live flags: mpc_pkg/README.md.
# Frames at the ROS interface: map = ENU, base_link = FLU. The model's parameters (Table 1:
# mass, inertia, arm length, gamma, du_max) are in core_pkg/config/quadrotor_model.yaml, shared
# with the simulator: pass it after this file to fly another vehicle.
/**/nmpc_controller:
  ros__parameters:
    mode: 'path'
    horizon: 25
    dt: 0.05                         # [s]
    q_diag: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    r_diag: [1.0, 1.0, 1.0, 1.0]     # [1/N^2]
    v_max: 5.0                       # [m/s] live
    omega_max: 2.0                   # [rad/s]
    tracking_error_max: 2.5          # [m]
    euler_max: 1.2                   # [rad]
    d_safe: 1.0                      # [m] live
    n_obstacles: 6
    sqp_iterations: 2
    sqp_step_tolerance: 0.05
    compiled: true
    cache_dir: ''
    v_cruise: 2.0                    # [m/s] live
    a_max: 1.0                       # [m/s^2] live
    a_lat_max: 1.5                   # [m/s^2] live
    corner_distance: 1.5             # [m]
    max_lead: 1.5                    # [m]
    smoothing_resolution: 0.25       # [m]
    goal_tolerance: 0.3              # [m] live
    odom_timeout: 0.5                # [s]
    obstacle_spacing: 0.3            # [m]
    spiral_radius: 3.0               # [m]
    spiral_angular_speed: 0.4        # [rad/s]
    spiral_climb_rate: 0.1           # [m/s]
    spiral_duration: 60.0            # [s]
    spiral_center: [0.0, 0.0, 0.0]   # [m]
    spiral_center_from_start: true
    jump_distance: 1.0               # [m]
    failsafe_after: 3
    disturbance_estimation: true
    lockstep_sync: true
    sync_timeout: 3.0                # [s]
    frame_id: 'map'
    autostart: true
    map_update: 'points'             # rays: log-odds obstacle memory from the clouds' rays
    prob_hit: 0.7
    prob_miss: 0.4
    prob_occupied: 0.6
    prob_free: 0.45
    clamp_min: 0.1192
    clamp_max: 0.9
    min_neighbours: 1
