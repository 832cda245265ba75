"""ROS 2 node `hlt_planner`: plans collision-free any-angle paths with HLT* (or the flat
Lazy Theta* / A* baselines) on the inflated voxel map, from the vehicle to the goal.

Thin by design: the map is ``occupancy_map.ObstacleMap``, the search ``planner.plan``; the node
converts messages (map frame = ENU), holds parameters and decides when to replan: on a new goal,
and when newly sensed obstacles block the remaining path. It never publishes a path that the
current inflated map says is blocked.
"""
from __future__ import annotations

from typing import Optional

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header

from msgs_pkg.msg import PlannerStatus
from planner_pkg import errors
from planner_pkg.line_of_sight import BACKEND as LOS_BACKEND
from planner_pkg.occupancy_map import ObstacleMap, auto_bounds
from planner_pkg.planner import ALGORITHMS, plan
from planner_pkg.segment_check import nearest_segment
from sim_pkg.ros_io.node_main import run_node
from sim_pkg.ros_io.path_msg import path_from_points
from sim_pkg.ros_io.point_cloud import read_cloud

_DEFAULTS = {
    'algorithm': ('hlt_star', 'hlt_star, lazy_theta_star or a_star'),
    'resolution': (0.25, 'voxel edge of the planning grid [m]'),
    'd_safe': (1.0, 'obstacles are inflated by this Euclidean margin [m]'),
    'levels': (3, 'HLT*: number of abstraction levels above the finest [-]'),
    'cluster_size': (2, 'HLT*: cells per axis merged into one cell of the next level [-]'),
    'snap_radius': (1.5, 'start/goal inside an inflated obstacle are moved to the nearest free '
                         'voxel within this radius (and it is reported); 0 = never [m]'),
    'time_limit': (3.0, 'give up planning after this long (reported as NO_PATH) [s]'),
    'bounds_min': ([0.0, 0.0, 0.0], 'planning volume min corner in map [m]; min == max = automatic'),
    'bounds_max': ([0.0, 0.0, 0.0], 'planning volume max corner in map [m]'),
    'bounds_margin': (5.0, 'automatic bounds: obstacle/start/goal box grown by this [m]'),
    'ground_z': (0.0, 'automatic bounds never go below this height [m]'),
    'unknown_is_occupied': (False, 'maps from the obstacle sensor: plan through never-sensed '
                                   'space (false) or treat it as blocked (true)'),
    'r_det': (10.0, 'sensor range: cells within it of the vehicle count as observed [m]'),
    'replan_on_obstacles': (True, 'replan when newly sensed obstacles block the path'),
    'use_goal_param': (False, "plan to the 'goal' parameter once odometry is known"),
    'goal': ([0.0, 0.0, 0.0], 'scripted goal in map [m]'),
    'frame_id': ('map', 'the map frame (ENU) of inputs and outputs'),
}


def _result_code(exc: errors.PlanningError, start_in_bounds: bool) -> int:
    """PlannerStatus result code of a planning error."""
    if isinstance(exc, (errors.NoPathError, errors.PlanningTimeoutError)):
        return PlannerStatus.NO_PATH
    if isinstance(exc, errors.StartOccupiedError):
        return PlannerStatus.START_INVALID
    if isinstance(exc, errors.GoalOccupiedError):
        return PlannerStatus.GOAL_INVALID
    if isinstance(exc, errors.EmptyMapError):
        return PlannerStatus.EMPTY_MAP
    if isinstance(exc, errors.OutOfBoundsError):
        return PlannerStatus.GOAL_INVALID if start_in_bounds else PlannerStatus.START_INVALID
    return PlannerStatus.INVALID_INPUT


class HltPlannerNode(Node):
    """Parameters are documented in planner_pkg/README.md and config/hlt_planner.yaml."""

    def __init__(self) -> None:
        super().__init__('hlt_planner')
        self.p = {name: self.declare_parameter(name, value, ParameterDescriptor(description=doc)).value
                  for name, (value, doc) in _DEFAULTS.items()}
        if self.p['algorithm'] not in ALGORITHMS:
            raise ValueError(f"algorithm must be one of {ALGORITHMS}, got {self.p['algorithm']!r}")
        self.frame_id = self.p['frame_id']
        self.map: Optional[ObstacleMap] = None
        self.pending_points = np.zeros((0, 3))    # points received before the map has bounds
        self.position: Optional[np.ndarray] = None
        self.goal: Optional[np.ndarray] = None
        self.path: Optional[np.ndarray] = None

        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.path_pub = self.create_publisher(Path, 'planned_path', latched)
        self.status_pub = self.create_publisher(PlannerStatus, 'planner_status',
                                                QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.create_subscription(PointCloud2, 'map_cloud', self._on_map_cloud, latched)
        self.create_subscription(PointCloud2, 'obstacles', self._on_obstacles, qos_profile_sensor_data)
        self.create_subscription(Odometry, 'odom', self._on_odom, qos_profile_sensor_data)
        self.create_subscription(PoseStamped, 'goal_pose', self._on_goal, qos_profile_sensor_data)

        explicit = np.asarray(self.p['bounds_max']) > np.asarray(self.p['bounds_min'])
        if self.map is None and np.all(explicit):
            self.map = self._new_map(self.p['bounds_min'], self.p['bounds_max'])
        if self.p['use_goal_param']:
            self.goal = np.asarray(self.p['goal'], dtype=float)
        self.get_logger().info(
            f"{self.p['algorithm']} at {self.p['resolution']} m, d_safe {self.p['d_safe']} m; map "
            f"from map_cloud/obstacles; "
            f"line of sight: {LOS_BACKEND}")

    # --- map ---------------------------------------------------------------------------------
    def _new_map(self, lo, hi) -> ObstacleMap:
        return ObstacleMap(lo, hi, self.p['resolution'], self.p['d_safe'],
                           unknown_is_occupied=self.p['unknown_is_occupied'])

    def _cloud(self, msg: PointCloud2, topic: str) -> Optional[np.ndarray]:
        return read_cloud(msg, self.frame_id, topic, self.get_logger())

    def _ensure_map(self, extra: np.ndarray) -> bool:
        """Create the map with automatic bounds around what is known, once there is something."""
        if self.map is not None:
            return True
        pts = [self.pending_points, extra.reshape(-1, 3)]
        pts += [p[None] for p in (self.position, self.goal) if p is not None and np.all(np.isfinite(p))]
        pts = np.vstack(pts)
        if len(pts) == 0:
            return False
        lo, hi = auto_bounds(pts, self.p['bounds_margin'], self.p['ground_z'])
        self.map = self._new_map(lo, hi)
        self.map.add_points(self.pending_points)
        self.get_logger().info(f'map bounds {np.round(lo, 2).tolist()} .. {np.round(hi, 2).tolist()} '
                               f'at {self.p["resolution"]} m ({np.prod(self.map.shape)} cells)')
        return True

    def _on_map_cloud(self, msg: PointCloud2) -> None:
        pts = self._cloud(msg, 'map_cloud')
        if pts is None:
            return
        if not self._ensure_map(pts):
            return
        added = self.map.add_points(pts)
        self.get_logger().info(f'map_cloud: {len(pts)} points, {added} new occupied voxels')
        self._after_map_change(added)

    def _on_obstacles(self, msg: PointCloud2) -> None:
        pts = self._cloud(msg, 'obstacles')
        if pts is None:
            return
        if self.map is None:
            self.pending_points = np.vstack([self.pending_points, pts])
            return
        added = self.map.add_points(pts, sensor_origin=self.position, sensor_range=self.p['r_det'])
        self._after_map_change(added)

    def _after_map_change(self, added: int) -> None:
        if self.path is None or added == 0 or not self.p['replan_on_obstacles']:
            return
        if not self._remaining_path_free():
            self._status(PlannerStatus.PATH_BLOCKED, 'newly sensed obstacles block the path; replanning')
            self._plan()

    def _remaining_path_free(self) -> bool:
        path = self.path
        if self.position is not None and len(path) > 1:
            k, foot = nearest_segment(self.position, path)
            path = np.vstack([foot, path[k + 1:]])
        return self.map.path_free(path)

    # --- requests ----------------------------------------------------------------------------
    def _on_odom(self, msg: Odometry) -> None:
        p = msg.pose.pose.position
        position = np.array([p.x, p.y, p.z])
        if msg.header.frame_id != self.frame_id or not np.all(np.isfinite(position)):
            self.get_logger().error(f"odom in frame '{msg.header.frame_id}' or non-finite; ignored",
                                    throttle_duration_sec=5.0)
            return
        first = self.position is None
        self.position = position
        if first and self.goal is not None and self.path is None:
            self._plan()

    def _on_goal(self, msg: PoseStamped) -> None:
        p = msg.pose.position
        goal = np.array([p.x, p.y, p.z])
        if msg.header.frame_id != self.frame_id:
            self._status(PlannerStatus.INVALID_INPUT,
                         f"goal in frame '{msg.header.frame_id}', expected '{self.frame_id}'")
            return
        if not np.all(np.isfinite(goal)):
            self._status(PlannerStatus.INVALID_INPUT, f'goal has non-finite coordinates {goal.tolist()}')
            return
        self.goal = goal
        self.get_logger().info(f'goal {np.round(goal, 3).tolist()}')
        if self.position is None:
            self.get_logger().info('waiting for odometry to plan from')
            return
        self._plan()

    def _plan(self) -> None:
        if self.goal is None or self.position is None:
            return
        if not np.all(np.isfinite(self.goal)):
            self._status(PlannerStatus.INVALID_INPUT, 'goal has non-finite coordinates')
            return
        if not self._ensure_map(np.zeros((0, 3))):
            self._status(PlannerStatus.EMPTY_MAP, 'no map yet')
            return
        grid = self.map.inflated()
        hlt = ({'levels': self.p['levels'], 'cluster_size': self.p['cluster_size']}
               if self.p['algorithm'] == 'hlt_star' else {})
        try:
            result = plan(grid, self.position, self.goal, algorithm=self.p['algorithm'],
                          snap_radius=self.p['snap_radius'], time_limit=self.p['time_limit'], **hlt)
        except errors.PlanningError as exc:
            self._status(_result_code(exc, bool(grid.contains_points(self.position[None])[0])), str(exc))
            return
        waypoints = np.asarray(result.waypoints, dtype=float)
        if not self.map.path_free(waypoints):
            self._status(PlannerStatus.NO_PATH, 'planned path fails the exact segment check on the '
                                                'current map; not published')
            return
        self.path = waypoints
        stamp = self.get_clock().now().to_msg()
        header = Header(stamp=stamp, frame_id=self.frame_id)
        self.path_pub.publish(path_from_points(waypoints, header))
        snapped = result.start_snapped or result.goal_snapped
        text = (f'{len(waypoints)} waypoints, {result.length:.2f} m, '
                f'{1e3 * result.planning_time:.1f} ms, {result.expansions} expansions, '
                f'{result.los_checks} line-of-sight checks')
        if snapped:
            text += ' (snapped ' + ' and '.join(w for w, s in (('start', result.start_snapped),
                                                            ('goal', result.goal_snapped)) if s) + ')'
        self._status(PlannerStatus.SUCCESS_SNAPPED if snapped else PlannerStatus.SUCCESS, text,
                     result, len(waypoints))

    def _status(self, code: int, message: str, result=None, count: int = 0) -> None:
        if code in (PlannerStatus.SUCCESS, PlannerStatus.SUCCESS_SNAPPED):
            self.get_logger().info(message)
        else:
            self.get_logger().warn(message)
        msg = PlannerStatus(header=Header(stamp=self.get_clock().now().to_msg(), frame_id=self.frame_id),
                            result=code, message=message, algorithm=self.p['algorithm'])
        if result is not None:
            msg.planning_time_ms = 1e3 * float(result.planning_time)
            msg.expansions = int(result.expansions)
            msg.line_of_sight_checks = int(result.los_checks)
            msg.path_length = float(result.length)
            msg.waypoint_count = count
        self.status_pub.publish(msg)


def main(args=None) -> None:
    run_node(HltPlannerNode, args)


if __name__ == '__main__':
    main()
