# Status of one NMPC step (published by mpc_pkg/nmpc_controller once per control step).

# status codes
uint8 OK = 0                     # hard-constrained problem solved, first input applied
uint8 SLACK_ACTIVE = 1           # solved, but slack on tracking/state/obstacle constraints > tolerance
uint8 SOLVER_FAILED_FALLBACK = 2 # solver failed: the shifted previous plan is applied
uint8 NO_REFERENCE = 3           # no planned path (and not in spiral mode): hovering in place
uint8 STALE_INPUT = 4            # no odometry yet, or older than the timeout: hover command sent
uint8 GOAL_REACHED = 5           # within the goal tolerance: hovering at the goal
uint8 ODOM_JUMP = 6              # odometry moved further than any feasible motion (estimator
                                 # reset): holding position at the new estimate, cold start
uint8 FAILSAFE = 7               # consecutive solver failures: the hover/position-hold law flies

# stamp: time of the odometry sample the step was computed from; frame_id: map.
std_msgs/Header header

uint8 status                     # one of the codes above
string message                   # human-readable detail for the status (empty when OK)

float64 solve_time_ms            # wall-clock time of the optimisation in this step [ms]
uint32 sqp_iterations            # SQP iterations taken in this step [-]
float64 cost                     # value of the cost Eq. (9) at the solution [-]
float64 max_slack                # largest slack variable value at the solution [m] (0 when no slack used)

# Distance from the vehicle centre to the nearest point of the obstacle cloud [m];
# +inf when no obstacle point is within the detection radius r_det.
float64 nearest_obstacle_distance

# Tracking error p - p_ref at the current step [m], expressed in map (ENU): x east, y north, z up.
geometry_msgs/Vector3 tracking_error

# Lockstep steps solved without all of their inputs after sync_timeout (README: lockstep) [-]
uint32 sync_timeouts
