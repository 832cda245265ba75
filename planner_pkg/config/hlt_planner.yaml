# Parameters of planner_pkg/hlt_planner (ros2 run planner_pkg hlt_planner --ros-args --params-file this).
# Exactly the defaults of planner_pkg/planner_params.py (checked by test/test_planner_params.py);
# meanings, units and ranges in planner_pkg/README.md. Frame: map (REP-103 ENU), metres.
/**/hlt_planner:
  ros__parameters:
    map_update: points
    prob_hit: 0.7
    prob_miss: 0.4
    prob_occupied: 0.6
    prob_free: 0.45
    clamp_min: 0.1192
    clamp_max: 0.9
    min_neighbours: 1
    algorithm: hlt_star
    resolution: 0.25
    d_safe: 1.0
    levels: 3
    cluster_size: 2
    snap_radius: 1.5
    time_limit: 3.0
    bounds_min: [0.0, 0.0, 0.0]
    bounds_max: [0.0, 0.0, 0.0]
    bounds_margin: 5.0
    max_extent: 2000.0
    max_cells: 40000000
    ground_z: 0.0
    ground_is_obstacle: true
    min_altitude: 0.0
    plan_without_map: false
    unknown_space: free
    known_radius: 1.5
    r_det: 10.0
    replan_on_obstacles: true
    shortcut_gain: 1.0
    use_goal_param: false
    goal: [0.0, 0.0, 0.0]
    frame_id: map
    lockstep_sync: true
    ack_timeout: 0.5
    autostart: true
    controller: nmpc_controller
