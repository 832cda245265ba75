"""Which rotor_thrusts message may drive the simulator: the command policy, without ROS.

- ``frame_id`` must be ``base_link`` (the body frame RotorThrust is defined in); an empty
  frame_id is taken as base_link, any other is rejected.
- With a ``command_source`` only that node's commands count; since rclpy (Jazzy) does not tell
  which publisher sent a message, every command is refused while another node publishes on the
  topic too (the caller passes ``foreign``).
- Lockstep: a command is taken only when its stamp equals the stamp of the current step (the
  state it answers); all others (stale, duplicates from a second publisher, future stamps) are
  ignored and counted, so exactly one command drives a step. An unstamped command has stamp 0
  and so answers step 0 only.
- Real time: the latest valid command is held; after ``timeout`` wall seconds without one the
  command is lost (the failsafe flies). Before the first command the hover thrust is held.
"""
from __future__ import annotations

from dataclasses import dataclass

COMMAND_FRAME = 'base_link'
ACCEPTED, FOREIGN, WRONG_FRAME, NOT_THIS_STEP = 'accepted', 'foreign', 'wrong frame', 'stale'


@dataclass
class GateCounters:
    """Running totals reported in SimStatus."""

    foreign: int = 0          # refused: another node than command_source publishes
    wrong_frame: int = 0      # refused: frame_id neither base_link nor empty
    ignored: int = 0          # lockstep: stamp does not answer the current step
    losses: int = 0           # real time: times the command was lost (failsafe engaged)


class CommandGate:
    """Accepts or refuses commands and tracks command loss (times in seconds of a steady
    clock, stamps in integer nanoseconds)."""

    def __init__(self, timeout: float) -> None:
        self.timeout = timeout
        self.counters = GateCounters()
        self.last_accepted: float | None = None   # steady time of the last accepted command
        self.lost = False

    def check(self, frame_id: str, foreign: bool, stamp_ns: int,
              step_stamp_ns: int | None) -> str:
        """ACCEPTED or the reason to refuse; step_stamp_ns is None in real time."""
        if foreign:
            self.counters.foreign += 1
            return FOREIGN
        if frame_id not in ('', COMMAND_FRAME):
            self.counters.wrong_frame += 1
            return WRONG_FRAME
        if step_stamp_ns is not None and stamp_ns != step_stamp_ns:
            self.counters.ignored += 1
            return NOT_THIS_STEP
        return ACCEPTED

    def heard(self, now: float) -> bool:
        """A valid command was applied at `now`; True when it ends a loss."""
        self.last_accepted = now
        ended, self.lost = self.lost, False
        return ended

    def restart(self, now: float) -> None:
        """Start the loss window again (after a pause) if a command was ever heard."""
        if self.last_accepted is not None:
            self.last_accepted = now

    def update(self, now: float) -> bool:
        """Real time, once per step: True when the command is lost as of `now` (counted once
        per loss)."""
        if (not self.lost and self.last_accepted is not None
                and now - self.last_accepted > self.timeout):
            self.lost = True
            self.counters.losses += 1
        return self.lost
