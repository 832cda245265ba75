"""Typed planning errors.

A caller (the ROS node) can catch ``PlanningError`` for "no plan this cycle" and the
subclasses to report *why* (bad request vs. blocked start vs. genuinely no path).
"""


class PlanningError(Exception):
    """Base class of every error raised by the planner."""


class InvalidInputError(PlanningError, ValueError):
    """A request is malformed: NaN/inf coordinates, wrong shape, bad parameter."""


class EmptyMapError(PlanningError):
    """The grid has no cells (a zero-sized axis), so nothing can be planned on it."""


class OutOfBoundsError(PlanningError):
    """Start or goal (metres, map frame) lies outside the grid's bounding box."""


class StartOccupiedError(PlanningError):
    """The start cell is blocked on the (inflated) grid and was not snapped."""


class GoalOccupiedError(PlanningError):
    """The goal cell is blocked on the (inflated) grid and was not snapped."""


class NoPathError(PlanningError):
    """Start and goal are free but not connected by any collision-free path."""


class PlanningTimeoutError(PlanningError):
    """The search did not finish within the requested time limit."""
