# Random worlds of the world generator at paper_obstacles densities (its bounds and its
# 20 x 15 m obstacle region; 3 to 8 columns per world, paper_obstacles has 5 obstacles there),
# one drone, start and goal drawn free (1.5 m from every surface), 12 to 25 m apart, one of the
# simulator's disturbance profiles per flight (sim_pkg/config/disturbance_profiles.yaml: calm,
# 4 m/s cross wind, gusts with turbulence, the field profile with odometry noise) and one
# sensor set-up: the paper's surface sensor with the map (7 in 8), or a spinning LiDAR without
# a map, planner and NMPC on maps that clear along its rays (1 in 8).
name: paper_density
seed: 2026
flights: 1000
duration: 30.0
wall_limit: 300.0
worlds:
  - random:
      bounds: {min: [-10.0, -10.0, 0.0], max: [30.0, 25.0, 15.0]}
      count: [3, 5, 8]
      radius: [0.5, 2.5]
      height: [4.0, 12.0]
      region: {min: [0.0, 0.0], max: [20.0, 15.0]}
      min_gap: 3.0
sampling:
  clearance: 1.5
  altitude: [1.5, 6.0]
  min_distance: 12.0
  max_distance: 25.0
  margin: 3.0
fleet: [1]
sweep:
  sim.disturbance: [calm, breezy, gusty, field]
variants:
  - {name: surface_map, weight: 7}
  - name: lidar_no_map
    weight: 1
    sim: {sensor_model: lidar, publish_map: false}
    planner: {plan_without_map: true, map_update: rays}
    nmpc: {map_update: rays}
