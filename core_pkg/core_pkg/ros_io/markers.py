"""visualization_msgs/MarkerArray builders for the marker topics of interface D (frame map):
line strips for paths, point / cube lists for clouds and maps. Colours and thinning:
``marker_geometry``."""
from __future__ import annotations

from typing import Iterable

import numpy as np
from geometry_msgs.msg import Point
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

# per-step markers: reliable, volatile; markers published once (map, path): latched
QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def _marker(header: Header, ns: str, kind: int, points: np.ndarray, scale: float,
            color: tuple, marker_id: int = 0) -> Marker:
    m = Marker(header=header, ns=ns, id=marker_id, type=kind, action=Marker.ADD)
    m.pose.orientation.w = 1.0
    m.scale.x = m.scale.y = m.scale.z = float(scale)
    m.color = ColorRGBA(r=float(color[0]), g=float(color[1]), b=float(color[2]),
                        a=float(color[3]))
    m.points = [Point(x=x, y=y, z=z) for x, y, z in np.asarray(points, dtype=float).tolist()]
    return m


def line_strip(header: Header, ns: str, points: np.ndarray, width: float, color: tuple,
               marker_id: int = 0) -> Marker:
    """A path through `points` (N, 3) [m]; scale.x = line width [m]."""
    return _marker(header, ns, Marker.LINE_STRIP, points, width, color, marker_id)


def sphere_list(header: Header, ns: str, points: np.ndarray, diameter: float, color: tuple,
                marker_id: int = 0) -> Marker:
    return _marker(header, ns, Marker.SPHERE_LIST, points, diameter, color, marker_id)


def cube_list(header: Header, ns: str, centres: np.ndarray, edge: float, color: tuple,
              marker_id: int = 0) -> Marker:
    """Voxels of edge `edge` [m] at `centres` (N, 3)."""
    return _marker(header, ns, Marker.CUBE_LIST, centres, edge, color, marker_id)


def points(header: Header, ns: str, pts: np.ndarray, size: float, color: tuple,
           marker_id: int = 0) -> Marker:
    """Square points of `size` [m]."""
    return _marker(header, ns, Marker.POINTS, pts, size, color, marker_id)


def marker_array(markers: Iterable[Marker]) -> MarkerArray:
    return MarkerArray(markers=list(markers))
