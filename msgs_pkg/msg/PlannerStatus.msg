# Result of one global planning request (published by planner_pkg/hlt_planner after every plan),
# and, in lockstep, the acknowledgement of every simulated step (step_ack, see the last fields).

# result codes
uint8 SUCCESS = 0
uint8 SUCCESS_SNAPPED = 1        # planned after snapping start and/or goal to the nearest free voxel
uint8 NO_PATH = 2                # start and goal are not connected in the inflated map
uint8 START_INVALID = 3          # start outside the bounds or inside an inflated obstacle
uint8 GOAL_INVALID = 4           # goal outside the bounds or inside an inflated obstacle
uint8 INVALID_INPUT = 5          # NaN/inf coordinates or a goal in a wrong frame
uint8 EMPTY_MAP = 6              # the planning grid has no cells or every cell is blocked
uint8 PATH_BLOCKED = 7           # the current path is blocked by newly sensed obstacles; replanning
uint8 WAITING_FOR_MAP = 8        # a goal is known but no map_cloud yet; planned once a map arrives
uint8 NO_GOAL = 9                # no goal yet (lockstep step acknowledgements before the first result)
uint8 MAP_UPDATED = 10           # a map_cloud was taken in (message: points, new voxels); no result

# stamp: time the plan was made (lockstep: the step it was made at); frame_id: map.
std_msgs/Header header

uint8 result                     # one of the codes above
string message                   # human-readable detail
string algorithm                 # hlt_star, lazy_theta_star or a_star

float64 planning_time_ms         # wall-clock planning time [ms]
uint64 expansions                # node expansions over all levels [-]
uint64 line_of_sight_checks      # line-of-sight checks over all levels [-]
float64 path_length              # length of the published path [m]
uint32 waypoint_count            # number of poses in the published path [-]
uint32 path_count                # planned_path messages published so far by this planner process [-]
bool step_ack                    # true: lockstep acknowledgement of the step header.stamp (may repeat
                                 # the last result code); false: an ordinary result report
builtin_interfaces/Time path_stamp  # step_ack: stamp of the newest planned_path published (path_count
                                 # > 0), so a (re)started controller knows the latched path is it
