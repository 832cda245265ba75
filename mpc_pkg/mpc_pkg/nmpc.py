"""Nonlinear MPC of the paper's quadrotor (Eq. (9)-(11), Algorithm 1): Gauss-Newton SQP with
HPIPM, one or two iterations per step, warm-started from the shifted previous plan, soft bounds
with an exact penalty.

Frames and units: everything is in the model frames of ``core_pkg.model.quadrotor_model`` --
positions in NED [m], velocities in body FRD [m/s], ZYX Euler angles (phi, theta, psi) [rad],
body rates FRD [rad/s], rotor thrusts F1..F4 [N] numbered as in Eq. (3). The ROS node converts
from ENU/FLU with ``core_pkg.model.frames``. No ROS import here.

Algorithm 1 in one solve: the soft bounds (tracking error, v, omega, obstacle distance) carry
always-present slack variables, one per row, with an exact (linear + quadratic) penalty, so the
slack is zero whenever the hard-constrained problem is feasible (for a linear weight above the
constraints' multipliers: 1e3 by default); a slack above slack_tolerance is reported as
SLACK_ACTIVE. The thrust offsets |du| <= du_max and the Euler bounds |phi|, |theta| <= euler_max
stay hard: a state beyond the Euler bound makes the QP infeasible, which is a solver failure.

One solve = at most config.sqp_iterations Gauss-Newton SQP iterations, each one linearisation
+ one HPIPM QP, with an early exit when the step is small (default: a second iteration only when
the first step has max |dw| >= 0.05, i.e. the real-time iteration unless the plan moved a lot).
Compiled mode runs the QP through our driver (hpipm_qp.c, persistent workspace, warm-started
multipliers); uncompiled mode through CasADi's hpipm interface. Both solve the same QP.

Input policy: wrongly shaped inputs raise ValueError (a programming error); non-finite x0 or
x_ref (a bad estimate or reference at run time) give SOLVER_FAILED_FALLBACK, like a solver
failure, so a control loop never throws in flight; non-finite obstacle points are dropped.
"""
from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, replace
from typing import Optional

import numpy as np

from mpc_pkg import hpipm_qp, sqp_step as sqp_step_module
from mpc_pkg.buffered_call import BufferedCall
from mpc_pkg.nmpc_config import NmpcConfig, NmpcStatus
from mpc_pkg.ocp import DISTURBANCE_SIZE, NX, Ocp, OcpLayout
from core_pkg.model.quadrotor_model import QuadrotorParams
from core_pkg.model.state import POSITION, PSI

_log = logging.getLogger(__name__)
_TWO_PI = 2.0 * math.pi
# Unused obstacle slots are placed this far from the vehicle [m]: their rows never bind.
_DUMMY_OFFSET = np.array([1.0e3, 0.0, 0.0])


def aligned_yaw(psi_ref: np.ndarray, psi: float) -> np.ndarray:
    """Reference yaw [rad] unwrapped along the horizon and shifted by 2 pi n to start nearest the
    current psi, so the tracking error in psi never sees a 2 pi jump."""
    step = np.diff(psi_ref)
    step -= _TWO_PI * np.round(step / _TWO_PI)
    start = psi_ref[0] + _TWO_PI * round((psi - psi_ref[0]) / _TWO_PI)
    return start + np.concatenate(([0.0], np.cumsum(step)))


def nearest_points(position: np.ndarray, points: np.ndarray, k: int) -> np.ndarray:
    """(k, 3): the k finite points [m, NED] nearest to `position`, padded with far dummies."""
    diff = points - position
    d2 = np.einsum('ij,ij->i', diff, diff)
    d2[np.isnan(d2)] = np.inf
    idx = np.argpartition(d2, k - 1)[:k] if len(d2) > k else np.arange(len(d2))
    idx = idx[np.isfinite(d2[idx])]
    out = np.tile(position + _DUMMY_OFFSET, (k, 1))
    out[:len(idx)] = points[idx]
    return out


def keep_slots(previous: Optional[np.ndarray], points: np.ndarray) -> np.ndarray:
    """points (k, 3) reordered so that a point selected at the last step keeps its row (its
    QP multipliers are the warm start of that row), and a new point takes the freed row of
    the departed point nearest to it (a neighbour on the same surface: its multipliers are
    the best guess there). The set of points, so the OCP, is unchanged: only the warm start."""
    if previous is None or previous.shape != points.shape:
        return points
    if np.array_equal(points, previous):
        return points                   # the same points in the same rows (the loop's result)
    same = np.all(points[:, None, :] == previous[None, :, :], axis=2)   # (new, old)
    out = np.empty_like(points)
    new = np.ones(len(points), dtype=bool)
    free = []
    for row in range(len(points)):
        match = np.flatnonzero(same[:, row] & new)
        if len(match):
            out[row] = points[match[0]]
            new[match[0]] = False
        else:
            free.append(row)
    for row in free:
        candidates = np.flatnonzero(new)
        nearest = candidates[np.argmin(np.sum((points[candidates] - previous[row]) ** 2,
                                              axis=1))]
        out[row] = points[nearest]
        new[nearest] = False
    return out


class _ConicSqpStep:
    """The uncompiled SQP iteration (sqp_step.py, CasADi's hpipm interface) with the call
    signature of hpipm_qp.HpipmSqpStep: (w, x0, p) -> (w_next, step_inf, max_slack) and
    finish(w, p) -> (cost, x_extend) of the last iterate; numpy arrays and floats the caller
    may keep."""

    def __init__(self, function, ocp: Ocp) -> None:
        self._call = BufferedCall(function)
        self._ocp = ocp
        self._bounds = ocp.bounds()
        self._last = (0.0, np.zeros(NX))

    def reset(self) -> None:
        """Nothing to forget: CasADi's hpipm interface starts every QP cold."""

    def set_bounds(self, config: NmpcConfig) -> None:
        """The OCP's bounds for config (its v_max, d_safe ...): data of the step function."""
        self._bounds = self._ocp.bounds(config)

    def __call__(self, w: np.ndarray, x0: np.ndarray, p: np.ndarray, first: bool = True):
        w_next, step_inf, cost, max_slack, x_ext, _ = self._call(w, x0, p, *self._bounds)
        self._last = (float(cost[0]), x_ext.copy())
        return w_next.copy(), float(step_inf[0]), float(max_slack[0])

    def finish(self, w: np.ndarray, p: np.ndarray) -> tuple[float, np.ndarray]:
        """(cost, x_extend) of the last iterate (the step function computed them)."""
        return self._last


@dataclass
class NmpcResult:
    """Outcome of one solve. All fields are finite."""

    thrust: np.ndarray            # (4,) rotor thrusts F1..F4 to apply [N], within u_eq +- du_max
    du: np.ndarray                # (4,) thrust - u_eq [N]
    status: NmpcStatus
    solve_time_ms: float          # wall time of solve() [ms]
    sqp_iterations: int           # SQP iterations taken (0 on fallback)
    cost: float                   # Eq. (9) of the returned plan (0 on fallback) [-]
    max_slack: float              # largest slack of the plan (0 on fallback) [m, m/s or rad/s]
    predicted_states: np.ndarray  # (N+1, 12) planned states x_0..x_N, NED/FRD
    message: str = ''             # why, when the status is not OK


class NmpcController:
    """Solve the OCP once per control interval (every config.dt seconds) from the measured state.

    Construction builds the solver: uncompiled (CasADi virtual machine, no compiler) or
    compiled (generated stage Jacobians + our HPIPM driver, built with gcc once per model set-up
    and cached in config.cache_path; a build is logged, a warm cache only loads). Without gcc,
    or when the build fails, compiled mode falls back to the uncompiled solver with one warning
    (``compiled`` tells which one runs). In the uncompiled mode CasADi prints the QP's data to
    stdout when hpipm fails.
    """

    def __init__(self, config: NmpcConfig = NmpcConfig(),
                 params: QuadrotorParams = QuadrotorParams()) -> None:
        self.config, self.params = config, params
        self.layout = OcpLayout(config.horizon, config.n_obstacles)
        self._x_idx = self.layout.x_index
        self._du_idx = self.layout.du_index
        self._s_idx = self.layout.s_index
        # warm-start shift as one gather: every stage block takes the next one's values
        self._shift_dst = np.concatenate([self._x_idx[:-1].ravel(), self._du_idx[:-1].ravel(),
                                          self._s_idx[:-1].ravel()])
        self._shift_src = np.concatenate([self._x_idx[1:].ravel(), self._du_idx[1:].ravel(),
                                          self._s_idx[1:].ravel()])
        self.u_eq = params.hover_thrust
        self.compiled_now = False     # True when this construction compiled C code
        self.compiled = config.compiled   # False when compiled mode fell back (no gcc)
        ocp = Ocp(config, params)
        self._step = None
        if config.compiled:
            try:
                self._step = hpipm_qp.HpipmSqpStep(config, ocp)
                self.compiled_now = self._step.built_now
            except (RuntimeError, OSError) as exc:   # no gcc, gcc failed, library unusable
                first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                _log.warning('compiled NMPC unavailable (%s): using the uncompiled solver '
                             '(CasADi VM, a few times slower)', first)
                self.compiled = False
        if self._step is None:
            self._step = _ConicSqpStep(sqp_step_module.build_sqp_step(config, ocp), ocp)
        self._plan: Optional[np.ndarray] = None   # w of the last successful solve (or shifted)
        self._x_extend = np.zeros(NX)             # F(x_N, du_N-1) of that plan
        self._failures = 0                        # consecutive fallbacks
        self._rows: Optional[np.ndarray] = None   # the obstacle points of the last solve, by row

    def reset(self) -> None:
        """Forget the warm start (e.g. after a reference jump or a long pause)."""
        self._plan = None
        self._failures = 0
        self._rows = None
        self._step.reset()

    @property
    def failures(self) -> int:
        """Consecutive failed solves (0 after a success)."""
        return self._failures

    def set_bounds(self, v_max: Optional[float] = None, d_safe: Optional[float] = None) -> None:
        """Live change of the OCP's velocity bound and safe distance: new bound data for the
        solver (no rebuild), effective from the next solve."""
        changes = {k: float(v) for k, v in (('v_max', v_max), ('d_safe', d_safe))
                   if v is not None}
        self.config = replace(self.config, **changes)
        self._step.set_bounds(self.config)

    def solve(self, x0, x_ref, obstacles=None, disturbance=None) -> NmpcResult:
        """Plan from the measured state.

        x0: (12,) current state. x_ref: (N, 12) reference states of stages 1..N (one dt apart).
        obstacles: (M, 3) obstacle points [m, NED], any M (None = none); the n_obstacles nearest
        to x0 enter the OCP. disturbance: (6,) external force (world NED [N]) and torque (body
        FRD [N m]) the prediction model adds to Eq. (5) (the offset-free NMPC's estimate;
        None = zero, exactly Eq. (5); non-finite entries count as zero). Returns the first
        input of the plan (Eq. (11)).
        """
        start = time.perf_counter()
        n = self.config.horizon
        x0 = np.asarray(x0, dtype=float).reshape(-1)
        x_ref = np.array(x_ref, dtype=float)
        pts = np.empty((0, 3)) if obstacles is None else np.asarray(obstacles, dtype=float)
        if x0.shape != (NX,):
            raise ValueError(f'x0 must have 12 entries, got shape {x0.shape}')
        if x_ref.shape != (n, NX):
            raise ValueError(f'x_ref must have shape ({n}, 12), got {x_ref.shape}')
        if pts.size == 0:
            pts = np.empty((0, 3))
        elif pts.ndim != 2 or pts.shape[1] != 3:
            raise ValueError(f'obstacles must have shape (M, 3), got {pts.shape}')
        guess = self._warm_start(x0)
        for name, value in (('x0', x0), ('x_ref', x_ref)):
            if not np.all(np.isfinite(value)):
                return self._fallback(guess, x0, start, f'non-finite {name}')
        x_ref[:, PSI] = aligned_yaw(x_ref[:, PSI], x0[PSI])
        near = keep_slots(self._rows, nearest_points(x0[POSITION], pts, self.config.n_obstacles))
        self._rows = near
        d = None
        if disturbance is not None:
            d = np.asarray(disturbance, dtype=float).reshape(-1)
            d = np.where(np.isfinite(d), d, 0.0)          # non-finite entries count as zero
            if d.shape != (DISTURBANCE_SIZE,):
                raise ValueError(f'disturbance must have {DISTURBANCE_SIZE} entries, got '
                                 f'shape {d.shape}')
        p = self.layout.pack_parameters(x_ref, near, d)
        w = guess.copy() if guess is not None else self._hover_guess(x0)
        w[self._x_idx[0]] = x0      # linearise stage 0 at the measured state (exact)
        iterations, max_slack = 0, 0.0
        try:
            for iterations in range(1, self.config.sqp_iterations + 1):
                w, step_inf, max_slack = self._step(w, x0, p, iterations == 1)
                if not (math.isfinite(w.sum()) and math.isfinite(max_slack)):
                    return self._fallback(guess, x0, start, 'non-finite solution')
                if step_inf < self.config.sqp_step_tolerance:
                    break
            cost, x_ext = self._step.finish(w, p)
        except RuntimeError as exc:     # hpipm failure (infeasible QP, iteration limit, NaN)
            return self._fallback(guess, x0, start,
                                  f'QP solver failed: {str(exc).splitlines()[-1]}')
        if not math.isfinite(cost):
            return self._fallback(guess, x0, start, 'non-finite solution')
        self._plan, self._failures = w, 0
        self._x_extend = x_ext if np.all(np.isfinite(x_ext)) else w[self._x_idx[-1]]
        du = np.clip(w[self._du_idx[0]], -self.config.du_max, self.config.du_max)
        slack_on = max_slack > self.config.slack_tolerance
        return NmpcResult(
            thrust=self.u_eq + du, du=du,
            status=NmpcStatus.SLACK_ACTIVE if slack_on else NmpcStatus.OK,
            solve_time_ms=1e3 * (time.perf_counter() - start), sqp_iterations=iterations,
            cost=cost, max_slack=max(max_slack, 0.0), predicted_states=w[self._x_idx].copy(),
            message=f'soft bounds relaxed by up to {max_slack:.3g}' if slack_on else '')

    def _warm_start(self, x0: np.ndarray) -> Optional[np.ndarray]:
        """The previous plan shifted by one interval (None without one). The last interval
        repeats its input, its end state predicted by the model; psi is moved by 2 pi n next to
        the measured psi (the simulator wraps it to [-pi, pi))."""
        if self._plan is None:
            return None
        w = self._plan.copy()
        xi = self._x_idx
        w[self._shift_dst] = self._plan[self._shift_src]
        w[xi[-1]] = self._x_extend
        if math.isfinite(x0[PSI]):
            w[xi[:, PSI]] += _TWO_PI * round((x0[PSI] - w[xi[0, PSI]]) / _TWO_PI)
        return w

    def _hover_guess(self, x0: np.ndarray) -> np.ndarray:
        """Cold start: stay at x0 with du = 0 and no slack."""
        w = np.zeros(self.layout.size)
        w[self._x_idx] = x0
        return w

    def _fallback(self, guess: Optional[np.ndarray], x0: np.ndarray, start: float,
                  message: str) -> NmpcResult:
        """SOLVER_FAILED_FALLBACK: the first input of the shifted previous plan (which becomes
        the plan, so consecutive failures walk along it), hover (du = 0) without one or once it
        is used up (after N consecutive failures)."""
        self._failures += 1
        if guess is not None and self._failures <= self.config.horizon:
            self._plan = guess
            self._x_extend = guess[self._x_idx[-1]]
            du = np.clip(guess[self._du_idx[0]], -self.config.du_max, self.config.du_max)
            states = guess[self._x_idx].copy()
        else:
            self._plan = None
            du = np.zeros(4)
            states = np.tile(np.nan_to_num(x0, nan=0.0, posinf=0.0, neginf=0.0),
                             (self.config.horizon + 1, 1))
            message += '; no previous plan left: hover thrust'
        _log.warning('NMPC fallback: %s', message)
        return NmpcResult(thrust=self.u_eq + du, du=du, status=NmpcStatus.SOLVER_FAILED_FALLBACK,
                          solve_time_ms=1e3 * (time.perf_counter() - start), sqp_iterations=0,
                          cost=0.0, max_slack=0.0, predicted_states=states, message=message)
