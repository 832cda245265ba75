"""The compiled SQP iteration: CasADi-generated C for the linearised dynamics of every stage plus
our HPIPM driver (hpipm_qp.c) for the QP, both compiled once into the cache.

Against CasADi's hpipm interface (sqp_step.py, the uncompiled path) this keeps HPIPM's workspace
from solve to solve and uses HPIPM's native soft constraints, so the QP's stages have 4 controls
and only the obstacle rows as general constraints instead of 4 + slack controls and every soft
row. Same OCP (ocp.py), same step: the tests compare both paths.
"""
from __future__ import annotations

import ctypes
import time
from dataclasses import asdict
from pathlib import Path

import casadi as ca
import numpy as np

from mpc_pkg import codegen, ocp as ocp_module
from mpc_pkg.buffered_call import BufferedCall
from mpc_pkg.nmpc_config import NmpcConfig
from mpc_pkg.ocp import DISTURBANCE_SIZE, NU, NX, Ocp, OcpLayout
from core_pkg.model import quadrotor_model

SOURCE = Path(__file__).with_name('hpipm_qp.c')
LAYOUT_HEADER = 'nmpc_qp_layout.h'     # generated from ocp.py next to SOURCE in the build dir
_MODES = {'speed_abs': 0, 'speed': 1, 'balance': 2, 'robust': 3}   # enum hpipm_mode
_STATUS = {1: 'maximum number of iterations', 2: 'minimum step length', 3: 'NaN in solution',
           4: 'inconsistent equality constraints'}


def build_stage_jacobians(ocp: Ocp) -> ca.Function:
    """nmpc_stage_jacobians(X, DU, D) -> (F, A, B) over the N intervals: X (12, N) the states
    x_0..x_N-1, DU (4, N) the thrust offsets, D (6) the disturbance parameters of the
    prediction (ocp.DISTURBANCE_SIZE, the same in every interval), F = F(x_k, du_k, D),
    A = dF/dx, B = dF/ddu (blocks side by side, stage k in columns 12k.. of A and 4k.. of B)."""
    x, du = ca.SX.sym('x', NX), ca.SX.sym('du', NU)
    d = ca.SX.sym('d', DISTURBANCE_SIZE)
    f = ocp.dynamics(x, du, d)
    # dense: the driver reads full column-major blocks (CasADi would drop structural zeros)
    one = ca.Function('stage', [x, du, d], [f, ca.densify(ca.jacobian(f, x)),
                                            ca.densify(ca.jacobian(f, du))])
    n = ocp.config.horizon
    xs, dus = ca.MX.sym('X', NX, n), ca.MX.sym('DU', NU, n)
    ds = ca.MX.sym('D', DISTURBANCE_SIZE)
    out = one.map(n)(xs, dus, ca.repmat(ds, 1, n))
    return ca.Function('nmpc_stage_jacobians', [xs, dus, ds], list(out), ['X', 'DU', 'D'],
                       ['F', 'A', 'B'])


def _pointer(array: np.ndarray) -> ctypes.c_void_p:
    """The address of a contiguous float64 array (the driver reads and writes it in place)."""
    if not (array.flags['C_CONTIGUOUS'] and array.dtype == np.float64):
        raise TypeError('the HPIPM driver needs contiguous float64 arrays')
    return ctypes.c_void_p(array.ctypes.data)


class HpipmSqpStep:
    """One Gauss-Newton SQP iteration, (w, x0, p) -> (w_next, step_inf, max_slack), and
    finish(w, p) -> (cost, x_extend) once per solve, as _ConicSqpStep in nmpc.py; raises
    RuntimeError when HPIPM does not solve the QP. step_inf: max |d du_0| [N], the step of the
    input that is applied."""

    def __init__(self, config: NmpcConfig, ocp: Ocp) -> None:
        """Loads (or compiles, once) both libraries from config.cache_path. The stage Jacobians
        are keyed by what defines them (model parameters, dt, N, flags, the sources that build
        them), the driver by its source and the flags."""
        self.config, self.layout = config, ocp.layout
        self.built_now = False
        lay: OcpLayout = ocp.layout
        n, k = config.horizon, config.n_obstacles
        key = codegen.cache_key(dict(config.codegen_dict(), params=asdict(ocp.params)),
                                [ocp_module.__file__, __file__, codegen.__file__,
                                 quadrotor_model.__file__])
        jac, built = codegen.load_or_build('nmpc_stage_jacobians', key, config.cache_path,
                                           lambda: build_stage_jacobians(ocp),
                                           config.compiler_flags)
        self.built_now |= built
        header = ocp_module.layout_header()
        lib_key = codegen.cache_key({'flags': config.compiler_flags, LAYOUT_HEADER: header},
                                    [str(SOURCE)])
        self._lib, built = codegen.load_or_build_library('nmpc_hpipm_qp', lib_key,
                                                         config.cache_path, SOURCE,
                                                         config.compiler_flags,
                                                         {LAYOUT_HEADER: header})
        self.built_now |= built
        self._jac = BufferedCall(jac)
        self._extend = BufferedCall(ocp.dynamics)
        self._cost = BufferedCall(ocp.cost)          # Eq. (9), the one definition in ocp.py
        self._lib.nmpc_qp_create.restype = ctypes.c_void_p
        self._lib.nmpc_qp_create.argtypes = [
            ctypes.c_int, ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
            ctypes.c_double, ctypes.c_double, ctypes.c_int, ctypes.c_int, ctypes.c_double,
            ctypes.c_double, ctypes.c_int, ctypes.c_void_p]
        self._lib.nmpc_qp_solve.restype = ctypes.c_int
        self._lib.nmpc_qp_solve.argtypes = [ctypes.c_void_p] * 12
        self._lib.nmpc_qp_free.argtypes = [ctypes.c_void_p]
        self._lib.nmpc_qp_free.restype = None
        self._lib.nmpc_qp_set_bounds.argtypes = [ctypes.c_void_p, ctypes.c_double,
                                                 ctypes.c_double]
        self._lib.nmpc_qp_set_bounds.restype = None
        for name in ('nmpc_qp_forget', 'nmpc_qp_shift'):
            getattr(self._lib, name).argtypes = [ctypes.c_void_p]
            getattr(self._lib, name).restype = None
        q, r = np.array(config.q_diag), np.array(config.r_diag)
        bounds = np.array([config.du_max, config.tracking_error_max, config.v_max,
                           config.omega_max, config.euler_max, config.d_safe])
        warm = np.array([config.hpipm_warm_mu, config.hpipm_warm_t_min])
        self._handle = self._lib.nmpc_qp_create(
            n, k, _pointer(q), _pointer(r), _pointer(bounds), config.slack_weight_linear,
            config.slack_weight_quadratic, _MODES[config.hpipm_mode], config.hpipm_iter_max,
            config.hpipm_mu0, config.hpipm_tolerance, int(config.hpipm_warm_start),
            _pointer(warm))
        if not self._handle:
            raise RuntimeError('nmpc_qp_create failed (sizes or memory)')
        self._x = np.zeros((n + 1, NX))
        self._du = np.zeros((n, NU))
        self._xref = np.zeros((n, NX))
        self._obs = np.zeros((max(k, 1), 3))
        self._dx = np.zeros((n + 1, NX))
        self._ddu = np.zeros((n, NU))
        self._slack = np.zeros((n, lay.stage_slacks))
        self._info = np.zeros(5)
        self._d = np.zeros(DISTURBANCE_SIZE)
        f, a, b = self._jac(np.zeros(n * NX), np.zeros(n * NU), self._d)   # its output arrays
        if (f.size, a.size, b.size) != (n * NX, n * NX * NX, n * NX * NU):
            raise RuntimeError('nmpc_stage_jacobians must have dense outputs')
        self._args = [ctypes.c_void_p(self._handle)] + [
            _pointer(v) for v in (self._x, self._du, self._xref, self._obs, f, a, b, self._dx,
                                  self._ddu, self._slack, self._info)]
        self._x_idx, self._du_idx, self._s_idx = lay.x_index, lay.du_index, lay.s_index
        self._n_ref = n * NX
        # of the last call, for diagnostics (benchmark breakdown): IPM iterations, wall times
        self.qp_iterations, self.jacobian_ms, self.qp_ms = 0, 0.0, 0.0

    def set_bounds(self, config: NmpcConfig) -> None:
        """Live bounds: the driver's v_max and d_safe (the others are read-only)."""
        self._lib.nmpc_qp_set_bounds(ctypes.c_void_p(self._handle), config.v_max,
                                     config.d_safe)

    def reset(self) -> None:
        """Drop the QP warm start (the multipliers of the last solve)."""
        self._lib.nmpc_qp_forget(ctypes.c_void_p(self._handle))

    def __call__(self, w: np.ndarray, x0: np.ndarray, p: np.ndarray, first: bool = True):
        """(w_next, step_inf, max_slack) of one iteration from w. first: the first iteration of
        a control step (the QP warm start is shifted by a stage, as the plan was, and p is
        read); later iterations start from the previous QP as it is, with the same p."""
        if first:
            self._lib.nmpc_qp_shift(self._args[0])
            n_obs = p.size - self._n_ref - DISTURBANCE_SIZE
            self._xref.reshape(-1)[:] = p[:self._n_ref]
            self._obs.reshape(-1)[:n_obs] = p[self._n_ref:self._n_ref + n_obs]
            self._d[:] = p[p.size - DISTURBANCE_SIZE:]
        x, du = self._x, self._du
        x[:] = w[self._x_idx]
        x[0] = x0
        du[:] = w[self._du_idx]
        t0 = time.perf_counter()
        self._jac(x[:-1].reshape(-1), du.reshape(-1), self._d)
        t1 = time.perf_counter()
        status = self._lib.nmpc_qp_solve(*self._args)
        t2 = time.perf_counter()
        self.qp_iterations = int(self._info[0])
        self.jacobian_ms, self.qp_ms = 1e3 * (t1 - t0), 1e3 * (t2 - t1)
        if status != 0:
            raise RuntimeError(f'hpipm: {_STATUS.get(status, status)} after '
                               f'{self.qp_iterations} iterations')
        x += self._dx
        du += self._ddu
        w_next = np.empty_like(w)
        w_next[self._x_idx] = x
        w_next[self._du_idx] = du
        w_next[self._s_idx] = self._slack
        return w_next, float(np.max(np.abs(self._ddu[0]))), float(self._slack.max())

    def finish(self, w: np.ndarray, p: np.ndarray) -> tuple[float, np.ndarray]:
        """(cost, x_extend) of the final iterate w: Eq. (9) (ocp.py's one definition) and
        F(x_N, du_N-1), the terminal state of the next warm start."""
        cost = float(self._cost(w, p)[0][0])
        return cost, self._extend(w[self._x_idx[-1]], w[self._du_idx[-1]],
                                  p[p.size - DISTURBANCE_SIZE:])[0].copy()

    def __del__(self) -> None:
        handle = getattr(self, '_handle', None)
        if handle:
            self._lib.nmpc_qp_free(ctypes.c_void_p(handle))
            self._handle = None
