# Parameters of sim_pkg/quadrotor_sim (ros2 run sim_pkg quadrotor_sim --ros-args --params-file this).
# Every value here is the default of sim_pkg.sim.sim_params.SimParameters (a test checks it); the
# table with units, ranges and meanings is in sim_pkg/README.md. "live": may be changed at run time
# (ros2 param set). Frames: map = ENU, base_link = FLU. The model's parameters (Table 1: mass,
# inertia, arm length, gamma, du_max) are in core_pkg/config/quadrotor_model.yaml, shared with the
# NMPC: pass it after this file to fly another vehicle. The disturbances (plant, wind, odometry and
# IMU noise) are not listed here, so that a profile (parameter `disturbance`, profiles in
# sim_pkg/config/disturbance_profiles.yaml) can set them; a value given here would win over it.
/**/quadrotor_sim:
  ros__parameters:
    world: 'paper_obstacles'          # built-in name or path to a .yaml world / .3dmap voxel map
    world_resolution: 1.0             # [m] voxel edge for .3dmap worlds
    seed: -1                          # random world generators; -1 = the world file's seed
    clock_mode: 'real_time'           # real_time | lockstep (publishes /clock)
    dt: 0.05                          # [s] step = control period
    substeps: 10                      # RK4 substeps per step
    duration: 0.0                     # [s] live; simulated time to run, 0 = until shutdown
    paused: false                     # live
    lockstep_timeout: 0.5             # [s] wall; a later command is late (re-announced, counted)
    lockstep_give_up: 10.0            # [s] wall, live; then the held command steps (0 = never)
    lockstep_wait_first_command: true
    command_timeout: 0.5              # [s] live; real time: failsafe after this without commands
    command_source: ''                # live; '' = commands from any node
    vehicle_radius: 0.25              # [m] live; collision when clearance < this
    ground_is_obstacle: true          # ground z = 0 counts in the clearance
    start_from_world: true            # use the world's start position when it defines one
    initial_position: [0.0, 0.0, 1.0] # [m] map/ENU
    initial_yaw: 0.0                  # [rad] about map z, 0 = east
    vehicles: []                      # fleet: names, topics under <name>/; [] = one vehicle
    vehicle_starts: []                # fleet: x, y, z [m], yaw [rad] per vehicle
    vehicle_margin: 0.5               # [m] other vehicles sensed as spheres of arm_length + this
    vehicle_lookahead: 0.0            # [s] other vehicles also where they will be (velocity)
    r_det: 10.0                       # [m] live; obstacle sensor radius
    obstacles_rate: 5.0               # [Hz] live; simulated time, 0 = off
    obstacles_spacing: 0.25           # [m] live
    map_cloud_spacing: 0.25           # [m]
    sensor_model: 'surface'           # surface (the paper's, through walls) | lidar | depth_camera
    sensor_offset: [0.0, 0.0, 0.0]    # [m] sensor origin in base_link (FLU)
    sensor_rpy: [0.0, 0.0, 0.0]       # [rad] sensor orientation in base_link, R = Rz Ry Rx
    lidar_channels: 16
    lidar_vertical_fov: 30.0          # [deg] +-15 deg about the sensor's xy plane
    lidar_horizontal_samples: 900     # rays per ring and turn
    depth_camera_hfov: 87.0           # [deg]
    depth_camera_vfov: 58.0           # [deg]
    depth_camera_width: 160           # rays per row
    depth_camera_height: 120          # rows
    cloud_range_noise: 0.0            # [m] range error sigma along each ray
    cloud_dropout: 0.0                # probability of a missing return
    cloud_outlier_fraction: 0.0       # probability of a return replaced by a random point
    publish_map: true                 # false: no map_cloud (map_count 0), sensor only
    world_events: []                  # t [s], obstacle index, dx, dy, dz [m]; 5 per event
    frame_id: 'map'
    child_frame_id: 'base_link'
