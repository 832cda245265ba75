"""When and from where the NMPC's obstacles clouds enter its obstacle memory (no rclpy).

Real time: at once; with map_update rays from where the vehicle is now. Lockstep: once the
sim_status naming the cloud is in and the map_cloud it names has been handled, whichever of the
three arrives last, so the memory is built map first, then clouds, in every arrival order (its
thinning keeps the first point per voxel: a cloud taken before the map would change which
points the OCP sees); with rays from the sensor origin that sim_status gives
(``SimStatus.sensor_origin``, m, map). Stamps in ns."""
from __future__ import annotations

from typing import Optional

import numpy as np


class CloudOrigins:
    """Hands clouds to the obstacle memory (``tracking.ObstacleMemory``) with their origin;
    lockstep: the newest cloud waiting, the newest step naming a cloud, the newest map handled."""

    def __init__(self, memory, lockstep: bool) -> None:
        self.memory, self.lockstep = memory, lockstep
        self.pending: Optional[tuple] = None              # (stamp, points)
        self.named: Optional[tuple] = None                # (stamp, sensor origin, map stamp)
        self.map = -1                                     # newest map_cloud stamp handled

    def cloud(self, stamp: int, points: np.ndarray, position: Optional[np.ndarray]) -> None:
        """A cloud stamped `stamp`; `position`: the vehicle's now [m, map] (None: unknown)."""
        if self.lockstep:
            self.pending = (stamp, points)
            self._take()
        elif self.memory.map is None:
            self.memory.add_sensed(points)
        else:                                   # rays from where the vehicle is now
            self.memory.add_sensed(points, position)

    def origin(self, stamp: int, origin, map_stamp: Optional[int] = None) -> None:
        """A sim_status naming cloud `stamp`, sensed from `origin` (None: not given), and the
        map_cloud `map_stamp` (None: none)."""
        self.named = (stamp, None if origin is None else np.asarray(origin, dtype=float),
                      map_stamp)
        self._take()

    def map_handled(self, stamp: int) -> None:
        """A map_cloud stamped `stamp` is in the memory (or refused)."""
        self.map = max(self.map, stamp)
        self._take()

    def _take(self) -> None:
        if self.pending is None or self.named is None or self.pending[0] != self.named[0]:
            return
        if self.named[2] is not None and self.map < self.named[2]:
            return
        origin = self.named[1] if self.memory.map is not None else None
        self.memory.add_sensed(self.pending[1], origin)
        self.pending = None
