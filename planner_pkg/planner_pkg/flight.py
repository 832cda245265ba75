"""One FlyTo goal from acceptance to its result, without ROS (the planner node serves the
action and feeds this state machine; msgs_pkg/action/FlyTo.action).

    WAITING --(the planner applies the goal and plans)--> PLANNING --(the controller's
    active_goal is this path's end)--> FLYING --(controller GOAL_REACHED)--> REACHED
    PATH_BLOCKED: REPLANNING, then PLANNING / FLYING again with the new path.
    Endings at any time: NO_PATH / GOAL_INVALID (the planner's result for this goal),
    FAILSAFE (the controller's status while flying it), CANCELLED (the node holds position),
    PREEMPTED (a newer goal, FlyTo or goal_pose).

Which goal an outcome belongs to: a task counts planner outcomes only once the planner has
applied its goal (``goal_applied``; goals are applied in arrival order, the task's is always the
newest), and controller statuses only when stamped after the controller took up its path.
Frame: map (ENU), metres, seconds; stamps in integer nanoseconds.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Optional

import numpy as np

from planner_pkg.outcome import Code
from core_pkg.geometry.segment_check import nearest_segment

# msgs_pkg/MpcStatus codes the task reacts to (a test checks them against the .msg)
CONTROLLER_GOAL_REACHED = 5
CONTROLLER_FAILSAFE = 7
UNKNOWN = -1.0            # estimated_time_remaining while the controller's timing is not known


class Result(enum.IntEnum):
    """The same numbers as the result constants of msgs_pkg/action/FlyTo.action."""

    REACHED = 0
    NO_PATH = 1
    GOAL_INVALID = 2
    FAILSAFE = 3
    CANCELLED = 4
    PREEMPTED = 5


class Phase(enum.IntEnum):
    """The same numbers as the feedback status constants of FlyTo.action."""

    WAITING = 0
    PLANNING = 1
    FLYING = 2
    REPLANNING = 3


_NO_PATH = (Code.NO_PATH, Code.START_INVALID, Code.EMPTY_MAP)
_INVALID = (Code.GOAL_INVALID, Code.INVALID_INPUT)


@dataclass(frozen=True)
class Ending:
    """A task's result: code, message and the distance from the vehicle to the goal [m]."""

    code: Result
    message: str
    position_error: float


@dataclass(frozen=True)
class Progress:
    """A task's feedback."""

    phase: Phase
    distance_remaining: float        # along the planned path [m]
    time_remaining: float            # [s], UNKNOWN without the controller's timing


class FlightTask:
    """The state of one FlyTo goal (module docstring)."""

    def __init__(self, goal: np.ndarray, algorithm: Optional[str] = None) -> None:
        self.goal = np.asarray(goal, dtype=float).reshape(3)
        self.algorithm = algorithm or None       # None: the planner's parameter
        self.phase = Phase.WAITING
        self.applied = False
        self.path: Optional[np.ndarray] = None   # the planner's path for this goal (n, 3)
        self.taken_up_ns: Optional[int] = None   # stamp of the controller's active_goal for it
        self.cancel_requested = False
        self.ending: Optional[Ending] = None

    @property
    def done(self) -> bool:
        return self.ending is not None

    def goal_applied(self, goal: np.ndarray) -> bool:
        """The planner applied `goal`: True if it is this task's (from now on its outcomes
        count)."""
        if not self.applied and np.array_equal(np.asarray(goal, dtype=float), self.goal):
            self.applied = True
        return self.applied

    def on_outcome(self, code: Code, message: str, waypoints: Optional[np.ndarray],
                   position: Optional[np.ndarray]) -> Optional[Ending]:
        """A planner outcome (after the goal was applied); an Ending when it ends the task."""
        if not self.applied or self.done:
            return None
        if code in (Code.SUCCESS, Code.SUCCESS_SNAPPED) and waypoints is not None:
            self.path = np.asarray(waypoints, dtype=float)
            self.taken_up_ns = None
            self.phase = Phase.PLANNING
        elif code == Code.PATH_BLOCKED:
            self.phase = Phase.REPLANNING
        elif code == Code.WAITING_FOR_MAP:
            self.phase = Phase.WAITING
        elif code in _NO_PATH:
            return self.end(Result.NO_PATH, message, position)
        elif code in _INVALID:
            return self.end(Result.GOAL_INVALID, message, position)
        return None

    def on_active_goal(self, end: np.ndarray, stamp_ns: int) -> None:
        """The controller took up a path ending at `end` (its active_goal)."""
        if self.path is not None and not self.done and np.allclose(end, self.path[-1],
                                                                   rtol=0.0, atol=1e-6):
            self.taken_up_ns = stamp_ns
            self.phase = Phase.FLYING

    def on_controller(self, status: int, message: str, stamp_ns: int,
                      position: Optional[np.ndarray]) -> Optional[Ending]:
        """A controller status (MpcStatus); an Ending when it ends the task."""
        if self.done or self.taken_up_ns is None or stamp_ns <= self.taken_up_ns:
            return None
        if status == CONTROLLER_GOAL_REACHED:
            return self.end(Result.REACHED, 'goal reached', position)
        if status == CONTROLLER_FAILSAFE:
            return self.end(Result.FAILSAFE, f'controller failsafe: {message}', position)
        return None

    def end(self, code: Result, message: str, position: Optional[np.ndarray]) -> Ending:
        error = (float(np.linalg.norm(np.asarray(position) - self.goal))
                 if position is not None else float('nan'))
        self.ending = Ending(code, message, error)
        return self.ending

    def progress(self, position: Optional[np.ndarray],
                 trajectory: Optional[tuple[np.ndarray, np.ndarray]] = None) -> Progress:
        """Feedback for the vehicle at `position`. `trajectory` = (times (n,) s, positions
        (n, 3) m) of the controller's timed reference (reference_trajectory); it gives the time
        remaining when it ends at this task's path end."""
        if self.path is None or position is None:
            rest = float(np.linalg.norm(self.goal - position)) if position is not None else 0.0
            return Progress(self.phase, rest, UNKNOWN)
        path = self.path
        if len(path) > 1:
            k, foot = nearest_segment(position, path)
            rest = float(np.linalg.norm(path[k + 1] - foot)
                         + np.sum(np.linalg.norm(np.diff(path[k + 1:], axis=0), axis=1)))
        else:
            rest = float(np.linalg.norm(path[0] - position))
        eta = UNKNOWN
        if trajectory is not None and self.phase == Phase.FLYING:
            times, points = trajectory
            if len(points) and np.allclose(points[-1], path[-1], rtol=0.0, atol=1e-3):
                nearest = int(np.argmin(np.linalg.norm(points - position, axis=1)))
                eta = float(times[-1] - times[nearest])
        return Progress(self.phase, rest, eta)
