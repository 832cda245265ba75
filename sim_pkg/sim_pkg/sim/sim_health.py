"""The simulator's health policy (no rclpy): clearance, collisions, rejected commands, command
loss, from the counters that also go into SimStatus. Thresholds:

- ``CLEARANCE``: WARN when the true clearance is below 0.5 m (two default vehicle radii);
- in collision now (clearance < vehicle_radius): ERROR; steps in collision earlier: WARN;
- real time, command lost (the failsafe flies): ERROR;
- commands rejected (NaN/inf, wrong size or frame) or refused (foreign source) since the
  previous report, lockstep steps taken with the held command since the previous report: WARN;
- input `rotor_thrusts` stale after command_timeout (real time) or lockstep_timeout (lockstep).
"""
from __future__ import annotations

from dataclasses import dataclass

from core_pkg.health import ERROR, OK, WARN, Threshold

CLEARANCE = Threshold('clearance', warn=0.5, unit='m', below=True)


@dataclass(frozen=True)
class SimCounters:
    clearance: float          # m, true clearance now
    in_collision: bool
    collisions: int           # steps in collision so far
    rejected: int             # rejected commands so far (NaN/inf, size, frame)
    foreign: int              # commands refused: a node other than command_source publishes
    ignored: int              # lockstep: commands not answering the current step
    command_lost: bool        # real time: the failsafe flies
    lockstep_holds: int       # lockstep steps taken with the held command
    steps: int


class SimHealth:
    """Turns the counters into (level, text) findings; remembers the previous report's counters
    to tell what is new."""

    def __init__(self) -> None:
        self._previous: SimCounters | None = None

    def checks(self, c: SimCounters) -> list[tuple[int, str]]:
        prev = self._previous
        self._previous = c

        def new(name: str) -> int:
            return getattr(c, name) - (getattr(prev, name) if prev is not None else 0)
        found = [CLEARANCE.check(c.clearance)]
        if c.in_collision:
            found.append((ERROR, f'in collision: clearance {c.clearance:.3f} m'))
        elif c.collisions:
            found.append((WARN, f'{c.collisions} steps in collision so far'))
        if c.command_lost:
            found.append((ERROR, 'rotor_thrusts lost: failsafe flying'))
        for name, what in (('rejected', 'rejected commands'), ('foreign', 'foreign commands'),
                           ('lockstep_holds', 'steps with the held command')):
            if new(name) > 0:
                found.append((WARN, f'{new(name)} {what} since the last report'))
        return [f for f in found if f[0] != OK]

    @staticmethod
    def values(c: SimCounters) -> list[tuple[str, object]]:
        return [('clearance_m', c.clearance), ('in_collision', c.in_collision),
                ('collisions', c.collisions), ('rejected_commands', c.rejected),
                ('foreign_commands', c.foreign), ('ignored_commands', c.ignored),
                ('command_lost', c.command_lost), ('lockstep_holds', c.lockstep_holds),
                ('steps', c.steps)]
