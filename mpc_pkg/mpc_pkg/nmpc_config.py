"""Settings and status codes of the NMPC core (Eq. (9)-(10), Table 1 of the paper).

Everything is in the model frames of ``core_pkg.model.quadrotor_model``: world NED, body FRD, SI
units.
"""
from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass
from enum import IntEnum
from pathlib import Path


MAX_OBSTACLES = 64      # obstacle rows per stage the HPIPM driver is built for (hpipm_qp.c)


class NmpcStatus(IntEnum):
    """The codes of msgs_pkg/msg/MpcStatus.msg (a test checks they match). NmpcController
    produces 0-2; the control loop (control_loop.py) the others, the node STALE_INPUT."""

    OK = 0                      # hard-constrained problem solved (all slacks below tolerance)
    SLACK_ACTIVE = 1            # solved with slack > slack_tolerance: some soft bound relaxed
    SOLVER_FAILED_FALLBACK = 2  # solver failed: shifted previous plan (or hover) applied
    NO_REFERENCE = 3
    STALE_INPUT = 4
    GOAL_REACHED = 5
    ODOM_JUMP = 6               # odometry moved further than any feasible motion: hold, cold start
    FAILSAFE = 7                # consecutive solver failures: the hover/position-hold law flies


def default_cache_dir() -> Path:
    """$XDG_CACHE_HOME/quadrotor_nmpc, else ~/.cache/quadrotor_nmpc (compiled solvers)."""
    base = os.environ.get('XDG_CACHE_HOME') or os.path.join(os.path.expanduser('~'), '.cache')
    return Path(base) / 'quadrotor_nmpc'


@dataclass(frozen=True)
class NmpcConfig:
    """OCP and solver settings. Defaults: the paper's Table 1 plus the solver set-up measured in
    mpc_pkg/benchmarks: compiled (our HPIPM driver, stage Jacobians built with -O3
    -march=native), HPIPM speed_abs with tolerance 1e-2 and warm-started multipliers (every
    pair at lambda t >= 0.1), k = 6 obstacle points, and a second Gauss-Newton SQP iteration
    only on steps whose first step moved the applied input by max |d du_0| >= 0.05 N."""

    horizon: int = 25                      # N_p = N_c, shooting intervals [-]
    dt: float = 0.05                       # interval length [s]
    rk4_steps: int = 1                     # RK4 steps per interval in the prediction [-]
    q_diag: tuple = (1.0,) * 12            # Q diagonal, order of the state x [-]
    r_diag: tuple = (1.0,) * 4             # R diagonal, on du [1/N^2]
    du_max: float = 1.96                   # |du| <= du_max, hard [N] per rotor
    v_max: float = 5.0                     # |v_body,i| <= v_max, soft [m/s]
    omega_max: float = 2.0                 # |omega_i| <= omega_max, soft [rad/s]
    tracking_error_max: float = 2.5        # |p_i - p_ref,i| <= this, soft [m]
    euler_max: float = 1.2                 # |phi|, |theta| <= this, hard (W singular at
                                           # theta = pi/2) [rad]
    d_safe: float = 1.0                    # ||p - o_j|| >= d_safe, soft [m]
    n_obstacles: int = 6                   # k nearest obstacle points used per solve [-]
    slack_weight_linear: float = 1.0e3     # exact (L1) part of the slack penalty [-]
    slack_weight_quadratic: float = 1.0e3  # quadratic part of the slack penalty [-]
    slack_tolerance: float = 1.0e-3        # max slack above this reports SLACK_ACTIVE
    sqp_iterations: int = 2                # SQP iterations per solve at most; 1 = real-time
                                           # iteration
    sqp_step_tolerance: float = 0.05       # no further iteration once the step of the applied
                                           # input, max |d du_0|, is below this [N]
    hpipm_mode: str = 'speed_abs'          # hpipm 'speed_abs' | 'speed' | 'balance' | 'robust'
    hpipm_iter_max: int = 50               # interior-point iterations per QP [-]
    hpipm_mu0: float = 1.0e2               # initial barrier parameter [-]
    hpipm_tolerance: float = 1.0e-2        # QP residual tolerances (stationarity, equality,
                                           # inequality, complementarity; speed_abs exits on
                                           # the complementarity one alone) [-]
    hpipm_warm_start: bool = True         # compiled mode: start each QP from the last QP's
                                           # multipliers (a failure is retried cold)
    hpipm_warm_mu: float = 0.1             # compiled mode: the warm start puts every
                                           # inequality at lambda t >= this (0: HPIPM's own
                                           # warm start, lambda and t >= 0.1 each) [-]
    hpipm_warm_t_min: float = 1.0e-3       # and its slack t >= this [unit of the row]
    compiled: bool = True                  # generated C + our HPIPM driver, cached on disk
                                           # (gcc); False: CasADi's VM and hpipm interface
    cache_dir: str = ''                    # '' = default_cache_dir()
    compiler_flags: tuple = ('-O3', '-march=native')   # gcc flags for the compiled mode (the
                                           # cache key includes the host CPU)

    def __post_init__(self) -> None:
        object.__setattr__(self, 'q_diag', tuple(float(q) for q in self.q_diag))
        object.__setattr__(self, 'r_diag', tuple(float(r) for r in self.r_diag))
        object.__setattr__(self, 'compiler_flags', tuple(self.compiler_flags))
        if len(self.q_diag) != 12 or len(self.r_diag) != 4:
            raise ValueError('q_diag needs 12 entries and r_diag 4')
        if min(self.q_diag) < 0.0 or min(self.r_diag) <= 0.0:
            raise ValueError('Q must be >= 0 and R > 0 (R > 0 keeps the QP strictly convex)')
        positive = ('dt', 'du_max', 'v_max', 'omega_max', 'tracking_error_max', 'd_safe',
                    'slack_weight_linear', 'slack_weight_quadratic', 'slack_tolerance')
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'{name} must be finite and > 0, got {value}')
        if not 0.0 < self.euler_max < math.pi / 2:
            raise ValueError('euler_max must be in (0, pi/2): W(eta) is singular at theta = pi/2')
        if not (self.hpipm_warm_mu == 0.0 or (math.isfinite(self.hpipm_warm_mu)
                                              and self.hpipm_warm_mu > self.hpipm_tolerance)):
            # speed_abs exits once mu <= tolerance: a warm start below it would take no step
            raise ValueError('hpipm_warm_mu must be 0 (the warm start of HPIPM) or finite and '
                             '> hpipm_tolerance')
        for name in ('hpipm_mu0', 'hpipm_tolerance', 'hpipm_warm_t_min'):
            if not getattr(self, name) > 0.0:
                raise ValueError(f'{name} must be > 0')
        for name in ('horizon', 'rk4_steps', 'n_obstacles', 'sqp_iterations', 'hpipm_iter_max'):
            if int(getattr(self, name)) < 1:
                raise ValueError(f'{name} must be >= 1')
        if self.n_obstacles > MAX_OBSTACLES:
            raise ValueError(f'n_obstacles must be <= {MAX_OBSTACLES} (hpipm_qp.c MAX_OBS)')
        if self.hpipm_mode not in ('speed_abs', 'speed', 'balance', 'robust'):
            raise ValueError(f'unknown hpipm_mode {self.hpipm_mode!r}')

    @property
    def cache_path(self) -> Path:
        return Path(self.cache_dir) if self.cache_dir else default_cache_dir()

    def codegen_dict(self) -> dict:
        """The settings that change the generated code, the stage Jacobians of the prediction
        model (for the compile cache key; the bounds and weights are data of the driver)."""
        keep = ('horizon', 'dt', 'rk4_steps', 'compiler_flags')
        return {k: v for k, v in asdict(self).items() if k in keep}
