# A quick look at every kind of world: built-ins, generated worlds and a fleet of three.
name: smoke
seed: 1
flights: 12
duration: 40.0
wall_limit: 120.0
worlds:
  - builtin: paper_obstacles
  - builtin: forest
  - random:
      bounds: {min: [-10.0, -10.0, 0.0], max: [30.0, 25.0, 15.0]}
      count: [5]
      radius: [0.5, 2.5]
      height: [4.0, 12.0]
      region: {min: [0.0, 0.0], max: [20.0, 15.0]}
      min_gap: 3.0
sampling: {clearance: 1.5, altitude: [1.5, 6.0], min_distance: 10.0, separation: 4.0}
fleet: [1, 1, 3]
sim: {vehicle_lookahead: 1.0}
