"""The one goal validator of the planner's inputs (goal_pose, active_goal, fly_to,
compute_path_to_pose): a pose in the planner's frame with finite coordinates, and a known
algorithm name. Duck-typed on geometry_msgs/PoseStamped (no rclpy)."""
from __future__ import annotations

from typing import Optional

import numpy as np

from planner_pkg.planner import ALGORITHMS
from planner_pkg.replanner import Code, Outcome


def goal_point(pose, frame_id: str, what: str) -> tuple[Optional[np.ndarray], Optional[Outcome]]:
    """(the point [m], None), or (None, why it is refused): a PoseStamped `what` in another
    frame than `frame_id`, or with non-finite coordinates, is INVALID_INPUT."""
    p = pose.pose.position
    point = np.array([p.x, p.y, p.z], dtype=float)
    if pose.header.frame_id != frame_id:
        return None, Outcome(Code.INVALID_INPUT, f"{what} in frame '{pose.header.frame_id}', "
                                                 f"expected '{frame_id}'")
    if not np.all(np.isfinite(point)):
        return None, Outcome(Code.INVALID_INPUT,
                             f'{what} has non-finite coordinates {point.tolist()}')
    return point, None


def algorithm_refusal(name: str, what: str) -> Optional[Outcome]:
    """INVALID_INPUT when `name` is given and is not one of ALGORITHMS ('' = the parameter's)."""
    if name and name not in ALGORITHMS:
        return Outcome(Code.INVALID_INPUT, f"{what} '{name}' is not one of "
                                           f"{', '.join(ALGORITHMS)}")
    return None
