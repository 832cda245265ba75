"""The NMPC optimal control problem of Eq. (9)-(10) as CasADi functions, multiple shooting.

Model frames (NED world, FRD body); the prediction model is
``core_pkg.model.quadrotor_model.rk4_step`` on the symbolic backend, so Eq. (5) is written once,
in core_pkg.

Decision vector w, in the stage order hpipm needs (x_k, u_k, x_k+1, ...):
    x_0, du_0, x_1, du_1, s_1, ..., x_N-1, du_N-1, s_N-1, x_N, s_N
with du_k the rotor thrust offsets [N] (u = u_eq + du, u_eq = m g / 4) and s_k >= 0 the slacks
of stage k, one per soft row (as HPIPM's native soft constraints, hpipm_qp.c): tracking error
x, y, z [m], body velocity [m/s], body rates [rad/s] (each |y| <= b + s), then one per obstacle
point [m]. The terminal slack s_N sits in an extra, empty hpipm stage (hpipm through CasADi allows
no control in its last stage).

Constraint rows g, stage order: gap_0, gap_1, c_1, gap_2, c_2, ..., gap_N-1, c_N-1, c_N with
gap_k = F(x_k, du_k) - x_k+1 (the sign hpipm expects) and c_k the soft bounds of stage k.
Stage 0 carries no constraint besides x_0 = x(t0), which is a box on x_0.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Optional

import casadi as ca
import numpy as np

from mpc_pkg.nmpc_config import MAX_OBSTACLES, NmpcConfig
from core_pkg.model.quadrotor_model import QuadrotorParams, casadi_backend, rk4_step
from core_pkg.model.state import (INPUT_SIZE, PHI, POSITION, RATES, STATE_SIZE, THETA,
                                 VELOCITY)

NX, NU = STATE_SIZE, INPUT_SIZE
# Soft box rows on the state per stage, in this order: tracking error, velocity, body rates.
SOFT_BOX_GROUPS = (POSITION, VELOCITY, RATES)
SOFT_STATES = tuple(i for group in SOFT_BOX_GROUPS for i in range(NX)[group])
HARD_STATES = (PHI, THETA)            # |phi|, |theta| <= euler_max (hard; not psi)
BOXED_STATES = tuple(sorted(SOFT_STATES + HARD_STATES))   # the states hpipm boxes
N_SOFT_BOX = len(SOFT_STATES)
# HPIPM's cost is 1/2 x'Hx + g'x; Eq. (9) is x'Qx: H = 2 Q, g = 2 Q (x - x_ref).
COST_SCALE = 2.0
# One-sided rows and free variables get this finite bound: hpipm boxes every variable and an
# infinite bound would become its 'inf' (1e8), which hurts the interior-point scaling.
BIG = 1.0e4
SLACK_MAX = 1.0e3
# Regularises ||p - o|| at p = o (keeps the Jacobian finite) [m^2].
DIST_EPS = 1.0e-6
# The disturbance parameters of the prediction model: external force (world NED, N) and torque
# (body FRD, N m), the same over the horizon (the estimator's random-walk model).
DISTURBANCE_SIZE = 6


def dynamics_expression(x, du, config: NmpcConfig, params: QuadrotorParams, disturbance=None):
    """F(x, du, d): the state one interval dt later (Eq. (5), rk4_steps RK4 steps, thrust
    u_eq + du), a CasADi expression of the symbols x (12) and du (4); disturbance d (6) =
    [external force, world NED [N]; external torque, body FRD [N m]] held over the interval
    (the offset-free NMPC's estimate, DISTURBANCE_SIZE), None = exactly Eq. (5)."""
    force = torque = None
    if disturbance is not None:
        force, torque = disturbance[0:3], disturbance[3:6]
    return rk4_step(x, params.hover_thrust + du, config.dt, params, config.rk4_steps,
                    casadi_backend(), force, torque)


def obstacle_distance(position, point):
    """sqrt(||p - o||^2 + DIST_EPS) [m]: the obstacle row, regularised at p = o."""
    return ca.sqrt(ca.sumsqr(position - point) + DIST_EPS)


@dataclass(frozen=True)
class StageForm:
    """The OCP stage by stage, for solvers that take an OCP as stages (HPIPM's OCP QP in
    hpipm_qp.c, acados in benchmarks/acados_baseline.py): same dynamics, cost and bounds as Ocp.

    Stage k = 0..N-1 has the state x_k and the input du_k, stage N the state only; x_0 is fixed.
    Cost in the 1/2 convention of both: sum_k>=1 1/2 (x_k - x_ref,k)' W_x (...) + sum_k 1/2 du_k'
    W_du du_k + per soft row 1/2 Z s^2 + z s, s >= 0 (= Eq. (9) + the exact penalty of Ocp).
    Stages 1..N: box rows on the states idx_bx, centre +- half_width (centre = the reference
    position for the tracking-error rows, else 0), soft where soft_bx; one soft row per obstacle
    point, d_safe <= obstacle_distance(p, o_j) <= BIG. du_k within +- du_max (hard)."""

    horizon: int
    dt: float
    n_obstacles: int
    weight_x: np.ndarray        # (12,) W_x diagonal = COST_SCALE q
    weight_du: np.ndarray       # (4,) W_du diagonal = COST_SCALE r [1/N^2]
    du_max: float               # [N]
    idx_bx: np.ndarray          # (NBX,) boxed states (BOXED_STATES)
    half_width: np.ndarray      # (NBX,) their bounds [m, m/s, rad, rad/s]
    centred_on_reference: np.ndarray   # (NBX,) bool: bounded around x_ref (position)
    soft_bx: np.ndarray         # (NBX,) bool: soft rows (SOFT_STATES), the rest hard
    d_safe: float               # [m]
    slack_quadratic: float      # Z = COST_SCALE slack_weight_quadratic
    slack_linear: float         # z = slack_weight_linear

    @property
    def n_soft(self) -> int:
        """Slacks per stage 1..N (one per soft row): the soft boxes, then the obstacles."""
        return int(self.soft_bx.sum()) + self.n_obstacles

    def box(self, x_ref_stage: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) of the box rows of a stage whose reference state is x_ref_stage."""
        centre = np.where(self.centred_on_reference, x_ref_stage[self.idx_bx], 0.0)
        return centre - self.half_width, centre + self.half_width

    @staticmethod
    def distances(x, points):
        """(n_obstacles,) obstacle rows of the state symbol x for the point symbols (3 each)."""
        pos = x[POSITION]
        return ca.vertcat(*[obstacle_distance(pos, points[3 * j:3 * j + 3])
                            for j in range(points.shape[0] // 3)])


def stage_form(config: NmpcConfig) -> StageForm:
    """The StageForm of the OCP for config (its bounds, weights, k, N, dt)."""
    idx = np.array(BOXED_STATES)
    width = np.select([np.isin(idx, [PHI, THETA]), np.isin(idx, range(NX)[RATES]),
                       np.isin(idx, range(NX)[VELOCITY])],
                      [config.euler_max, config.omega_max, config.v_max],
                      config.tracking_error_max)
    return StageForm(
        horizon=config.horizon, dt=config.dt, n_obstacles=config.n_obstacles,
        weight_x=COST_SCALE * np.array(config.q_diag), weight_du=COST_SCALE * np.array(
            config.r_diag), du_max=config.du_max, idx_bx=idx, half_width=width.astype(float),
        centred_on_reference=np.isin(idx, range(NX)[POSITION]),
        soft_bx=np.isin(idx, SOFT_STATES), d_safe=config.d_safe,
        slack_quadratic=COST_SCALE * config.slack_weight_quadratic,
        slack_linear=config.slack_weight_linear)


@dataclass(frozen=True)
class OcpLayout:
    """Stage sizes and index arrays of the decision vector w; packing of the parameters p."""

    horizon: int
    n_obstacles: int

    @property
    def stage_rows(self) -> int:
        """Soft-bound rows per stage 1..N: 6 tracking, 6 velocity, 6 rate, one per obstacle."""
        return 2 * N_SOFT_BOX + self.n_obstacles

    @property
    def stage_slacks(self) -> int:
        """Slacks per stage 1..N: one per soft row pair, one per obstacle point."""
        return N_SOFT_BOX + self.n_obstacles

    def _stage_sizes(self) -> list[tuple[int, int, int]]:
        """(nx, ndu, ns) for each stage 0..N."""
        n, ns = self.horizon, self.stage_slacks
        return [(NX, NU, 0)] + [(NX, NU, ns)] * (n - 1) + [(NX, 0, ns)]

    @property
    def x_index(self) -> np.ndarray:
        """(N+1, 12) positions of x_0..x_N in w."""
        return self._indices[0]

    @property
    def du_index(self) -> np.ndarray:
        """(N, 4) positions of du_0..du_N-1 in w."""
        return self._indices[1]

    @property
    def s_index(self) -> np.ndarray:
        """(N, stage_slacks) positions of s_1..s_N in w."""
        return self._indices[2]

    @property
    def size(self) -> int:
        return sum(sum(s) for s in self._stage_sizes())

    @property
    def n_params(self) -> int:
        return self.horizon * NX + 3 * self.n_obstacles + DISTURBANCE_SIZE

    @staticmethod
    def pack_parameters(x_ref: np.ndarray, obstacles: np.ndarray,
                        disturbance: Optional[np.ndarray] = None) -> np.ndarray:
        """p from x_ref (N, 12), the selected obstacle points (n_obstacles, 3) and the
        disturbance (6: force NED [N], torque FRD [N m]; None = zero, Eq. (5) exactly)."""
        d = np.zeros(DISTURBANCE_SIZE) if disturbance is None else np.asarray(disturbance,
                                                                               dtype=float)
        return np.concatenate([x_ref.reshape(-1), obstacles.reshape(-1), d.reshape(-1)])

    @cached_property
    def _indices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        xi, ui, si = [], [], []
        offset = 0
        for nx, ndu, ns in self._stage_sizes():
            xi.append(np.arange(offset, offset + nx))
            offset += nx
            if ndu:
                ui.append(np.arange(offset, offset + ndu))
                offset += ndu
            if ns:
                si.append(np.arange(offset, offset + ns))
                offset += ns
        return np.array(xi), np.array(ui), np.array(si)

    def hpipm_structure(self) -> dict:
        """The N, nx, nu, ng options of CasADi's hpipm conic for this layout."""
        n, ng = self.horizon, self.stage_rows
        sizes = self._stage_sizes()
        return {'N': n + 1,
                'nx': [NX] * (n + 1) + [0],
                'nu': [ndu + ns for _, ndu, ns in sizes] + [0],
                'ng': [0] + [ng] * n + [0]}


class Ocp:
    """Symbolic OCP with numeric bound templates. Parameters p = [x_ref (N x 12, stages 1..N,
    row by row); obstacle points (n_obstacles x 3, NED, m); disturbance d (6: force NED [N],
    torque FRD [N m]), in every interval's prediction]."""

    def __init__(self, config: NmpcConfig, params: QuadrotorParams) -> None:
        self.config, self.params = config, params
        n, k = config.horizon, config.n_obstacles
        self.layout = OcpLayout(n, k)
        self.n_params = self.layout.n_params
        self.u_eq = params.hover_thrust

        w = ca.SX.sym('w', self.layout.size)
        p = ca.SX.sym('p', self.n_params)
        lay = self.layout
        xs = [w[lay.x_index[i]] for i in range(n + 1)]
        dus = [w[lay.du_index[i]] for i in range(n)]
        ss = [w[lay.s_index[i]] for i in range(n)]          # ss[i] relaxes stage i + 1
        x_ref = [p[i * NX:(i + 1) * NX] for i in range(n)]
        obs = [p[n * NX + 3 * j:n * NX + 3 * j + 3] for j in range(k)]
        dist = p[self.n_params - DISTURBANCE_SIZE:]

        xk, uk = ca.SX.sym('x', NX), ca.SX.sym('du', NU)
        dk = ca.SX.sym('d', DISTURBANCE_SIZE)
        step = dynamics_expression(xk, uk, config, params, dk)
        self.dynamics = ca.Function('F', [xk, uk, dk], [step], ['x', 'du', 'd'], ['x_next'])

        q, r = ca.DM(config.q_diag), ca.DM(config.r_diag)
        tracking = sum(ca.dot(q, (xs[i + 1] - x_ref[i]) ** 2) for i in range(n))
        effort = sum(ca.dot(r, du ** 2) for du in dus)
        slack = sum(config.slack_weight_linear * ca.sum1(s)
                    + config.slack_weight_quadratic * ca.sumsqr(s) for s in ss)
        cost = tracking + effort            # Eq. (9)
        objective = cost + slack            # Eq. (9) + exact penalty

        rows, lbg, ubg, bound_rows = [], [], [], []
        for i in range(n):
            gap = self.dynamics(xs[i], dus[i], dist) - xs[i + 1]
            rows.append(gap)
            lbg += [0.0] * NX
            ubg += [0.0] * NX
            if i > 0:
                bound_rows.append(len(lbg))
                self._stage_rows(xs[i], ss[i - 1], x_ref[i - 1], obs, rows, lbg, ubg)
        bound_rows.append(len(lbg))
        self._stage_rows(xs[n], ss[n - 1], x_ref[n - 1], obs, rows, lbg, ubg)
        g = ca.vertcat(*rows)

        self.w, self.p, self.g, self.objective = w, p, g, objective
        self.lbg, self.ubg = np.array(lbg), np.array(ubg)
        self._bound_rows = bound_rows
        self.lbg, self.ubg, self.lbw, self.ubw = self.bounds()
        self.cost = ca.Function('nmpc_cost', [w, p], [cost], ['w', 'p'], ['cost'])

    # The whole-problem derivatives serve the uncompiled path (sqp_step.py) only; built on first
    # use, they are most of the construction time, which compiled mode does not pay.
    @cached_property
    def hessian(self) -> ca.DM:
        """Gauss-Newton = exact Hessian of the objective (a sum of squares plus linear terms):
        constant; the concave obstacle rows contribute no curvature (keeps the QP convex)."""
        return ca.DM(ca.hessian(self.objective, self.w)[0])

    @cached_property
    def jacobian_sparsity(self) -> ca.Sparsity:
        return ca.jacobian(self.g, self.w).sparsity()

    @cached_property
    def linearization(self) -> ca.Function:
        """(w, p) -> (gradient of the objective, g, dg/dw)."""
        return ca.Function('nmpc_linearization', [self.w, self.p],
                           [ca.gradient(self.objective, self.w), self.g,
                            ca.jacobian(self.g, self.w)],
                           ['w', 'p'], ['grad', 'g', 'jac'])

    def _stage_rows(self, x, s, x_ref, obs, rows, lbg, ubg) -> None:
        """Soft bounds of one stage, one slack per row: |p_i - p_ref,i| <= e_max + s_i,
        |v_i| <= v_max + s_3+i, |omega_i| <= omega_max + s_6+i, ||p - o_j|| >= d_safe - s_9+j."""
        pos = x[POSITION]
        err = pos - x_ref[POSITION]
        for group, value in enumerate((err, x[VELOCITY], x[RATES])):
            sl = s[3 * group:3 * group + 3]
            rows += [value - sl, value + sl]
            lbg += [0.0] * 6        # the numbers: _stage_bounds
            ubg += [0.0] * 6
        for j, o in enumerate(obs):
            rows.append(obstacle_distance(pos, o) + s[N_SOFT_BOX + j])
            lbg.append(0.0)
            ubg.append(0.0)

    def _stage_bounds(self, config: NmpcConfig) -> tuple[list, list]:
        """lbg, ubg of one stage's soft rows (the order of _stage_rows)."""
        lbg, ubg = [], []
        for bound in (config.tracking_error_max, config.v_max, config.omega_max):
            lbg += [-BIG] * 3 + [-bound] * 3
            ubg += [bound] * 3 + [BIG] * 3
        lbg += [config.d_safe] * config.n_obstacles
        ubg += [BIG] * config.n_obstacles
        return lbg, ubg

    def bounds(self, config: Optional[NmpcConfig] = None) -> tuple[np.ndarray, ...]:
        """(lbg, ubg, lbw, ubw) of the OCP for `config` (default: the one it was built
        with); only the numbers change, so a live v_max or d_safe needs no new problem."""
        config = self.config if config is None else config
        lbg, ubg = self.lbg.copy(), self.ubg.copy()
        stage_lo, stage_hi = self._stage_bounds(config)
        for start in self._bound_rows:
            lbg[start:start + len(stage_lo)] = stage_lo
            ubg[start:start + len(stage_hi)] = stage_hi
        lbw, ubw = self._bounds(config)
        return lbg, ubg, lbw, ubw

    def _bounds(self, config: Optional[NmpcConfig] = None) -> tuple[np.ndarray, np.ndarray]:
        """Box bounds of w; x_0's entries are overwritten with x(t0) at each solve."""
        c, lay = self.config if config is None else config, self.layout
        lbw, ubw = np.full(lay.size, -BIG), np.full(lay.size, BIG)
        x_hi = np.full(NX, BIG)
        x_hi[VELOCITY] = 10.0 * c.v_max     # far outside the soft bound: only for scaling
        x_hi[list(HARD_STATES)] = c.euler_max   # hard: keeps theta (and phi) off +-pi/2
        x_hi[RATES] = 10.0 * c.omega_max
        lbw[lay.x_index] = -x_hi
        ubw[lay.x_index] = x_hi
        lbw[lay.du_index] = -c.du_max
        ubw[lay.du_index] = c.du_max
        lbw[lay.s_index] = 0.0
        ubw[lay.s_index] = SLACK_MAX
        return lbw, ubw

    def nlp(self) -> dict:
        """{'x', 'p', 'f', 'g'} of the same OCP for nlpsol (baselines, sqpmethod)."""
        return {'x': self.w, 'p': self.p, 'f': self.objective, 'g': self.g}


def layout_header() -> str:
    """nmpc_qp_layout.h: the constants and the state layout of this module as the HPIPM driver
    (hpipm_qp.c) includes them, generated at build time so the two cannot drift."""
    soft = ', '.join(str(int(i in SOFT_STATES)) for i in BOXED_STATES)
    lines = [
        '/* Generated by mpc_pkg/ocp.py (layout_header) at build time: do not edit. */',
        '#ifndef NMPC_QP_LAYOUT_H', '#define NMPC_QP_LAYOUT_H',
        f'#define NX {NX}', f'#define NU {NU}',
        f'#define NBX {len(BOXED_STATES)}      /* boxed states */',
        f'#define NSBX {N_SOFT_BOX}     /* of which soft */',
        f'#define MAX_OBS {MAX_OBSTACLES}',
        f'#define DIST_EPS {DIST_EPS!r}',
        f'#define BIG {BIG!r}',
        f'#define COST_SCALE {COST_SCALE!r}',
        f'#define IDX_P0 {range(NX)[POSITION][0]}',
        f'#define IDX_V0 {range(NX)[VELOCITY][0]}',
        f'#define IDX_W0 {range(NX)[RATES][0]}',
        f'#define IDX_PHI {PHI}', f'#define IDX_THETA {THETA}',
        f"static const int IDXBX[NBX] = {{{', '.join(str(i) for i in BOXED_STATES)}}};",
        f'static const int IDXBX_SOFT[NBX] = {{{soft}}};',
        '#endif', '']
    return '\n'.join(lines)
