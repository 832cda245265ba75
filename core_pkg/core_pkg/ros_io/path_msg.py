"""nav_msgs/Path from waypoints, shared by the planner's `planned_path` and the NMPC's
`reference_path` / `predicted_path` (poses have identity orientation: positions only)."""
from __future__ import annotations

from typing import Iterable

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from std_msgs.msg import Header


def path_from_points(points: Iterable, header: Header) -> Path:
    """Path whose poses are `points` ((N, 3) m, in header.frame_id) in order, each stamped
    with `header`."""
    msg = Path(header=header)
    for p in points:
        pose = PoseStamped(header=header)
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = (float(v) for v in p)
        pose.pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg
