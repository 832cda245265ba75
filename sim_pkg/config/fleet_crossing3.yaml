# A fleet file (tools/demo.py --fleet FILE, flight.launch.py fleet:=FILE): three drones swap
# places through the crossing point (24, 12, 4) beside paper_obstacles' cylinder, each one 1 m
# farther out than the one before (they reach the centre one after the other), the layout of
# ./demo.sh --drones 3. Frame: map (ENU), metres; yaw [rad] of the start, optional.
vehicles:
  - {name: drone1, start: [28.0, 12.0, 4.0], goal: [20.0, 12.0, 4.0]}
  - {name: drone2, start: [21.5, 16.330127, 4.0], goal: [26.5, 7.669873, 4.0]}
  - {name: drone3, start: [21.0, 6.803848, 4.0], goal: [27.0, 17.196152, 4.0]}
