# Parameters of planner_pkg/hlt_planner (ros2 run planner_pkg hlt_planner --ros-args --params-file this).
# Frame: map (REP-103 ENU), metres.
/**/hlt_planner:
  ros__parameters:
    algorithm: hlt_star           # hlt_star | lazy_theta_star | a_star
    resolution: 0.25              # [m] planning voxel
    d_safe: 1.0                   # [m] Euclidean inflation of obstacles
    levels: 3                     # HLT* abstraction levels above the finest
    cluster_size: 2               # HLT* cells per axis merged per level
    snap_radius: 1.5              # [m] snap start/goal out of inflated obstacles (reported); 0 = never
    time_limit: 3.0               # [s] planning gives up (NO_PATH) after this
    bounds_min: [0.0, 0.0, 0.0]   # [m] planning volume; min == max = automatic from what is known
    bounds_max: [0.0, 0.0, 0.0]
    bounds_margin: 5.0            # [m]
    ground_z: 0.0                 # [m]
    unknown_is_occupied: false    # sensor-built maps: never-sensed space blocked (true) or free (false)
    r_det: 10.0                   # [m] sensor range (marks observed space)
    replan_on_obstacles: true
    use_goal_param: false         # plan to 'goal' once odometry is known (scripted runs)
    goal: [0.0, 0.0, 0.0]         # [m] map
    frame_id: map
