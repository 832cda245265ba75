"""The NMPC optimal control problem of Eq. (9)-(10) as CasADi functions, multiple shooting.

Model frames (NED world, FRD body); the prediction model is ``sim_pkg.model.quadrotor_model.rk4_step``
on the symbolic backend, so Eq. (5) is written once, in sim_pkg.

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

import casadi as ca
import numpy as np

from mpc_pkg.nmpc_config import NmpcConfig
from sim_pkg.model.quadrotor_model import (INPUT_SIZE, STATE_SIZE, QuadrotorParams, casadi_backend,
                                     rk4_step)

NX, NU = STATE_SIZE, INPUT_SIZE
N_SOFT_BOX = 9     # soft rows on the state per stage: tracking error, velocity, body rates
# One-sided rows and free variables get this finite bound: hpipm boxes every variable and an
# infinite bound would become its 'inf' (1e8), which hurts the interior-point scaling.
BIG = 1.0e4
SLACK_MAX = 1.0e3
# Regularises ||p - o|| at p = o (keeps the Jacobian finite) [m^2].
DIST_EPS = 1.0e-6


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
        return self.horizon * NX + 3 * self.n_obstacles

    @staticmethod
    def pack_parameters(x_ref: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
        """p from x_ref (N, 12) and the selected obstacle points (n_obstacles, 3)."""
        return np.concatenate([x_ref.reshape(-1), obstacles.reshape(-1)])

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
    row by row); obstacle points (n_obstacles x 3, NED, m)]."""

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

        xk, uk = ca.SX.sym('x', NX), ca.SX.sym('du', NU)
        step = rk4_step(xk, self.u_eq + uk, config.dt, params, config.rk4_steps, casadi_backend())
        self.dynamics = ca.Function('F', [xk, uk], [step], ['x', 'du'], ['x_next'])

        q, r = ca.DM(config.q_diag), ca.DM(config.r_diag)
        tracking = sum(ca.dot(q, (xs[i + 1] - x_ref[i]) ** 2) for i in range(n))
        effort = sum(ca.dot(r, du ** 2) for du in dus)
        slack = sum(config.slack_weight_linear * ca.sum1(s)
                    + config.slack_weight_quadratic * ca.sumsqr(s) for s in ss)
        cost = tracking + effort            # Eq. (9)
        objective = cost + slack            # Eq. (9) + exact penalty

        rows, lbg, ubg = [], [], []
        for i in range(n):
            gap = self.dynamics(xs[i], dus[i]) - xs[i + 1]
            rows.append(gap)
            lbg += [0.0] * NX
            ubg += [0.0] * NX
            if i > 0:
                self._stage_rows(xs[i], ss[i - 1], x_ref[i - 1], obs, rows, lbg, ubg)
        self._stage_rows(xs[n], ss[n - 1], x_ref[n - 1], obs, rows, lbg, ubg)
        g = ca.vertcat(*rows)

        self.w, self.p, self.g, self.objective = w, p, g, objective
        self.lbg, self.ubg = np.array(lbg), np.array(ubg)
        self.lbw, self.ubw = self._bounds()
        self.cost = ca.Function('nmpc_cost', [w, p], [cost], ['w', 'p'], ['cost'])

    # The whole-problem derivatives serve the uncompiled path (sqp_step.py) only; built on first
    # use, they are most of the construction time (0.5 s), which compiled mode does not pay.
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
        c = self.config
        pos, vel, rate = x[0:3], x[3:6], x[9:12]
        err = pos - x_ref[0:3]
        for group, (value, bound) in enumerate(((err, c.tracking_error_max), (vel, c.v_max),
                                                (rate, c.omega_max))):
            sl = s[3 * group:3 * group + 3]
            rows += [value - sl, value + sl]
            lbg += [-BIG] * 3 + [-bound] * 3
            ubg += [bound] * 3 + [BIG] * 3
        for j, o in enumerate(obs):
            rows.append(ca.sqrt(ca.sumsqr(pos - o) + DIST_EPS) + s[N_SOFT_BOX + j])
            lbg.append(c.d_safe)
            ubg.append(BIG)

    def _bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Box bounds of w; x_0's entries are overwritten with x(t0) at each solve."""
        c, lay = self.config, self.layout
        lbw, ubw = np.full(lay.size, -BIG), np.full(lay.size, BIG)
        x_hi = np.full(NX, BIG)
        x_hi[3:6] = 10.0 * c.v_max          # far outside the soft bound: only for scaling
        x_hi[6:8] = c.euler_max             # hard: keeps theta (and phi) away from +-pi/2
        x_hi[9:12] = 10.0 * c.omega_max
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
