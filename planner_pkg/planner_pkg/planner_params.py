"""The parameters of `hlt_planner`, written once (rclpy-free): the node declares them from this
schema, the Replanner takes an instance, the README table and config/hlt_planner.yaml are
generated from / checked against it. Frame: map (ENU), metres, seconds."""
from __future__ import annotations

from dataclasses import dataclass

from core_pkg.geometry.map_params import MapUpdateParameters
from planner_pkg.planner import ALGORITHMS
from core_pkg.schema import param

UNKNOWN_SPACE = ('free', 'occupied')


@dataclass(frozen=True)
class PlannerParameters(MapUpdateParameters):
    """Parameters of the planner node and of `replanner.Replanner` (the map update's are
    MapUpdateParameters', shared with the NMPC)."""

    algorithm: str = param('hlt_star', 'search algorithm; a change replans the active goal',
                           choices=ALGORITHMS, live=True)
    resolution: float = param(0.25, 'voxel edge of the planning grid', 'm', low=0.0,
                              low_open=True)
    d_safe: float = param(1.0, 'obstacles (and the ground) are inflated by this Euclidean '
                          'margin; a change re-inflates the map and replans the active goal',
                          'm', low=0.0, live=True)
    levels: int = param(3, 'HLT*: abstraction levels above the finest', low=1, high=8)
    cluster_size: int = param(2, 'HLT*: cells per axis merged into one cell of the next level',
                              low=2, high=8)
    snap_radius: float = param(1.5, 'start/goal inside an inflated obstacle are moved to the '
                               'nearest free voxel within this radius (reported); 0 = never',
                               'm', low=0.0, live=True)
    time_limit: float = param(3.0, 'give up planning after this long (NO_PATH)', 's', low=0.0,
                              low_open=True, live=True)
    bounds_min: tuple = param((0.0, 0.0, 0.0), 'planning volume min corner in map; '
                              'bounds_min == bounds_max = automatic (grows to hold the map, '
                              'start and goal)', 'm', size=3)
    bounds_max: tuple = param((0.0, 0.0, 0.0), 'planning volume max corner in map', 'm', size=3)
    bounds_margin: float = param(5.0, 'automatic bounds: the box of obstacles, start and goal '
                                 'grown by this', 'm', low=0.0)
    max_extent: float = param(2000.0, 'points, starts and goals with a coordinate farther than '
                              'this from the map origin are dropped / refused (outliers)', 'm',
                              low=0.0, low_open=True)
    max_cells: int = param(40_000_000, 'the planning grid never has more cells than this '
                           '(memory bound, about 10 bytes per cell); obstacle points outside '
                           'the largest box that fits are not used', low=1000)
    ground_z: float = param(0.0, 'height of the ground plane in map; automatic bounds never go '
                            'below it', 'm')
    ground_is_obstacle: bool = param(True, 'the ground plane is an obstacle inflated by d_safe '
                                     '(no point of a path lower than ground_z + d_safe)')
    min_altitude: float = param(0.0, 'no point of a path lower than ground_z + this (besides '
                                'ground_is_obstacle)', 'm', low=0.0)
    plan_without_map: bool = param(False, 'plan before a map_cloud arrived, on the sensed '
                                   'obstacles only (else WAITING_FOR_MAP)', live=True)
    unknown_space: str = param('free', 'never-observed space: free (plan optimistically through '
                               'it, replan as it is seen) or occupied (plan only through '
                               'observed space); observed = map_update points: within r_det of '
                               'a sensing position, rays: touched by a ray',
                               choices=UNKNOWN_SPACE)
    known_radius: float = param(1.5, 'map_update rays, unknown_space free: never-observed '
                                'cells within this of the vehicle and of a return are avoided '
                                "by the plan when a path avoids them (the sensor's blind zones "
                                'next to it are not flown into unseen); 0: off',
                                'm', low=0.0, live=True)
    r_det: float = param(10.0, 'sensor range: cells within it of the vehicle count as observed '
                         '(map_update points)', 'm', low=0.0)
    replan_on_obstacles: bool = param(True, 'replan when newly sensed obstacles block the '
                                      'remaining path', live=True)
    shortcut_gain: float = param(1.0, 'map_update rays: when cleared voxels may open a shorter '
                                 'route, a replan is flown if it is shorter than the rest of '
                                 'the current path by more than this', 'm', low=0.0, live=True)
    use_goal_param: bool = param(False, "plan to the 'goal' parameter once odometry is known")
    goal: tuple = param((0.0, 0.0, 0.0), 'scripted goal in map', 'm', size=3)
    frame_id: str = param('map', 'the map frame (ENU) of inputs and outputs')
    lockstep_sync: bool = param(True, 'with use_sim_time: handle inputs in simulated-time order, '
                                'one step per sim_status, acknowledged on planner_status')
    ack_timeout: float = param(0.5, 'wait at most this long (wall) for reliable subscribers to '
                               'acknowledge a planned_path', 's', low=0.0)
    autostart: bool = param(True, 'configure and activate by itself (lifecycle); false: wait '
                            'for a lifecycle manager (ros2 lifecycle set)')
    controller: str = param('nmpc_controller', "the controller node (name relative to the "
                            "planner's namespace) whose v_cruise a FlyTo cruise_speed sets")

    @staticmethod
    def consistency(values: dict) -> list[str]:
        """Cross-parameter rules: explicit bounds must be a non-empty box."""
        out = []
        lo, hi = values['bounds_min'], values['bounds_max']
        if tuple(lo) != tuple(hi) and not all(a < b for a, b in zip(lo, hi)):
            out.append(f'bounds_min {list(lo)} must be below bounds_max {list(hi)} on every '
                       'axis (or equal to it: automatic bounds)')
        if values['max_extent'] / values['resolution'] >= 1_000_000:
            out.append('max_extent / resolution must be below 1e6 cells')
        return out + MapUpdateParameters.map_errors(values)
