# A walled courtyard for flights with unknown_space: occupied: every wall is within 12 m of the
# flight, so a LiDAR with r_det >= 12 m gets a return on every ray in its fan and the space in
# front of the walls is observed (a ray without a return says nothing). A column and a box
# stand by the straight line from start to goal; the goal is in view from the start.
# Frame: map (REP-103 ENU: x east, y north, z up), metres. The ground z = 0 is not an obstacle.
world:
  name: courtyard
  description: "A 13 x 10 m courtyard walled 6 m high, a column and a box inside."
  bounds: {min: [-4.0, -7.0, 0.0], max: [13.0, 7.0, 8.0]}
  start: [0.0, 0.0, 2.0]
  goal: [9.0, 0.0, 2.0]
  obstacles:
    - {type: box, center: [4.5, -5.25, 3.0], size: [14.0, 0.5, 6.0]}
    - {type: box, center: [4.5, 5.25, 3.0], size: [14.0, 0.5, 6.0]}
    - {type: box, center: [-2.25, 0.0, 3.0], size: [0.5, 11.0, 6.0]}
    - {type: box, center: [11.25, 0.0, 3.0], size: [0.5, 11.0, 6.0]}
    - {type: cylinder, center: [4.5, 0.8], radius: 0.5, z_min: 0.0, z_max: 6.0}
    - {type: box, center: [7.0, -3.0, 3.0], size: [1.0, 2.0, 6.0]}
