"""The NMPC's health policy (no rclpy): solve-time percentiles, slack, fallback and failsafe
steps, and the level of its last status. Thresholds:

- ``solve_time_thresholds(dt)``: p99 of the last 200 solve times above dt / 2: WARN, above
  dt (the control period: the command would come late in real time): ERROR; the first
  WARMUP_SOLVES solves of the process are left out (they pay for loading the compiled code
  and the first linearisations: 14-43 ms against a median of 0.7 ms on the paper's flight);
- last status OK, GOAL_REACHED, NO_REFERENCE: OK; SLACK_ACTIVE, SOLVER_FAILED_FALLBACK,
  ODOM_JUMP, STALE_INPUT: WARN; FAILSAFE: ERROR;
- slack / fallback / failsafe / stale-odometry steps and lockstep sync timeouts since the
  previous report: WARN;
- the disturbance estimate (``disturbance``): reported as values (force and torque in map
  ENU, on/off, estimator resets); at its bound: WARN (a disturbance larger than the estimator
  may represent, or a diverging estimate);
- inputs (``inputs``): odom stale after odom_timeout, imu (not required: the failsafe on odometry
  loss runs without it, on the model alone) after odom_timeout once heard, obstacles (once
  heard) after 2 s, sim_status (lockstep) after 1 s, on the node clock; planned_path and
  planner_status are events (never stale).
"""
from __future__ import annotations

from mpc_pkg.nmpc_config import NmpcStatus
from core_pkg.health import ERROR, OK, WARN, Input, PercentileWindow, Threshold

WINDOW = 200          # solves in the percentile window
WARMUP_SOLVES = 10    # first solves of the process, not in the window
PERCENTILES = (50, 95, 99)
STATUS_LEVELS = {NmpcStatus.OK: OK, NmpcStatus.GOAL_REACHED: OK, NmpcStatus.NO_REFERENCE: OK,
                 NmpcStatus.SLACK_ACTIVE: WARN, NmpcStatus.SOLVER_FAILED_FALLBACK: WARN,
                 NmpcStatus.ODOM_JUMP: WARN, NmpcStatus.STALE_INPUT: WARN,
                 NmpcStatus.FAILSAFE: ERROR}
OUTPUTS = ('rotor_thrusts', 'mpc_status')
COUNTED = {NmpcStatus.SLACK_ACTIVE: 'slack_steps',
           NmpcStatus.SOLVER_FAILED_FALLBACK: 'fallback_steps',
           NmpcStatus.FAILSAFE: 'failsafe_steps', NmpcStatus.STALE_INPUT: 'stale_steps'}


def solve_time_thresholds(dt: float) -> Threshold:
    return Threshold('solve time p99', warn=500.0 * dt, error=1000.0 * dt, unit='ms')


def inputs(odom_timeout: float, lockstep: bool) -> dict[str, Input]:
    out = {'odom': Input(stale_after=odom_timeout),
           'imu': Input(stale_after=odom_timeout, required=False),
           'obstacles': Input(stale_after=2.0, required=False),
           'planned_path': Input(required=False), 'planner_status': Input(required=False)}
    if lockstep:
        out['sim_status'] = Input(stale_after=1.0)
    return out


class NmpcHealth:
    """Collects every step's status; `checks` / `values` at report time."""

    def __init__(self, dt: float) -> None:
        self.solve_ms = PercentileWindow(WINDOW)
        self.solve_time = solve_time_thresholds(dt)
        self.counts = {name: 0 for name in COUNTED.values()}
        self.steps = 0
        self.solves = 0
        self.last_status = None
        self._reported = dict(self.counts, sync_timeouts=0)
        self.estimation = False
        self.force_enu = self.torque_enu = (0.0, 0.0, 0.0)
        self.at_bound = False
        self.estimator_resets = 0

    def disturbance(self, on: bool, force_enu, torque_enu, at_bound: bool, resets: int) -> None:
        """The estimate after a step: force [N] and torque [N m], map ENU; whether it is used
        (disturbance_estimation), whether a component sits at its bound, resets so far."""
        self.estimation, self.at_bound, self.estimator_resets = on, at_bound, resets
        self.force_enu = tuple(float(f) for f in force_enu)
        self.torque_enu = tuple(float(t) for t in torque_enu)

    def step(self, status: int, solve_time_ms: float, solved: bool) -> None:
        """One control step: its status code and, when the NMPC ran, its solve time."""
        self.steps += 1
        self.last_status = NmpcStatus(status)
        if solved:
            self.solves += 1
            if self.solves > WARMUP_SOLVES:
                self.solve_ms.add(solve_time_ms)
        if self.last_status in COUNTED:
            self.counts[COUNTED[self.last_status]] += 1

    def checks(self, sync_timeouts: int, message: str) -> list[tuple[int, str]]:
        found = []
        if self.last_status is not None and STATUS_LEVELS[self.last_status] != OK:
            found.append((STATUS_LEVELS[self.last_status],
                          f'{self.last_status.name}: {message}' if message
                          else self.last_status.name))
        if len(self.solve_ms):
            found.append(self.solve_time.check(self.solve_ms.percentile(99)))
        now = dict(self.counts, sync_timeouts=sync_timeouts)
        for name, count in now.items():
            if count > self._reported[name]:
                found.append((WARN, f'{count - self._reported[name]} {name.replace("_", " ")} '
                                    'since the last report'))
        self._reported = now
        if self.at_bound:
            found.append((WARN, 'disturbance estimate at its bound'))
        return [f for f in found if f[0] != OK]

    def values(self, sync_timeouts: int) -> list[tuple[str, object]]:
        out: list[tuple[str, object]] = [
            ('status', self.last_status.name if self.last_status is not None else 'none'),
            ('steps', self.steps)]
        for p in PERCENTILES:
            out.append((f'solve_time_p{p}_ms', self.solve_ms.percentile(p)))
        out.append(('solve_time_max_ms', self.solve_ms.percentile(100)))
        out += [(name, count) for name, count in self.counts.items()]
        out.append(('sync_timeouts', sync_timeouts))
        out.append(('disturbance_estimation', self.estimation))
        for name, vector in (('force', self.force_enu), ('torque', self.torque_enu)):
            out += [(f'disturbance_{name}_{axis}', value) for axis, value in zip('xyz', vector)]
        out.append(('estimator_resets', self.estimator_resets))
        return out
