"""Baselines for benchmark_nmpc.py, on the same model, horizon, cost and constraints as the NMPC:

(a) IpoptBaseline: the straightforward CasADi implementation: the same OCP (mpc_pkg.ocp) solved
    to convergence by IPOPT with its exact Hessian, cold-started (hover at x0) every step.
(b) DoMpcBaseline: do-mpc 5.1.2 (benchmark-only dependency). Configured explicitly because
    do-mpc 5.1.2 drops its default solver options (its `{...}.update(...)` returns None) and does
    not shift its warm start: both are done here. It solves the NMPC's OCP exactly (its own soft
    constraints would not: see the class).

Both return mpc_pkg.nmpc.NmpcResult, so the closed-loop runner treats every set-up alike.
"""
from __future__ import annotations

import time

import casadi as ca
import numpy as np

from mpc_pkg.nmpc import NmpcResult, aligned_yaw, nearest_points
from mpc_pkg.nmpc_config import NmpcConfig, NmpcStatus
from mpc_pkg.ocp import DIST_EPS, N_SOFT_BOX, NX, SLACK_MAX, Ocp
from core_pkg.model.quadrotor_model import QuadrotorParams, casadi_backend, rk4_step
from core_pkg.model.state import POSITION, PSI, RATES, VELOCITY

IPOPT_QUIET = {'ipopt.print_level': 0, 'ipopt.sb': 'yes', 'print_time': False}


def _result(config, u_eq, du, ok, start, iterations, cost, max_slack, states) -> NmpcResult:
    du = np.clip(np.nan_to_num(du), -config.du_max, config.du_max)
    if not ok:
        status = NmpcStatus.SOLVER_FAILED_FALLBACK
    elif max_slack > config.slack_tolerance:
        status = NmpcStatus.SLACK_ACTIVE
    else:
        status = NmpcStatus.OK
    return NmpcResult(thrust=u_eq + du, du=du, status=status,
                      solve_time_ms=1e3 * (time.perf_counter() - start),
                      sqp_iterations=int(iterations), cost=float(cost),
                      max_slack=max(float(max_slack), 0.0), predicted_states=states)


class IpoptBaseline:
    """IPOPT, exact Hessian, no warm start: the OCP of mpc_pkg.ocp as an NLP."""

    def __init__(self, config: NmpcConfig, params: QuadrotorParams = QuadrotorParams()) -> None:
        self.config, self.u_eq = config, params.hover_thrust
        self.ocp = Ocp(config, params)
        self.solver = ca.nlpsol('ipopt_baseline', 'ipopt', self.ocp.nlp(), IPOPT_QUIET)

    def reset(self) -> None:
        """Nothing to forget: every solve starts cold."""

    def solve(self, x0, x_ref, obstacles) -> NmpcResult:
        start = time.perf_counter()
        ocp, lay = self.ocp, self.ocp.layout
        x_ref = np.array(x_ref, dtype=float)
        x_ref[:, PSI] = aligned_yaw(x_ref[:, PSI], x0[PSI])
        p = lay.pack_parameters(x_ref, nearest_points(x0[:3], obstacles, self.config.n_obstacles))
        w0 = np.zeros(lay.size)
        w0[lay.x_index] = x0
        lbw, ubw = ocp.lbw.copy(), ocp.ubw.copy()
        lbw[lay.x_index[0]] = ubw[lay.x_index[0]] = x0
        sol = self.solver(x0=w0, p=p, lbx=lbw, ubx=ubw, lbg=ocp.lbg, ubg=ocp.ubg)
        stats = self.solver.stats()
        w = sol['x'].full().reshape(-1)
        cost = float(ocp.cost(w, p))
        return _result(self.config, self.u_eq, w[lay.du_index[0]], stats['success'], start,
                       stats['iter_count'], cost, w[lay.s_index].max(), w[lay.x_index])


class DoMpcBaseline:
    """do-mpc 5.1.2 MPC on a discrete model (the same RK4 prediction), IPOPT exact Hessian, on
    exactly the OCP of mpc_pkg.ocp.

    do-mpc's own soft constraints would change the problem: they are imposed on x_0..x_N-1 (not
    x_1..x_N) and penalise their slacks linearly only (the NMPC: linear + quadratic). So the
    NMPC's slacks s_k (one per soft row) are do-mpc inputs next to du_k, and the soft bounds
    are hard do-mpc constraints on the predicted next state F(x_k, du_k) = x_k+1 relaxed by s_k,
    as in mpc_pkg.ocp; the state and input bounds are mpc_pkg.ocp's boxes."""

    def __init__(self, config: NmpcConfig, params: QuadrotorParams = QuadrotorParams()) -> None:
        import do_mpc
        self.config, self.params, self.u_eq = config, params, params.hover_thrust
        c, n, k = config, config.horizon, config.n_obstacles
        ocp = Ocp(config, params)
        ns = ocp.layout.stage_slacks
        model = do_mpc.model.Model('discrete', 'SX')
        model.set_variable('_x', 'x', (NX, 1))
        model.set_variable('_u', 'du', (4, 1))
        model.set_variable('_u', 's', (ns, 1))                    # relaxes stage k + 1
        model.set_variable('_tvp', 'x_ref', (NX, 1))              # reference of stage k
        model.set_variable('_tvp', 'x_ref_next', (NX, 1))         # ... of stage k + 1
        model.set_variable('_tvp', 'obs', (3 * k, 1))
        model.set_rhs('x', self._predict(model.x['x'], model.u['du']))
        model.setup()
        # setup() makes new symbols: every later expression is written in those
        x, du, s = model.x['x'], model.u['du'], model.u['s']
        x_ref, x_ref_next, obs = model.tvp['x_ref'], model.tvp['x_ref_next'], model.tvp['obs']
        x_next = self._predict(x, du)
        mpc = do_mpc.controller.MPC(model)
        mpc.settings.n_horizon = n
        mpc.settings.t_step = c.dt
        mpc.settings.store_full_solution = False
        mpc.settings.store_lagr_multiplier = False
        mpc.settings.store_solver_stats = ['success', 'iter_count']
        mpc.settings.nlpsol_opts = dict(IPOPT_QUIET, **{'ipopt.linear_solver': 'mumps',
                                                        'expand': True})
        q, r = ca.DM(c.q_diag), ca.DM(c.r_diag)
        tracking = ca.dot(q, (x - x_ref) ** 2)
        slack = c.slack_weight_linear * ca.sum1(s) + c.slack_weight_quadratic * ca.sumsqr(s)
        # lterm at stages 0..N-1 (the x_0 term is a constant: x_0 is fixed), mterm at N
        mpc.set_objective(lterm=tracking + ca.dot(r, du ** 2) + slack, mterm=tracking)
        x_lo, x_hi = ocp.lbw[ocp.layout.x_index[1]], ocp.ubw[ocp.layout.x_index[1]]
        mpc.bounds['lower', '_x', 'x'] = x_lo.reshape(-1, 1)
        mpc.bounds['upper', '_x', 'x'] = x_hi.reshape(-1, 1)
        mpc.bounds['lower', '_u', 'du'] = -c.du_max * np.ones((4, 1))
        mpc.bounds['upper', '_u', 'du'] = c.du_max * np.ones((4, 1))
        mpc.bounds['lower', '_u', 's'] = np.zeros((ns, 1))
        mpc.bounds['upper', '_u', 's'] = SLACK_MAX * np.ones((ns, 1))
        err = x_next[POSITION] - x_ref_next[POSITION]
        for i, (name, value, bound) in enumerate((('err', err, c.tracking_error_max),
                                                  ('v', x_next[VELOCITY], c.v_max),
                                                  ('w', x_next[RATES], c.omega_max))):
            mpc.set_nl_cons(f'{name}_hi', value - s[3 * i:3 * i + 3], ub=bound)
            mpc.set_nl_cons(f'{name}_lo', -value - s[3 * i:3 * i + 3], ub=bound)
        dist = ca.vertcat(*[ca.sqrt(ca.sumsqr(x_next[POSITION] - obs[3 * j:3 * j + 3]) + DIST_EPS)
                            for j in range(k)])
        mpc.set_nl_cons('obstacles', c.d_safe - dist - s[N_SOFT_BOX:], ub=0.0)
        self._tvp = mpc.get_tvp_template()
        mpc.set_tvp_fun(lambda t_now: self._tvp)
        mpc.setup()
        self.mpc, self._started = mpc, False

    def _predict(self, x, du):
        c = self.config
        return rk4_step(x, self.u_eq + du, c.dt, self.params, c.rk4_steps, casadi_backend())

    def reset(self) -> None:
        self._started = False

    def _fill_tvp(self, x_ref: np.ndarray, obstacles: np.ndarray) -> None:
        n = self.config.horizon
        for stage in range(n + 1):          # stage 0 is x_0 (fixed): reuse stage 1's reference
            self._tvp['_tvp', stage, 'x_ref'] = x_ref[max(stage - 1, 0)]
            self._tvp['_tvp', stage, 'x_ref_next'] = x_ref[min(stage, n - 1)]
            self._tvp['_tvp', stage, 'obs'] = obstacles.reshape(-1)

    def _shift_warm_start(self) -> None:
        ox, n = self.mpc.opt_x_num, self.config.horizon
        for stage in range(n):
            ox['_x', stage, 0, -1] = ox['_x', stage + 1, 0, -1]
        for stage in range(n - 1):
            ox['_u', stage, 0] = ox['_u', stage + 1, 0]

    def solve(self, x0, x_ref, obstacles) -> NmpcResult:
        start = time.perf_counter()
        x_ref = np.array(x_ref, dtype=float)
        x_ref[:, PSI] = aligned_yaw(x_ref[:, PSI], x0[PSI])
        self._fill_tvp(x_ref, nearest_points(x0[:3], obstacles, self.config.n_obstacles))
        if not self._started:
            self.mpc.x0 = x0
            self.mpc.u0 = np.zeros(self.mpc.model.n_u)
            self.mpc.set_initial_guess()
            self._started = True
        else:
            self._shift_warm_start()
        self.mpc.make_step(x0.reshape(-1, 1))
        stats, ox, n = self.mpc.solver_stats, self.mpc.opt_x_num, self.config.horizon
        du = np.asarray(ox['_u', 0, 0, 'du']).reshape(-1)
        max_slack = max(float(np.max(ox['_u', i, 0, 's'])) for i in range(n))
        states = np.array([np.asarray(ox['_x', i, 0, -1]).reshape(-1) for i in range(n + 1)])
        # cost: not read back from do-mpc (its objective also holds the slack penalty)
        return _result(self.config, self.u_eq, du, stats['success'], start, stats['iter_count'],
                       0.0, max_slack, states)
