"""Where the NMPC's obstacles clouds are sensed from (no rclpy): without map_update rays (no
log-odds map) nowhere (points); with rays in real time from where the vehicle is now; with rays
in lockstep from the sensor origin that the sim_status naming the cloud gives
(``SimStatus.sensor_origin``, m, map), whichever of the two arrives first. Stamps in ns."""
from __future__ import annotations

from typing import Optional

import numpy as np


class CloudOrigins:
    """Hands clouds to the obstacle memory (``tracking.ObstacleMemory``) with their origin;
    the newest cloud waiting for its origin and the newest origin named."""

    def __init__(self, memory, lockstep: bool) -> None:
        self.memory, self.lockstep = memory, lockstep
        self.pending: Optional[tuple] = None              # (stamp, points)
        self.named: Optional[tuple] = None                # (stamp, sensor origin)

    def cloud(self, stamp: int, points: np.ndarray, position: Optional[np.ndarray]) -> None:
        """A cloud stamped `stamp`; `position`: the vehicle's now [m, map] (None: unknown)."""
        if self.memory.map is None:
            self.memory.add_sensed(points)
        elif not self.lockstep:                 # rays from where the vehicle is now
            self.memory.add_sensed(points, position)
        else:                                   # rays from the origin sim_status names
            self.pending = (stamp, points)
            self._take()

    def origin(self, stamp: int, origin) -> None:
        self.named = (stamp, np.asarray(origin, dtype=float))
        self._take()

    def _take(self) -> None:
        if self.pending is not None and self.named is not None \
                and self.pending[0] == self.named[0]:
            self.memory.add_sensed(self.pending[1], self.named[1])
            self.pending = None
