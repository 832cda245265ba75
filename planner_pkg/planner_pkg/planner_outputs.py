"""What ``hlt_planner`` publishes, built from the Replanner's ``Outcome``s (node side: ROS
messages, no policy): ``planner_status`` (results, MAP_UPDATED, lockstep step acks),
``planned_path``, ``~/markers/paths`` and the ``compute_path_to_pose`` response. It keeps the
counts an acknowledgement names (``path_count``, ``path_stamp``) and the last result (for the
acks and the diagnostics). Frame: map (ENU), every stamp simulated time in lockstep.
"""
from __future__ import annotations

from typing import Callable, Optional

import numpy as np
from builtin_interfaces.msg import Time
from msgs_pkg.msg import PlannerStatus
from nav_msgs.msg import Path
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray

from core_pkg import marker_geometry
from core_pkg.ros_io import markers
from core_pkg.ros_io.path_msg import path_from_points
from planner_pkg.outcome import Code, Outcome
from planner_pkg.planner_params import PlannerParameters

INFLATED_MARKER_VOXEL = 0.5     # m: the inflated map in ~/markers/paths, thinned to this voxel


def path_markers(header: Header, outcome: Outcome) -> MarkerArray:
    """The planned path (line) and its waypoints (spheres); the inflated map it was checked on
    (its skin, thinned) when the outcome carries it."""
    pts = np.asarray(outcome.waypoints, dtype=float)
    out = [markers.line_strip(header, 'planned_path', pts, 0.08, marker_geometry.PLANNED),
           markers.sphere_list(header, 'waypoints', pts, 0.3, marker_geometry.PLANNED)]
    grid = outcome.grid
    if grid is not None:
        centres, voxel = marker_geometry.grid_skin(grid.occupied, grid.origin,
                                                   grid.resolution, INFLATED_MARKER_VOXEL)
        out.append(markers.cube_list(header, 'inflated_map', centres, voxel,
                                     marker_geometry.INFLATED))
    return markers.marker_array(out)


class PlannerOutputs:
    """The planner's publishers. ``status_pub`` and the markers exist in every lifecycle state
    (the last statuses stay readable: transient local); ``configure`` makes the owned
    planned_path publisher and starts the counts again."""

    def __init__(self, node, frame_id: str, params: Callable[[], PlannerParameters],
                 heard: Callable[[str, Time], None]) -> None:
        self.node, self.frame_id, self._params, self._heard = node, frame_id, params, heard
        self.log = node.get_logger()
        self.status_pub = node.create_publisher(PlannerStatus, 'planner_status', QoSProfile(
            depth=10, reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.markers_pub = node.create_publisher(MarkerArray, '~/markers/paths',
                                                 markers.LATCHED)
        self.path_pub = None
        self.path_count = 0
        self.path_stamp = Time()                 # of the newest planned_path
        self.last_code: Optional[Code] = None
        self.last_message = 'no goal yet'

    def configure(self, latched: QoSProfile) -> None:
        self.path_pub = self.node.owned_publisher(Path, 'planned_path', latched)
        self.path_count, self.path_stamp, self.last_code = 0, Time(), None

    def header(self, stamp: Optional[int]) -> Header:
        """A map header stamped `stamp` [ns], or now (the node clock) when None."""
        if stamp is None:
            return Header(stamp=self.node.get_clock().now().to_msg(), frame_id=self.frame_id)
        header = Header(frame_id=self.frame_id)
        header.stamp.sec, header.stamp.nanosec = divmod(stamp, 1_000_000_000)
        return header

    def ack(self, stamp: int) -> None:
        """The step acknowledgement: every input up to `stamp` is handled, its path published
        and named (path_stamp: a restarted controller holding the latched path knows it is it)."""
        code = Code.NO_GOAL if self.last_code is None else self.last_code
        ack = PlannerStatus(header=self.header(stamp), step_ack=True,
                            algorithm=self._params().algorithm,
                            path_count=self.path_count, result=int(code),
                            message='step processed', path_stamp=self.path_stamp)
        self.status_pub.publish(ack)
        self._heard('planner_status', ack.header.stamp)

    def path(self, outcome: Outcome, stamp: Optional[int]) -> None:
        """planned_path and its markers, when the outcome carries a path; waits up to
        ack_timeout [s] (> 0) for every reliable subscriber to acknowledge it."""
        ack_timeout = self._params().ack_timeout
        if outcome.waypoints is None:
            return
        header = self.header(stamp)
        self.path_pub.publish(path_from_points(outcome.waypoints, header))
        self.path_count += 1
        self.path_stamp = header.stamp
        self._heard('planned_path', header.stamp)
        self.markers_pub.publish(path_markers(self.header(stamp), outcome))
        if ack_timeout > 0 and not self.path_pub.wait_for_all_acked(
                Duration(nanoseconds=int(ack_timeout * 1e9))):
            self.log.warn(f'planned_path not acknowledged by every reliable subscriber within '
                          f'{ack_timeout} s')

    def map_status(self, text: str) -> None:
        """MAP_UPDATED: a map was taken in (not a result: last_code stays)."""
        self.log.info(text)
        self.status_pub.publish(PlannerStatus(
            header=self.header(None), result=int(Code.MAP_UPDATED), message=text,
            algorithm=self._params().algorithm, path_count=self.path_count))

    def status(self, outcome: Outcome, stamp: Optional[int] = None) -> None:
        """A result: logged, the last result, and planner_status with the plan's numbers."""
        if outcome.ok:                 # (one severity per call site: rclpy's loggers)
            self.log.info(outcome.message)
        else:
            self.log.warn(outcome.message)
        self.last_code, self.last_message = outcome.code, outcome.message
        msg = PlannerStatus(header=self.header(stamp), result=int(outcome.code),
                            message=outcome.message, algorithm=self._params().algorithm,
                            path_count=self.path_count, step_ack=False)
        r = outcome.result
        if r is not None:
            msg.planning_time_ms = 1e3 * float(r.planning_time)
            msg.expansions = int(r.expansions)
            msg.line_of_sight_checks = int(r.los_checks)
            msg.path_length = float(r.length)
            msg.waypoint_count = len(outcome.waypoints)
        self.status_pub.publish(msg)
        self._heard('planner_status', msg.header.stamp)

    def path_response(self, response, outcome: Outcome):
        """compute_path_to_pose's response: the code, its message and the path (if any)."""
        response.result, response.message = int(outcome.code), outcome.message
        response.path = Path(header=self.header(None))
        if outcome.waypoints is not None:
            response.path = path_from_points(outcome.waypoints, self.header(None))
            response.path_length = float(outcome.result.length)
            response.planning_time_ms = 1e3 * float(outcome.result.planning_time)
        return response
