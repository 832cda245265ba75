"""The planner's side of the lockstep protocol (docs/lockstep.md), without ROS: its inputs go
into ``core_pkg.lockstep.PlannerSync`` and every step whose inputs are all there is processed
(``process(step)``: the node applies it, plans and acknowledges it), in simulated-time order,
but none while a map_cloud that arrived before it is still being ingested (``busy()``). A
re-announced step is acknowledged again (``ack(stamp)``); what would hold the steps is said.
No step is acknowledged before the planner's first activation (``activate``): a configured
planner has no goal yet, so it would acknowledge a step without a path and, planning as part of
it at activation, again with one; whether a controller or a bag saw the first would depend on
timing (docs/lockstep.md). Stamps in ns of simulated time."""
from __future__ import annotations

from typing import Callable

import numpy as np

from core_pkg.lockstep import Announcement, PlannerSync, Step

GOAL_AHEAD_WARNING = 10.0     # s: a goal stamped this far ahead of the simulation is warned of


class PlannerSteps:
    """One planner's steps; ``warn(text)`` and ``warn_throttled(text)`` log."""

    def __init__(self, process: Callable[[Step], None], ack: Callable[[int], None],
                 busy: Callable[[], bool], warn: Callable[[str], None],
                 warn_throttled: Callable[[str], None]) -> None:
        self.sync = PlannerSync()
        self._process, self._ack, self._busy = process, ack, busy
        self._warn, self._warn_throttled = warn, warn_throttled
        self.acknowledging = False            # from the first activation on

    def activate(self) -> bool:
        """The planner is active: steps are acknowledged from now on. True at the first
        activation after steps were processed (the last one is to be acknowledged now)."""
        first, self.acknowledging = not self.acknowledging, True
        return first and self.sync.done >= 0

    def ack(self, stamp: int) -> None:
        """Acknowledge the step `stamp` (once the planner has been active)."""
        if self.acknowledging:
            self._ack(stamp)

    @property
    def done(self) -> int:
        """The stamp of the step processed last (-1: none yet)."""
        return self.sync.done

    def announced(self, step: Announcement) -> None:
        """A sim_status: its step is processed once complete, a re-announced one acked again."""
        if not self.sync.status(step):
            if step.stamp == self.sync.done:
                self.ack(self.sync.done)       # (recorders and a restarted controller)
            return
        self.advance()
        if self.sync.waits_for_map(step):
            # a remapped or lost map_cloud would hold every step: say so (the NMPC goes on
            # without our acknowledgements after its sync_timeout)
            self._warn_throttled(f'lockstep: steps wait for the map_cloud stamped {step.map} ns '
                                 'that sim_status names; none handled yet')

    def goal(self, stamp: int, goal: np.ndarray) -> None:
        """A goal, applied at the first step stamped at or after `stamp` (0: the next one)."""
        ahead = (stamp - self.sync.done) * 1e-9
        if self.sync.done >= 0 and ahead > GOAL_AHEAD_WARNING:
            self._warn(f'goal stamped {ahead:.0f} s ahead of the simulation: applied when the '
                       'simulation gets there (stamp goals with the sim clock, or zero for "now")')
        self.sync.goal(stamp, goal)
        self.advance()

    def advance(self) -> None:
        """Process every step whose inputs are all there, in simulated-time order."""
        if self._busy():
            return                      # a map_cloud is being ingested: its steps wait for it
        for step in self.sync.ready():
            for stamp in step.skipped:
                self._warn(f'lockstep: step at {stamp} ns lacks its odometry or cloud while a '
                           'later one is complete; skipped')
            self._process(step)
