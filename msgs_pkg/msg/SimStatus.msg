# Status of the quadrotor simulator, published by sim_pkg/quadrotor_sim after every step.

# stamp: simulation time of the state this status describes; frame_id: map.
std_msgs/Header header

uint64 step                      # integration steps taken since start [-]
float64 clearance                # distance from the vehicle centre to the nearest obstacle surface,
                                 # exact against the true world geometry [m]; +inf if the world has none
bool in_collision                # clearance < vehicle_radius at this step
uint32 collision_count           # steps so far with in_collision true [-]
uint32 rejected_commands         # RotorThrust messages rejected so far: NaN/inf, wrong size, or a
                                 # frame_id other than base_link (or empty) [-]
uint32 clamped_commands          # commands so far with at least one thrust clamped to [0, F_max] [-]
uint32 ignored_commands          # lockstep: commands whose stamp does not answer the current step
                                 # (stale, duplicate, future); never applied [-]
uint32 foreign_commands          # commands refused because a node other than command_source
                                 # publishes on rotor_thrusts [-]
uint32 command_publishers        # publishers on rotor_thrusts now (more than 1 is warned about) [-]
bool command_lost                # real time: no valid command for command_timeout; the failsafe
                                 # (level, brake, hold altitude) flies the vehicle
uint32 command_losses            # real time: times the command was lost so far [-]
uint32 lockstep_timeouts         # lockstep steps whose command came later than lockstep_timeout (the
                                 # step was re-announced while waiting) [-]
uint32 lockstep_holds            # lockstep steps advanced with the held command after
                                 # lockstep_give_up without one [-]
float64[4] applied_thrust        # rotor thrusts F1..F4 applied during the step that ended here [N]
builtin_interfaces/Time obstacles_stamp  # newest obstacles cloud published so far
uint32 obstacles_count           # obstacles clouds published so far; 0: none yet (then
                                 # obstacles_stamp names no cloud; a cloud of step 0 is stamped 0)
builtin_interfaces/Time map_stamp        # stamp of the map_cloud published (latched) so far
uint32 map_count                 # map_cloud messages published so far; 0: none, and lockstep consumers
                                 # wait for no map (the planner and NMPC use map_stamp's map at step k)
geometry_msgs/Point sensor_origin  # where the newest obstacles cloud was sensed from (the sensor's
                                 # origin in map [m]), so a map can cast each return's ray from it
builtin_interfaces/Time odom_stamp     # stamp of the newest odom published so far (the time of the
                                 # state it measures: with odometry latency it is older than header)
uint32 odom_count                # odom messages published so far; 0: none yet (lockstep consumers
                                 # wait for the odom named here, not for one stamped t_k)
builtin_interfaces/Time imu_stamp      # stamp of the newest imu published so far
uint32 imu_count                 # imu messages published so far; 0: none (the simulator publishes no
                                 # imu, and lockstep consumers wait for none)
# Fleets (parameter vehicles): one SimStatus per vehicle, on <name>/sim_status.
string vehicle                   # the vehicle this status describes; '' = the single default vehicle
float64 vehicle_distance         # centre distance to the nearest other vehicle [m]; +inf alone
string nearest_vehicle           # its name; '' alone
bool vehicle_collision           # vehicle_distance < 2 vehicle_radius (the two bodies touch)
uint32 vehicle_collision_count   # steps so far with vehicle_collision true [-]
float64 fleet_min_distance       # smallest centre distance between any two vehicles at this step [m];
                                 # +inf alone
string[] waiting_for             # lockstep, fleet: vehicles whose command of this step is late (the
                                 # step is re-announced until it comes or lockstep_give_up passes)
