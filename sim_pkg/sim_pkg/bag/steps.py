"""What the recorder received per topic, and which simulation steps are missing (no rclpy).

A message whose first field is a ``std_msgs/Header`` or a ``builtin_interfaces/Time`` (the
Clock) carries its stamp in the first 8 bytes of its CDR payload (after the 4-byte
encapsulation header): int32 sec, uint32 nanosec, in the byte order the encapsulation names.
The stamps of a topic that is published every step (or every n steps) of a lockstep run lie
on a grid of ``step_period``: a gap is a pair of consecutive distinct stamps more than one grid
spacing apart, and the steps in between are missing. Topics whose stamps are not on that grid
(wall-clock stamps of a real-time run, irregular topics) are not checked: there a late timer
tick is not a lost message. Repeated stamps (the simulator re-announcing a
paused step in lockstep) are counted, not treated as gaps: readers dedupe by stamp.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass, field
from typing import Optional

STAMPED_FIRST_FIELDS = ('std_msgs/Header', 'builtin_interfaces/Time')
_GRID_TOLERANCE = 1_000_000   # ns: a stamp within 1 ms of a multiple of step_period is on it


def stamp_from_cdr(data: bytes) -> Optional[int]:
    """The stamp [ns] at the start of a CDR payload, or None when it cannot be read."""
    if len(data) < 12:
        return None
    little = data[1] & 1          # encapsulation kind 0x0001 / 0x0003: little endian
    sec, nanosec = struct.unpack_from('<iI' if little else '>iI', data, 4)
    if nanosec >= 1_000_000_000:
        return None
    return sec * 1_000_000_000 + nanosec


@dataclass
class TopicSteps:
    """Counts of one topic; `stamped` when its messages start with a stamp."""

    stamped: bool
    received: int = 0
    stamps: set[int] = field(default_factory=set)

    def add(self, data: bytes) -> None:
        self.received += 1
        if self.stamped:
            stamp = stamp_from_cdr(data)
            if stamp is not None:
                self.stamps.add(stamp)


@dataclass(frozen=True)
class StepReport:
    topic: str
    received: int
    unique_stamps: int          # 0 for topics without stamps
    spacing: int                # grid spacing of the topic [ns]; 0 = not checked
    missing: int                # steps missing between the first and the last stamp
    first: int = 0              # first / last stamp [ns]
    last: int = 0

    @property
    def repeated(self) -> int:
        return self.received - self.unique_stamps if self.unique_stamps else 0

    def text(self) -> str:
        out = f'{self.topic}: {self.received} received'
        if self.unique_stamps:
            out += (f', {self.unique_stamps} stamps {self.first * 1e-9:.3f} .. '
                    f'{self.last * 1e-9:.3f} s')
            if self.repeated:
                out += f' ({self.repeated} repeated)'
        if self.spacing:
            out += f', {self.missing} missing steps'
        return out


def report(topic: str, steps: TopicSteps, step_period: float) -> StepReport:
    """Received and missing steps of one topic; the topic is checked when all its stamps lie on
    the grid of `step_period` [s] (0 = no check); its spacing is the multiple of step_period
    nearest to the median interval."""
    stamps = sorted(steps.stamps)
    if len(stamps) < 3 or step_period <= 0.0:
        return StepReport(topic, steps.received, len(stamps), 0, 0,
                          stamps[0] if stamps else 0, stamps[-1] if stamps else 0)
    period = int(round(step_period * 1e9))

    def off_grid(t: int) -> int:
        r = (t - stamps[0]) % period
        return min(r, period - r)
    if any(off_grid(t) > _GRID_TOLERANCE for t in stamps):
        return StepReport(topic, steps.received, len(stamps), 0, 0, stamps[0], stamps[-1])
    deltas = sorted(b - a for a, b in zip(stamps, stamps[1:]))
    spacing = max(1, int(round(deltas[len(deltas) // 2] / period))) * period
    missing = sum(max(0, int(round((b - a) / spacing)) - 1) for a, b in zip(stamps, stamps[1:]))
    return StepReport(topic, steps.received, len(stamps), spacing, missing, stamps[0], stamps[-1])
