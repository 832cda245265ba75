"""World events: an obstacle that moves (teleports) at a simulated time, e.g. a box that leaves
the planned path mid-flight, so that a map has to clear what it no longer sees.

An event is the parameter's 5 numbers ``time [s], obstacle index, dx, dy, dz [m, map ENU]``: at
the first step whose simulated time is >= time, obstacle ``index`` (its place in the world file's
``obstacles`` list, then the generated columns) is translated by (dx, dy, dz). Boxes, spheres and
cylinders can move; a voxel map cannot. Pure numpy (no rclpy).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from sim_pkg.sim.worlds.primitives import Box, Cylinder, Sphere

EVENT_SIZE = 5          # time, obstacle index, dx, dy, dz
STEP_TOLERANCE = 1e-9   # [s] an event at t_k exactly is due at step k despite rounding


@dataclass(frozen=True)
class WorldEvent:
    time: float                           # [s] simulated
    obstacle: int                         # index into World.obstacles
    offset: tuple[float, float, float]    # [m] translation in map (ENU)


def world_event_errors(values: tuple) -> list[str]:
    """Why ``world_events`` (a flat list, 5 numbers per event) is not a list of events."""
    if len(values) % EVENT_SIZE:
        return [f'world_events must hold {EVENT_SIZE} numbers per event (time, obstacle index, '
                f'dx, dy, dz), got {len(values)}']
    out = []
    for n in range(0, len(values), EVENT_SIZE):
        t, k = values[n], values[n + 1]
        if not (math.isfinite(t) and t >= 0.0):
            out.append(f'world_events[{n}]: time must be >= 0, got {t}')
        if not (float(k).is_integer() and k >= 0):
            out.append(f'world_events[{n + 1}]: obstacle index must be an integer >= 0, got {k}')
    return out


def parse_world_events(values: tuple, world) -> tuple[WorldEvent, ...]:
    """The events of a ``world_events`` parameter, in time order (stable); ValueError naming
    the event when it is malformed or names an obstacle that cannot move."""
    problems = world_event_errors(tuple(values))
    if problems:
        raise ValueError('; '.join(problems))
    events = []
    for n in range(0, len(values), EVENT_SIZE):
        t, k, *offset = values[n:n + EVENT_SIZE]
        k = int(k)
        if k >= len(world.obstacles):
            raise ValueError(f"world_events[{n + 1}]: obstacle {k} does not exist (world "
                             f"'{world.name}' has {len(world.obstacles)})")
        if not isinstance(world.obstacles[k], (Box, Sphere, Cylinder)):
            raise ValueError(f'world_events[{n + 1}]: obstacle {k} is a '
                             f'{type(world.obstacles[k]).__name__}, which cannot move')
        events.append(WorldEvent(float(t), k, tuple(float(v) for v in offset)))
    return tuple(sorted(events, key=lambda e: e.time))


def moved(obstacle, offset) -> Box | Sphere | Cylinder:
    """A copy of a primitive translated by ``offset`` [m, map]."""
    dx, dy, dz = offset
    if isinstance(obstacle, Cylinder):
        return replace(obstacle, center=np.add(obstacle.center, (dx, dy)),
                       z_min=obstacle.z_min + dz, z_max=obstacle.z_max + dz)
    return replace(obstacle, center=np.add(obstacle.center, offset))


class WorldEvents:
    """The pending events of one world; ``apply_due`` moves the obstacles whose time has come."""

    def __init__(self, events: tuple[WorldEvent, ...]) -> None:
        self.pending = list(events)

    def apply_due(self, world, t: float) -> list[WorldEvent]:
        """Apply (once) every event with time <= t [s] to ``world``; the applied ones."""
        due = [e for e in self.pending if e.time <= t + STEP_TOLERANCE]
        self.pending = self.pending[len(due):]
        for e in due:
            world.replace_obstacle(e.obstacle, moved(world.obstacles[e.obstacle], e.offset))
        return due
