"""What the planner reports (no rclpy): a result ``Code`` (the numbers of
msgs_pkg/msg/PlannerStatus.msg), an ``Outcome`` (code, message, and the path when there is one
to send), and the code of a planning error."""
from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Optional

import numpy as np

from core_pkg.geometry import errors
from core_pkg.geometry.grid import OccupancyGrid
from planner_pkg.planner import PlanResult


class Code(enum.IntEnum):
    """Result codes; the same numbers as the constants of msgs_pkg/msg/PlannerStatus.msg."""

    SUCCESS = 0
    SUCCESS_SNAPPED = 1
    NO_PATH = 2
    START_INVALID = 3
    GOAL_INVALID = 4
    INVALID_INPUT = 5
    EMPTY_MAP = 6
    PATH_BLOCKED = 7
    WAITING_FOR_MAP = 8
    NO_GOAL = 9
    MAP_UPDATED = 10


@dataclass(frozen=True)
class Outcome:
    """One report of the planner: a code, its message and, for a new path, the path."""

    code: Code
    message: str
    waypoints: Optional[np.ndarray] = None       # (N, 3) m, map; set iff a path is to be sent
    result: Optional[PlanResult] = None          # the planner's statistics of that path
    grid: Optional[OccupancyGrid] = None         # the inflated grid the path was checked on

    @property
    def ok(self) -> bool:
        return self.code in (Code.SUCCESS, Code.SUCCESS_SNAPPED)


def error_code(exc: errors.PlanningError, start_in_bounds: bool) -> Code:
    """The result code of a planning error (out of bounds: the end that is outside)."""
    if isinstance(exc, (errors.NoPathError, errors.PlanningTimeoutError)):
        return Code.NO_PATH
    if isinstance(exc, errors.StartOccupiedError):
        return Code.START_INVALID
    if isinstance(exc, errors.GoalOccupiedError):
        return Code.GOAL_INVALID
    if isinstance(exc, errors.EmptyMapError):
        return Code.EMPTY_MAP
    if isinstance(exc, errors.OutOfBoundsError):
        return Code.GOAL_INVALID if start_in_bounds else Code.START_INVALID
    return Code.INVALID_INPUT
