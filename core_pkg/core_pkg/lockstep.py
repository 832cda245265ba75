"""The lockstep protocol (docs/lockstep.md) as data and pure functions, without ROS.

Step k is announced by the simulator's ``sim_status`` k (stamp t_k = k dt, published after
the step's inputs), which names them (``Announcement``). The consumers wait for what it names, in
simulated-time order, whatever the order the messages arrive in:

- the planner (``PlannerSync``): the named odometry, every cloud up to the named one, the named
  map handled, and the goals stamped <= t_k; it plans, publishes at most one path (stamped t_k)
  and acknowledges the step, naming its newest path (``Ack``);
- the NMPC (``ControllerGate``): the named odometry, cloud, map and imu, and (path mode) the
  planner's ack of step k-1 and the path it names, smoothed from step k's odometry (a path
  planned at step k is flown from step k+1: the planner works on step k while the NMPC and
  the simulator do, off the critical path); it answers with the command stamped t_k;
- the simulator (``StepRound``): every vehicle's command of step k, then every vehicle steps;
  a late command re-announces the step, after give-up the held command steps it.
Stamps are integer nanoseconds of simulated time; "now" is a wall-clock reading [s] the caller
passes in (the waits are bounded in wall time, the results never depend on it).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Iterator, Optional

import numpy as np


@dataclass(frozen=True)
class Announcement:
    """What sim_status k names: its stamp and the newest message of each input published so
    far (None: none published, so none is waited for) [ns]; the sensor origin of the newest
    cloud [m, map]."""

    stamp: int
    odom: Optional[int]
    obstacles: Optional[int] = None
    map: Optional[int] = None
    imu: Optional[int] = None
    sensor_origin: Optional[tuple] = None

    @classmethod
    def of(cls, stamp: int, odom: tuple = (0, 0), obstacles: tuple = (0, 0),
           map_cloud: tuple = (0, 0), imu: tuple = (0, 0),
           sensor_origin: Optional[tuple] = None) -> 'Announcement':
        """From the message's (stamp, count) pairs. A count of 0 names nothing, except for the
        odometry: a sender without odom_count (0) means the odometry stamped t_k."""
        def named(pair: tuple) -> Optional[int]:
            return int(pair[0]) if pair[1] else None
        odom_stamp = named(odom)
        return cls(int(stamp), int(stamp) if odom_stamp is None else odom_stamp,
                   named(obstacles), named(map_cloud), named(imu),
                   None if sensor_origin is None else tuple(float(c) for c in sensor_origin))


@dataclass(frozen=True)
class Ack:
    """The planner's acknowledgement of step `stamp`: every input up to it handled, and
    `path_count` paths published so far, the newest stamped `path_stamp` (None: none) [ns]."""

    stamp: int
    path_count: int = 0
    path_stamp: Optional[int] = None

    @classmethod
    def of(cls, stamp: int, path_count: int, path_stamp: int) -> 'Ack':
        """From the message: a path_count with a zero path_stamp (a sender without the field)
        names its newest path as stamped 0, i.e. any path."""
        return cls(int(stamp), int(path_count), int(path_stamp) if path_count else None)


# --- the planner ------------------------------------------------------------------------------
@dataclass
class Step:
    """Everything the planner handles at one simulated step, in this order."""

    stamp: int                                       # t_k [ns]
    position: np.ndarray                             # the odometry sim_status k names, (3,) m map
    clouds: list = field(default_factory=list)       # [(stamp, points (N, 3), sensor origin)]
    goals: list = field(default_factory=list)        # [(stamp, goal (3,))], oldest first
    skipped: list = field(default_factory=list)      # stamps of incomplete steps given up


class PlannerSync:
    """Buffers the planner's inputs by stamp and releases complete steps in simulated-time order.

    A step is complete when its named odometry, every cloud up to the named one and the named
    map (handled: ingested or refused) are in. Goals are applied at the first step stamped at
    or after them (a zero stamp: the next step). A re-announced step is not released again. A
    step that lacks an input while a later step is complete is skipped (each topic arrives in
    order, so it never will)."""

    def __init__(self, history: int = 400) -> None:
        self._history = history
        self._odom: dict[int, np.ndarray] = {}
        self._clouds: dict[int, np.ndarray] = {}
        self._origins: dict[int, np.ndarray] = {}     # cloud stamp -> sensor origin [m, map]
        self._steps: dict[int, Announcement] = {}
        self._goals: list[tuple[int, int, np.ndarray]] = []   # (stamp, arrival, goal)
        self._arrivals = 0
        self.done = -1                               # stamp of the last step released
        self.applied_cloud = -1                      # newest cloud stamp released
        self.map_handled = -1                        # newest map_cloud stamp handled

    def odom(self, stamp: int, position: np.ndarray) -> None:
        self._odom[stamp] = np.asarray(position, dtype=float)
        _trim(self._odom, self._history)

    def cloud(self, stamp: int, points: np.ndarray) -> None:
        if stamp > self.applied_cloud:
            self._clouds[stamp] = points
            _trim(self._clouds, self._history)

    def status(self, step: Announcement) -> bool:
        """A sim_status; False when it re-announces (or precedes) a step already released."""
        if step.stamp <= self.done:
            return False
        self._steps.setdefault(step.stamp, step)
        if step.obstacles is not None and step.sensor_origin is not None:
            self._origins[step.obstacles] = np.asarray(step.sensor_origin, dtype=float)
            _trim(self._origins, self._history)
        return True

    def map(self, stamp: int) -> None:
        """A map_cloud stamped `stamp` is handled (in the map, or refused)."""
        self.map_handled = max(self.map_handled, stamp)

    def waits_for_map(self, step: Announcement) -> bool:
        return step.map is not None and step.map > self.map_handled

    def goal(self, stamp: int, goal: np.ndarray) -> None:
        self._arrivals += 1
        self._goals.append((stamp, self._arrivals, np.asarray(goal, dtype=float)))

    def ready(self) -> Iterator[Step]:
        """The complete steps, oldest first (class docstring)."""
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
            yield self._release(self._steps.pop(head), skipped)
            skipped = []

    def _complete(self, stamp: int) -> bool:
        a = self._steps[stamp]
        return (a.odom in self._odom and not self.waits_for_map(a)
                and (a.obstacles is None or a.obstacles <= self.applied_cloud
                     or a.obstacles in self._clouds))

    def _release(self, a: Announcement, skipped: list) -> Step:
        position = self._odom[a.odom]
        step = Step(a.stamp, position, skipped=skipped)
        newest = -1 if a.obstacles is None else a.obstacles
        for t in sorted(c for c in self._clouds if c <= newest):
            origin = self._origins.pop(t, None)
            if origin is None:
                origin = self._odom.get(t, position)
            step.clouds.append((t, self._clouds.pop(t), origin))
            self.applied_cloud = max(self.applied_cloud, t)
        due = sorted((g for g in self._goals if g[0] <= a.stamp), key=lambda g: (g[0], g[1]))
        self._goals = [g for g in self._goals if g[0] > a.stamp]
        step.goals = [(t, goal) for t, _n, goal in due]
        self.done = a.stamp
        for t in [t for t in self._odom if t < a.odom]:      # the named one may be named again
            del self._odom[t]
        return step


# --- the NMPC ---------------------------------------------------------------------------------
class Verdict(Enum):
    """What the NMPC does with the step it is at."""

    IDLE = 'idle'            # no step to answer (none announced, or answered)
    WAIT = 'wait'            # inputs missing, within sync_timeout
    SOLVE = 'solve'          # every input in
    TIMEOUT = 'timeout'      # inputs missing after sync_timeout: solve with what is there


class ControllerGate:
    """The NMPC's lockstep wait: which inputs of the announced step are still missing, and when
    it is solved (``poll``), and which received path it flies from (``take_path``). The
    odometry and path values are the caller's (opaque here).

    A path-mode NMPC expects the planner's acks from the start (``expect_acks``), so step 0
    waits for the ack whatever arrives first; after a timeout that lacked the planner it stops
    waiting for it until it acknowledges a step again. Step k flies by the ack of the step
    answered before it (k-1: ``governing_ack``; of a step acknowledged twice, the one naming the
    newer path), so a path planned at step k is flown from step k+1 whatever the order its
    path, its ack and step k's inputs arrive in; the first step a (re)started NMPC answers
    flies by its own ack. The imu sim_status names is waited for
    by an NMPC that reads it (``uses_imu``). A restarted NMPC joins at the next
    announced step: the path the ack names is the latched planned_path (by stamp, not by count)
    and the named cloud is latched too."""

    def __init__(self, expect_acks: bool, uses_imu: bool = False, history: int = 50) -> None:
        self.expect_acks = expect_acks
        self.uses_imu = uses_imu                      # an NMPC that reads imu waits for it
        self._history = history
        self.step: Optional[Announcement] = None     # the newest announced step
        self.answered: Optional[int] = None          # stamp of the last step answered
        self._odom: dict[int, Any] = {}
        self.cloud = -1                               # newest obstacles stamp received
        self.map = -1                                 # newest map_cloud stamp handled
        self.imu = -1                                 # newest imu stamp received
        self.ack: Optional[Ack] = None                # the newest ack
        self._acks: dict[int, Ack] = {}               # step stamp -> its ack
        self.path = -1                                # newest planned_path stamp received
        self.paths = 0                                # planned_paths received
        self._path_data: dict[int, Any] = {}          # path stamp -> the caller's path
        self.taken = -1                               # stamp of the newest path taken
        self.wait_since: Optional[float] = None       # wall time the current step first waited
        self.timeouts = 0

    # inputs
    def announce(self, step: Announcement) -> bool:
        """A sim_status; True when it re-announces the step answered last (answer it again)."""
        if self.answered is not None and step.stamp <= self.answered:
            return step.stamp == self.answered
        if self.step is None or step.stamp > self.step.stamp:
            self.step, self.wait_since = step, None
        return False

    def odom(self, stamp: int, value: Any) -> None:
        self._odom[stamp] = value
        _trim(self._odom, self._history)

    def obstacles(self, stamp: int) -> None:
        self.cloud = max(self.cloud, stamp)

    def map_handled(self, stamp: int) -> None:
        self.map = max(self.map, stamp)

    def imu_received(self, stamp: int) -> None:
        self.imu = max(self.imu, stamp)

    def acknowledged(self, ack: Ack) -> None:
        """A step acknowledged again (the planner planned as part of it) counts by the ack
        naming the newer path, whatever order its acks arrive in."""
        self.expect_acks = True
        held = self._acks.get(ack.stamp)
        best = ack if held is None or _newer_path(ack, held) else held
        self._acks[ack.stamp] = best
        _trim(self._acks, self._history)
        if self.ack is None or ack.stamp >= self.ack.stamp:
            self.ack = best

    def path_received(self, stamp: int, data: Any = None) -> None:
        """A planned_path stamped `stamp`; `data` (the caller's) is handed out by take_path."""
        self.path = max(self.path, stamp)
        self.paths += 1
        if data is not None:
            self._path_data[stamp] = data
            _trim(self._path_data, 4)

    def governing_ack(self) -> Optional[Ack]:
        """The ack the pending step flies by: that of the step answered last (k-1), or of the
        step itself when none was answered yet (step 0, a restart); an ack of a later step up
        to the pending one stands in for one the planner never sent (a step it skipped).
        None: not in yet."""
        s = self.pending
        if s is None:
            return None
        need = s.stamp if self.answered is None else self.answered
        stamps = [t for t in self._acks if need <= t <= s.stamp]
        return self._acks[min(stamps)] if stamps else None

    def take_path(self) -> Any:
        """The received path the pending step flies from when it is new (then smoothed from this
        step's odometry), else None: the newest one stamped up to the governing ack's step (the
        one it names; without acks, up to the pending step). Each path is handed out once."""
        s = self.pending
        if s is None:
            return None
        a = self.governing_ack() if self.expect_acks else None
        if self.expect_acks and (a is None or not a.path_count):
            return None
        last = s.stamp if a is None else a.stamp
        stamps = [t for t in self._path_data if t <= last]
        if not stamps or max(stamps) <= self.taken or (
                a is not None and a.path_stamp is not None and max(stamps) < a.path_stamp):
            return None
        self.taken = max(stamps)
        return self._path_data[self.taken]

    # the step
    @property
    def pending(self) -> Optional[Announcement]:
        """The announced step not answered yet."""
        s = self.step
        if s is None or (self.answered is not None and s.stamp <= self.answered):
            return None
        return s

    def step_odom(self, newest: bool = False) -> Any:
        """The odometry the pending step names (None: not in, or no pending step); `newest`
        (after a timeout without it): else the newest one received."""
        s = self.pending
        if s is None or not self._odom:
            return None
        return self._odom.get(s.odom, self._odom[max(self._odom)] if newest else None)

    def path_odom(self) -> Any:
        """The odometry a path received in the pending step is smoothed from, once the step's
        map and obstacles cloud are in too (the smoothing reads the obstacle memory: a path read
        against a memory still without them would depend on arrival order); else None."""
        s = self.pending
        if s is None or (s.obstacles is not None and self.cloud < s.obstacles) \
                or (s.map is not None and self.map < s.map):
            return None
        return self.step_odom()

    def missing(self, smoothing: bool = False) -> list[str]:
        """The inputs of the pending step still missing; `smoothing`: a path received is being
        smoothed (it is flown from this step on)."""
        s = self.pending
        if s is None:
            return ['sim_status']
        out = []
        if s.odom not in self._odom:
            out.append('odom')
        if s.obstacles is not None and self.cloud < s.obstacles:
            out.append('obstacles cloud')
        if s.map is not None and self.map < s.map:
            out.append('map_cloud')
        if self.uses_imu and s.imu is not None and self.imu < s.imu:
            out.append('imu')
        if self.expect_acks:
            a = self.governing_ack()
            if a is None:
                out.append('planner step_ack')
            elif a.path_count and (a.path_stamp > self.path if a.path_stamp is not None
                                   else not self.paths):
                out.append('planned_path')
        if smoothing:
            out.append('path smoothing')
        return out

    def poll(self, now: float, sync_timeout: float,
             smoothing: bool = False) -> tuple[Verdict, list[str]]:
        """What to do now [wall s] with the pending step, and what it lacks. Without any
        odometry it waits on (there is nothing to solve from)."""
        if self.pending is None:
            return Verdict.IDLE, []
        missing = self.missing(smoothing)
        if not missing:
            return Verdict.SOLVE, []
        if self.wait_since is None:
            self.wait_since = now
        if now - self.wait_since < sync_timeout or not self._odom:
            return Verdict.WAIT, missing
        self.timeouts += 1
        if any(m in ('planner step_ack', 'planned_path') for m in missing):
            self.expect_acks = False          # until the planner acknowledges a step again
        return Verdict.TIMEOUT, missing

    def solved(self) -> Announcement:
        """The pending step is answered; returns it."""
        s = self.pending
        self.answered, self.wait_since = s.stamp, None
        for t in [t for t in self._odom if t < s.odom]:
            del self._odom[t]
        return s


# --- the simulator and the fleet round --------------------------------------------------------
class Action(Enum):
    """What the simulator's watchdog does with the step it is at."""

    NONE = 'none'            # within lockstep_timeout of the last announcement
    REPEAT = 'repeat'        # paused, or waiting for the first commands: announce the step again
    LATE = 'late'            # a command is late: count it (once per step), announce again
    GIVE_UP = 'give up'      # late beyond lockstep_give_up: step with the held commands


class StepRound:
    """Which vehicles have answered the current step (the fleet steps together once every one
    has), which are late, and per vehicle the late and held steps so far."""

    def __init__(self, names: list[str]) -> None:
        self.names = list(names)
        n = len(self.names)
        self.answered = [False] * n
        self.late = [False] * n          # the command of the current step is late
        self.timeouts = [0] * n          # steps whose command was late
        self.holds = [0] * n             # steps advanced with the held command
        self.heard = [False] * n         # a first command received

    def answer(self, i: int) -> bool:
        """Vehicle i answered the current step; True when every vehicle has."""
        self.answered[i] = self.heard[i] = True
        return self.complete

    @property
    def complete(self) -> bool:
        return all(self.answered)

    def missing(self) -> list[int]:
        return [i for i, a in enumerate(self.answered) if not a]

    def silent(self) -> list[int]:
        """The vehicles that never answered a step."""
        return [i for i, h in enumerate(self.heard) if not h]

    def watch(self, now: float, announced: float, began: float, timeout: float, give_up: float,
              paused: bool = False, wait_first: bool = True) -> Action:
        """The watchdog at wall time `now` [s]: the step was last announced at `announced`,
        first at `began`; `timeout` = lockstep_timeout, `give_up` = lockstep_give_up (0:
        never). Paused, or a vehicle never heard from (with `wait_first`), only repeats."""
        if now - announced < timeout:
            return Action.NONE
        if paused or (wait_first and self.silent()):
            return Action.REPEAT
        for i in self.missing():
            if not self.late[i]:
                self.late[i] = True
                self.timeouts[i] += 1
        if give_up > 0.0 and now - began >= give_up:
            for i in self.missing():
                self.holds[i] += 1
            return Action.GIVE_UP
        return Action.LATE

    def next_step(self) -> None:
        n = len(self.names)
        self.answered, self.late = [False] * n, [False] * n


def _newer_path(a: Ack, b: Ack) -> bool:
    """`a` names a newer path than `b` (the planner's paths are counted and stamped in order)."""
    def key(x: Ack) -> tuple:
        return (-1 if x.path_stamp is None else x.path_stamp, x.path_count)
    return key(a) > key(b)


def _trim(buffer: dict, history: int) -> None:
    while len(buffer) > history:
        del buffer[min(buffer)]
