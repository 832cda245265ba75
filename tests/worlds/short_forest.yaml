# The random set of tests/test_no_map_flights.py: the forest's generator (random_columns) with
# its column sizes, gaps and density (60 columns in 40 x 40 m there, 16 in 30 x 14 m here), on
# a 27 m flight instead of 51 m. load_world(this file, seed=N) draws forest N.
# Frame: map (REP-103 ENU: x east, y north, z up), metres. The ground z = 0 is not an obstacle.
world:
  name: short_forest
  description: "16 random columns (r 0.3-0.8 m, 4-12 m tall) in a 30 x 14 m strip."
  bounds: {min: [-18.0, -10.0, 0.0], max: [18.0, 10.0, 15.0]}
  start: [-13.5, 0.0, 2.0]
  goal: [13.5, 0.0, 3.0]
  random_columns:
    count: 16
    seed: 7
    radius: [0.3, 0.8]
    height: [4.0, 12.0]
    region: {min: [-15.0, -7.0], max: [15.0, 7.0]}
    min_gap: 2.5
    keep_clear: [[-13.5, 0.0, 2.0, 3.0], [13.5, 0.0, 3.0, 3.0]]
