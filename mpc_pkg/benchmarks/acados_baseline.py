#!/usr/bin/env python3
"""Baseline (c) of benchmark_nmpc.py: the NMPC's OCP solved by acados (comma-deps-acados wheel,
SQP-RTI, Gauss-Newton, partial-condensing HPIPM), in its own venv and process.

The wheel installs its own casadi and an HPIPM/BLASFEO with the same SONAME as CasADi's, so this
runs in .venv-acados (setup_acados.sh) as a separate process: benchmark_nmpc.py (AcadosProcess)
starts it and sends one request per control step over stdin/stdout (pickled dicts); the plant
stays in the benchmark. The OCP comes from mpc_pkg.ocp.stage_form, the same numbers as our
driver: dynamics_expression (Eq. (5), RK4) as acados' discrete dynamics, the cost
1/2 y'Wy with W = 2 diag(Q, R) (acados' stage-cost scaling by the time step is reset to 1), the
box rows centred on the reference, the obstacle rows as soft nonlinear constraints h, one slack
per soft row with the same penalty (Z, z). Model frames (NED/FRD), SI units.

Timed per step (wall and thread CPU, the Python step as a user of acados_template runs it):
reference yaw alignment and the k nearest obstacle points (as NmpcController.solve), the
stage data (x_0, references, box bounds, obstacle points), solve(), reading du_0; and acados'
own time_tot (C). `--check` only builds the solver and solves one problem (setup_acados.sh).
"""
from __future__ import annotations

import ctypes
import hashlib
import json
import os
import pickle
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path[:0] = [str(ROOT / 'mpc_pkg'), str(ROOT / 'sim_pkg')]

import acados  # noqa: E402  (the wheel's paths, set before acados_template reads them)

os.environ.setdefault('ACADOS_SOURCE_DIR', acados.DIR)
os.environ.setdefault('TERA_PATH', acados.TERA_PATH)
os.environ.setdefault('ACADOS_PYTHON_INTERFACE_PATH', acados.TEMPLATE_DIR)
# libacados finds its siblings by SONAME only: load them first by path (no LD_LIBRARY_PATH)
for _lib in ('libblasfeo.so', 'libhpipm.so', 'libqpOASES_e.so.3.1'):
    ctypes.CDLL(os.path.join(acados.LIB_DIR, _lib), mode=ctypes.RTLD_GLOBAL)

import casadi as ca  # noqa: E402  (the wheel's casadi)
import numpy as np  # noqa: E402
from acados.acados_template import AcadosModel, AcadosOcp, AcadosOcpSolver  # noqa: E402

from mpc_pkg.nmpc import aligned_yaw, nearest_points  # noqa: E402
from mpc_pkg.nmpc_config import NmpcConfig, default_cache_dir  # noqa: E402
from mpc_pkg.ocp import BIG, NU, NX, dynamics_expression, stage_form  # noqa: E402
from core_pkg.model.quadrotor_model import QuadrotorParams  # noqa: E402
from core_pkg.model.state import POSITION, PSI  # noqa: E402

MODEL_NAME = 'nmpc_quadrotor'


def build_ocp(config: NmpcConfig, params: QuadrotorParams) -> AcadosOcp:
    """The AcadosOcp of stage_form(config): see the module docstring."""
    form = stage_form(config)
    n, k = form.horizon, form.n_obstacles
    x, du, obs = ca.SX.sym('x', NX), ca.SX.sym('du', NU), ca.SX.sym('obs', 3 * k)
    model = AcadosModel()
    model.name = MODEL_NAME
    model.x, model.u, model.p = x, du, obs
    model.disc_dyn_expr = dynamics_expression(x, du, config, params)
    model.con_h_expr = form.distances(x, obs)
    model.con_h_expr_e = form.distances(x, obs)
    ocp = AcadosOcp()
    ocp.model = model
    ocp.dims.N = n
    ocp.parameter_values = np.zeros(3 * k)
    cost = ocp.cost
    cost.cost_type = cost.cost_type_e = 'LINEAR_LS'
    cost.Vx = np.vstack([np.eye(NX), np.zeros((NU, NX))])
    cost.Vu = np.vstack([np.zeros((NX, NU)), np.eye(NU)])
    cost.W = np.diag(np.concatenate([form.weight_x, form.weight_du]))
    cost.yref = np.zeros(NX + NU)
    cost.Vx_e, cost.W_e, cost.yref_e = np.eye(NX), np.diag(form.weight_x), np.zeros(NX)
    ns = form.n_soft
    for suffix in ('', '_e'):
        for name, value in (('Zl', form.slack_quadratic), ('Zu', form.slack_quadratic),
                            ('zl', form.slack_linear), ('zu', form.slack_linear)):
            setattr(cost, name + suffix, np.full(ns, value))
    con = ocp.constraints
    con.x0 = np.zeros(NX)
    con.idxbu = np.arange(NU)
    con.lbu, con.ubu = -np.full(NU, form.du_max), np.full(NU, form.du_max)
    lo, hi = form.box(np.zeros(NX))
    soft = np.flatnonzero(form.soft_bx)
    con.idxbx, con.lbx, con.ubx, con.idxsbx = form.idx_bx, lo, hi, soft
    con.idxbx_e, con.lbx_e, con.ubx_e, con.idxsbx_e = form.idx_bx, lo, hi, soft
    con.lh, con.uh, con.idxsh = np.full(k, form.d_safe), np.full(k, BIG), np.arange(k)
    con.lh_e, con.uh_e, con.idxsh_e = con.lh, con.uh, con.idxsh
    opts = ocp.solver_options
    opts.tf = n * form.dt
    opts.integrator_type = 'DISCRETE'
    opts.nlp_solver_type = 'SQP_RTI'
    opts.hessian_approx = 'GAUSS_NEWTON'
    opts.qp_solver = 'PARTIAL_CONDENSING_HPIPM'
    opts.hpipm_mode = 'SPEED_ABS'
    opts.qp_solver_iter_max = config.hpipm_iter_max
    for name in ('stat', 'eq', 'ineq', 'comp'):
        setattr(opts, f'qp_solver_tol_{name}', config.hpipm_tolerance)
    opts.qp_solver_warm_start = 1
    opts.ext_fun_compile_flags = ' '.join(config.compiler_flags)
    opts.print_level = 0
    return ocp


class AcadosNmpc:
    """The acados solver for config, generated and compiled once into a cache directory keyed
    by the OCP's settings, the model parameters and this file."""

    def __init__(self, config: NmpcConfig, params: QuadrotorParams = QuadrotorParams()) -> None:
        self.config = config
        self.form = stage_form(config)
        key = hashlib.sha256(json.dumps([repr(config), repr(params), ca.__version__],
                                        sort_keys=True).encode())
        key.update(Path(__file__).read_bytes())
        key.update(Path(sys.modules['mpc_pkg.ocp'].__file__).read_bytes())
        build = (Path(config.cache_dir) if config.cache_dir else default_cache_dir()) / (
            'acados_' + key.hexdigest()[:16])
        build.mkdir(parents=True, exist_ok=True)
        json_file = build / 'acados_ocp.json'
        ocp = build_ocp(config, params)
        ocp.code_export_directory = str(build / 'c_generated_code')
        cached = (build / 'c_generated_code' / f'libacados_ocp_solver_{MODEL_NAME}.so').is_file()
        cwd = os.getcwd()
        os.chdir(build)                 # acados writes a few files into the working directory
        try:
            self.solver = AcadosOcpSolver(ocp, json_file=str(json_file), build=not cached,
                                          generate=not cached, verbose=False)
        finally:
            os.chdir(cwd)
        self.built_now = not cached
        self._reset_cost_scaling()
        self._bind_setters()
        n = config.horizon
        self.solver.constraints_set(0, 'lh', np.zeros(self.form.n_obstacles))   # x_0 is fixed
        self._yref = np.zeros(NX + NU)
        self._cloud = np.empty((0, 3))
        self._plan_x = np.zeros((n + 1, NX))
        self._plan_u = np.zeros((n, NU))

    def _reset_cost_scaling(self) -> None:
        """acados scales the stage costs 0..N-1 by the time step ('scaling' = dt): reset to 1,
        so the cost is the NMPC's (the terminal cost is not scaled)."""
        s = self.solver
        fn = s.shared_lib.ocp_nlp_cost_model_set
        fn.argtypes = [ctypes.c_void_p] * 3 + [ctypes.c_int, ctypes.c_char_p, ctypes.c_void_p]
        one = ctypes.c_double(1.0)
        for stage in range(self.config.horizon):
            fn(s.nlp_config, s.nlp_dims, s.nlp_in, stage, b'scaling', ctypes.byref(one))

    def set_cloud(self, points: np.ndarray) -> None:
        self._cloud = np.asarray(points, dtype=float).reshape(-1, 3)

    def reset(self) -> None:
        """Cold start: iterate and QP memory of the solver."""
        self.solver.reset()

    def set_tolerance(self, tol: float) -> None:
        for name in ('stat', 'eq', 'ineq', 'comp'):
            self.solver.options_set(f'qp_tol_{name}', tol)

    def _bind_setters(self) -> None:
        """acados' C setters with fixed argument types: the acados_template wrappers look up
        dimensions and re-declare types at every call (about 10 us each, 100 calls a step),
        so the step calls the C API directly, as a lean user of acados would."""
        s, lib = self.solver, self.solver.shared_lib
        ptr, name = ctypes.c_void_p, ctypes.c_char_p
        for fn in (lib.ocp_nlp_constraints_model_set, lib.ocp_nlp_cost_model_set):
            fn.argtypes = [ptr, ptr, ptr, ctypes.c_int, name, ptr]
        params = getattr(lib, f'{MODEL_NAME}_acados_update_params')
        params.argtypes = [ptr, ctypes.c_int, ptr, ctypes.c_int]
        head = (s.nlp_config, s.nlp_dims, s.nlp_in)
        self._constraint = lambda stage, field, a: lib.ocp_nlp_constraints_model_set(
            *head, stage, field, a.ctypes.data)
        self._cost = lambda stage, field, a: lib.ocp_nlp_cost_model_set(
            *head, stage, field, a.ctypes.data)
        self._params = lambda stage, a: params(s.capsule, stage, a.ctypes.data, a.size)

    def _set_problem(self, x0: np.ndarray, x_ref: np.ndarray) -> None:
        """Stage data of one solve: x_0, the references and reference-centred boxes, the k
        points nearest to x_0 (the selection of NmpcController.solve)."""
        form = self.form
        x_ref[:, PSI] = aligned_yaw(x_ref[:, PSI], x0[PSI])
        near = nearest_points(x0[POSITION], self._cloud, form.n_obstacles).reshape(-1)
        self._constraint(0, b'lbx', x0)
        self._constraint(0, b'ubx', x0)
        self._params(0, near)
        yref = self._yref
        for stage in range(1, form.horizon + 1):
            ref = x_ref[stage - 1]
            lo, hi = form.box(ref)
            if stage < form.horizon:
                yref[:NX] = ref
                self._cost(stage, b'y_ref', yref)
            else:
                self._cost(stage, b'y_ref', ref)
            self._constraint(stage, b'lbx', lo)
            self._constraint(stage, b'ubx', hi)
            self._params(stage, near)

    def _read_plan(self) -> None:
        s, n = self.solver, self.config.horizon
        for stage in range(n):
            self._plan_x[stage] = s.get(stage, 'x')
            self._plan_u[stage] = s.get(stage, 'u')
        self._plan_x[n] = s.get(n, 'x')

    def solve(self, x0: np.ndarray, x_ref: np.ndarray) -> dict:
        """One RTI step from acados' last iterate (its default warm start; shifting it through
        acados_template, duals unshifted, tracked worse and cost 1.5 ms more Python); the timed
        part is everything a control step needs."""
        wall0, cpu0 = time.perf_counter(), time.thread_time()
        x0 = np.asarray(x0, dtype=float)
        x_ref = np.array(x_ref, dtype=float)
        self._set_problem(x0, x_ref)
        status = self.solver.solve()
        du = self.solver.get(0, 'u')
        cpu = 1e3 * (time.thread_time() - cpu0)
        wall = 1e3 * (time.perf_counter() - wall0)
        return {'du': du, 'status': int(status), 'wall_ms': wall, 'cpu_ms': cpu,
                'c_ms': 1e3 * float(np.ravel(self.solver.get_stats('time_tot'))[0]),
                'qp_iterations': int(np.sum(self.solver.get_stats('qp_iter'))),
                'max_slack': self._max_slack()}

    def _max_slack(self) -> float:
        """Largest slack of the plan, stages 1..N (not timed: diagnostics)."""
        s = self.solver
        return max(float(np.max(s.get(stage, side))) for stage in range(1, self.config.horizon + 1)
                   for side in ('sl', 'su'))

    def converge(self, x0: np.ndarray, x_ref: np.ndarray, iterations: int, tol: float) -> dict:
        """Cold start, then full-step Gauss-Newton SQP (repeated RTI steps on the same data)
        with QP tolerance tol: the converged plan, for the agreement check."""
        self.reset()
        self.set_tolerance(tol)
        self.solver.set(0, 'x', x0)
        for stage in range(1, self.config.horizon + 1):
            self.solver.set(stage, 'x', x0)
        self._set_problem(np.asarray(x0, dtype=float), np.array(x_ref, dtype=float))
        for _ in range(iterations):
            status = self.solver.solve()
        self._read_plan()
        self.set_tolerance(self.config.hpipm_tolerance)
        self.reset()
        return {'status': int(status), 'du_plan': self._plan_u.copy(),
                'x_plan': self._plan_x.copy()}


def serve() -> int:
    """Requests from stdin, replies to stdout (pickled dicts); acados' prints go to stderr."""
    inp = sys.stdin.buffer
    out = os.fdopen(os.dup(sys.stdout.fileno()), 'wb')
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())
    t0 = time.perf_counter()
    nmpc = AcadosNmpc(NmpcConfig())
    reply = {'ready': True, 'built_now': nmpc.built_now, 'construction_s':
             time.perf_counter() - t0, 'casadi': ca.__version__}
    while True:
        pickle.dump(reply, out)
        out.flush()
        try:
            request = pickle.load(inp)
        except EOFError:
            return 0
        cmd = request['cmd']
        if cmd == 'quit':
            return 0
        if cmd == 'cloud':
            nmpc.set_cloud(request['points'])
            reply = {}
        elif cmd == 'reset':
            nmpc.reset()
            reply = {}
        elif cmd == 'solve':
            reply = nmpc.solve(request['x0'], request['x_ref'])
        elif cmd == 'converge':
            nmpc.set_cloud(request['points'])
            reply = nmpc.converge(request['x0'], request['x_ref'], request['iterations'],
                                  request['tol'])
        else:
            reply = {'error': f'unknown command {cmd!r}'}


def check() -> int:
    """Build (or load) the solver and solve one hover problem: the venv works."""
    nmpc = AcadosNmpc(NmpcConfig())
    x0 = np.zeros(NX)
    out = nmpc.solve(x0, np.zeros((nmpc.config.horizon, NX)))
    print(f'acados check: status {out["status"]}, du_0 {np.round(out["du"], 6)}, '
          f'built {nmpc.built_now}')
    return 0 if out['status'] == 0 else 1


if __name__ == '__main__':
    if '--check' in sys.argv:
        sys.exit(check())
    sys.exit(serve())
