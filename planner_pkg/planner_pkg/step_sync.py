"""Lockstep ordering of the planner's inputs (the lockstep protocol of the top README), no ROS.

The simulator's step k is announced by ``sim_status`` k (stamp t_k, published last), which
names the newest obstacle cloud so far (``obstacles_stamp``). Messages of different topics may
arrive in any order; ``StepSync`` hands out step k only when ``sim_status`` k, ``odom`` k and
every cloud up to ``obstacles_stamp`` have arrived, strictly in stamp order, with the goals
whose stamp is <= t_k (a zero stamp: the next step). A step with ``obstacles_count`` 0 (passed
as None) waits for no cloud; a cloud of step 0 is stamped 0 and waited for like any other.
Likewise a step waits for the ``map_cloud`` its ``sim_status`` names (``map_stamp``, when
``map_count`` > 0) to be handled (ingested or refused): the latched map is an input of the
steps, not of the moment it happens to arrive.
A step that lacks its odometry or cloud
while a later step is complete is skipped (each topic arrives in order, so they never will).
Stamps are integer nanoseconds of simulated time.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterator, Optional

import numpy as np


@dataclass
class Step:
    """Everything the planner handles at one simulated step, in this order."""

    stamp: int                                       # t_k [ns]
    position: np.ndarray                             # odom k, (3,) m map
    clouds: list = field(default_factory=list)       # [(stamp, points (N, 3), sensor origin)]
    goals: list = field(default_factory=list)        # [(stamp, goal (3,))], oldest first
    skipped: list = field(default_factory=list)      # stamps of incomplete steps given up


class StepSync:
    """Buffers inputs by stamp and releases complete steps in simulated-time order."""

    def __init__(self, history: int = 400) -> None:
        self._history = history
        self._odom: dict[int, np.ndarray] = {}
        self._clouds: dict[int, np.ndarray] = {}
        self._steps: dict[int, tuple] = {}   # sim_status stamp -> (obstacles_stamp, map_stamp)
        self._goals: list[tuple[int, int, np.ndarray]] = []   # (stamp, arrival, goal)
        self._arrivals = 0
        self.done = -1                               # stamp of the last step released
        self.applied_cloud = -1                      # newest cloud stamp released
        self.map_handled = -1                        # newest map_cloud stamp handled

    def odom(self, stamp: int, position: np.ndarray) -> None:
        self._odom[stamp] = np.asarray(position, dtype=float)
        self._trim(self._odom)

    def cloud(self, stamp: int, points: np.ndarray) -> None:
        if stamp > self.applied_cloud:
            self._clouds[stamp] = points
            self._trim(self._clouds)

    def status(self, stamp: int, obstacles_stamp: Optional[int],
               map_stamp: Optional[int] = None) -> None:
        """A sim_status (obstacles_stamp / map_stamp None: no cloud / map published yet); a
        re-announced step (paused simulator) is ignored."""
        if stamp > self.done:
            self._steps.setdefault(stamp, (obstacles_stamp, map_stamp))

    def map(self, stamp: int) -> None:
        """A map_cloud stamped `stamp` is handled (in the map, or refused)."""
        self.map_handled = max(self.map_handled, stamp)

    def goal(self, stamp: int, goal: np.ndarray) -> None:
        self._arrivals += 1
        self._goals.append((stamp, self._arrivals, np.asarray(goal, dtype=float)))

    def ready(self) -> Iterator[Step]:
        """The complete steps, oldest first (module docstring)."""
        skipped = []
        while self._steps:
            order = sorted(self._steps)
            head = order[0]
            if not self._complete(head):
                if any(self._complete(s) for s in order[1:]):
                    del self._steps[head]
                    skipped.append(head)
                    continue
                return
            yield self._release(head, self._steps.pop(head)[0], skipped)
            skipped = []

    def _complete(self, stamp: int) -> bool:
        cloud, map_stamp = self._steps[stamp]
        return (stamp in self._odom and (map_stamp is None or map_stamp <= self.map_handled)
                and (cloud is None or cloud <= self.applied_cloud or cloud in self._clouds))

    def _release(self, stamp: int, cloud_stamp: Optional[int], skipped: list) -> Step:
        position = self._odom[stamp]
        step = Step(stamp, position, skipped=skipped)
        newest = -1 if cloud_stamp is None else cloud_stamp
        for t in sorted(c for c in self._clouds if c <= newest):
            origin: Optional[np.ndarray] = self._odom.get(t, position)
            step.clouds.append((t, self._clouds.pop(t), origin))
            self.applied_cloud = max(self.applied_cloud, t)
        due = sorted((g for g in self._goals if g[0] <= stamp), key=lambda g: (g[0], g[1]))
        self._goals = [g for g in self._goals if g[0] > stamp]
        step.goals = [(t, goal) for t, _n, goal in due]
        self.done = stamp
        for t in [t for t in self._odom if t < stamp]:
            del self._odom[t]
        return step

    def _trim(self, buffer: dict) -> None:
        while len(buffer) > self._history:
            del buffer[min(buffer)]
