"""The one goal validator of the planner's inputs (goal_pose, active_goal, fly_to,
compute_path_to_pose, the goal parameter and the Replanner's own checks): a pose in the
planner's frame with finite coordinates within max_extent of the map origin, and a known
algorithm name. Duck-typed on geometry_msgs/PoseStamped and the ComputePathToPose request (no
rclpy). Frame: map (ENU), metres."""
from __future__ import annotations

from typing import Optional

import numpy as np

from planner_pkg.outcome import Code, Outcome
from planner_pkg.planner import ALGORITHMS


def finite_point(p) -> Optional[np.ndarray]:
    """`p` as a finite 3-vector [m], or None."""
    a = np.asarray(p, dtype=float).reshape(-1)
    return a if a.shape == (3,) and np.all(np.isfinite(a)) else None


def point_refusal(p, max_extent: float, what: str = 'goal',
                  far: Code = Code.GOAL_INVALID) -> Optional[Outcome]:
    """Why the point `what` [m, map] is refused (None: it is not): INVALID_INPUT unless a
    finite 3-vector, `far` when a coordinate is beyond `max_extent` [m]."""
    a = np.asarray(p, dtype=float).reshape(-1)
    if finite_point(a) is None:
        return Outcome(Code.INVALID_INPUT, f'{what} has non-finite coordinates {a.tolist()}')
    if np.any(np.abs(a) > max_extent):
        return Outcome(far, f'{what} {a.tolist()} is farther than max_extent {max_extent} m '
                            'from the map origin')
    return None


def goal_point(pose, frame_id: str, what: str) -> tuple[Optional[np.ndarray], Optional[Outcome]]:
    """(the point [m], None), or (None, why it is refused): a PoseStamped `what` in another
    frame than `frame_id`, or with non-finite coordinates, is INVALID_INPUT."""
    p = pose.pose.position
    point = np.array([p.x, p.y, p.z], dtype=float)
    if pose.header.frame_id != frame_id:
        return None, Outcome(Code.INVALID_INPUT, f"{what} in frame '{pose.header.frame_id}', "
                                                 f"expected '{frame_id}'")
    if finite_point(point) is None:
        return None, Outcome(Code.INVALID_INPUT,
                             f'{what} has non-finite coordinates {point.tolist()}')
    return point, None


def algorithm_refusal(name: str, what: str) -> Optional[Outcome]:
    """INVALID_INPUT when `name` is given and is not one of ALGORITHMS ('' = the parameter's)."""
    if name and name not in ALGORITHMS:
        return Outcome(Code.INVALID_INPUT, f"{what} '{name}' is not one of "
                                           f"{', '.join(ALGORITHMS)}")
    return None


def path_request(request, frame_id: str, position: Optional[np.ndarray]
                 ) -> tuple[Optional[np.ndarray], Optional[np.ndarray], Optional[Outcome]]:
    """(start, goal, None) of a compute_path_to_pose request (the start: the request's with
    use_start, else `position`), or (None, None, why it is refused)."""
    goal, refused = goal_point(request.goal, frame_id, 'goal')
    start = position
    if refused is None and request.use_start:
        start, refused = goal_point(request.start, frame_id, 'start')
    if refused is None:
        refused = algorithm_refusal(request.planner_id, 'planner_id')
    if refused is None and start is None:
        refused = Outcome(Code.START_INVALID, 'no odometry yet (set use_start)')
    return (None, None, refused) if refused is not None else (start, goal, None)


class GoalIntake:
    """Which goal the planner takes: its own (goal_pose, fly_to, and the goal parameter, once,
    at the first activation with use_goal_param) and, while it has had none of its own since
    configure, the controller's active_goal (a restarted planner takes up the flight), once it
    is active."""

    def __init__(self, frame_id: str) -> None:
        self.frame_id = frame_id
        self.own = False                 # a goal of its own since configure
        self.param_taken = False         # the goal parameter was taken (once per process)
        self.controller = None           # the newest active_goal (a PoseStamped)

    def configure(self) -> None:
        self.own, self.controller = False, None

    def parameter_goal(self, params) -> Optional[np.ndarray]:
        """The goal parameter [m, map] when it is to be taken now (an activation), else None."""
        if not params.use_goal_param or self.param_taken:
            return None
        self.param_taken = self.own = True
        return np.asarray(params.goal, dtype=float)

    def take(self, pose, what: str) -> tuple[Optional[np.ndarray], Optional[Outcome]]:
        """``goal_point`` of a pose; a valid one is the planner's own goal from now on."""
        goal, refused = goal_point(pose, self.frame_id, what)
        self.own = self.own or goal is not None
        return goal, refused

    def adoptable(self, active: bool):
        """The controller's active_goal to adopt now, or None."""
        return None if self.own or not active else self.controller
