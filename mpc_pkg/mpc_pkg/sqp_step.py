"""One Gauss-Newton SQP iteration of the OCP as a single CasADi function with CasADi's hpipm
interface inside: the uncompiled path (no compiler needed; compiled mode uses hpipm_qp.py, which
solves the same QP, as the tests check).

A whole iteration in one function means one call from Python per iteration. The QP is in the
step dw, around the current iterate w:
    min 1/2 dw' H dw + grad' dw
    s.t. lbg - g(w) <= J(w) dw <= ubg - g(w),  lbw - w <= dw <= ubw - w
with H the constant Hessian of the objective (Gauss-Newton: no constraint curvature).
"""
from __future__ import annotations

import casadi as ca

from mpc_pkg.nmpc_config import NmpcConfig
from mpc_pkg.ocp import DISTURBANCE_SIZE, NX, Ocp


def hpipm_options(config: NmpcConfig, ocp: Ocp) -> dict:
    """Options of CasADi's hpipm conic: the OCP structure (stage sizes) and the IPM settings."""
    opts = dict(ocp.layout.hpipm_structure())
    tol = config.hpipm_tolerance
    opts['hpipm'] = {'mode': config.hpipm_mode, 'iter_max': config.hpipm_iter_max,
                     'mu0': config.hpipm_mu0,
                     'res_g_max': tol, 'res_b_max': tol, 'res_d_max': tol, 'res_m_max': tol}
    # A failed QP raises (uncompiled) or makes the generated function return an error (compiled):
    # both reach the controller as an exception, its SOLVER_FAILED_FALLBACK path.
    opts['error_on_fail'] = True
    return opts


def build_sqp_step(config: NmpcConfig, ocp: Ocp) -> ca.Function:
    """nmpc_sqp_step(w, x0, p, lbg, ubg, lbw, ubw) -> (w_next, step_inf, cost, max_slack,
    x_extend, lam_g).

    x0: measured state (12, NED/FRD) fixed as x_0 by its box. lbg .. ubw: the bounds of
    Ocp.bounds() (inputs, so that live v_max / d_safe need no rebuild; x_0's box entries of
    lbw, ubw are replaced by x0). step_inf: max |d du_0| [N], the step of the applied input
    (for the early exit of several iterations). cost: Eq. (9) at w_next. max_slack: largest s
    at w_next.
    x_extend: F(x_N, du_N-1) at w_next, the terminal state of the next warm start.
    lam_g: QP multipliers of g; unused, but CasADi 3.8.2's hpipm writes them without checking for
    a null output, so the output must exist.
    """
    qp = ca.conic('nmpc_qp', 'hpipm',
                  {'h': ocp.hessian.sparsity(), 'a': ocp.jacobian_sparsity},
                  hpipm_options(config, ocp))
    nw = ocp.layout.size
    w = ca.MX.sym('w', nw)
    x0 = ca.MX.sym('x0', NX)
    p = ca.MX.sym('p', ocp.n_params)
    lbg, ubg = ca.MX.sym('lbg', ocp.lbg.size), ca.MX.sym('ubg', ocp.ubg.size)
    lbw_in, ubw_in = ca.MX.sym('lbw', nw), ca.MX.sym('ubw', nw)
    lbw = ca.vertcat(x0, lbw_in[NX:])     # x_0 is the first stage block of w
    ubw = ca.vertcat(x0, ubw_in[NX:])
    grad, g, jac = ocp.linearization(w, p)
    sol = qp(h=ocp.hessian, g=grad, a=jac,
             lba=lbg - g, uba=ubg - g, lbx=lbw - w, ubx=ubw - w)
    dw = sol['x']
    w_next = w + dw
    lay = ocp.layout
    slack = w_next[lay.s_index.reshape(-1).tolist()]
    x_extend = ocp.dynamics(w_next[lay.x_index[-1].tolist()], w_next[lay.du_index[-1].tolist()],
                            p[ocp.n_params - DISTURBANCE_SIZE:])
    return ca.Function('nmpc_sqp_step', [w, x0, p, lbg, ubg, lbw_in, ubw_in],
                       [w_next, ca.mmax(ca.fabs(dw[lay.du_index[0].tolist()])),
                        ocp.cost(w_next, p), ca.mmax(slack),
                        x_extend, sol['lam_a']],
                       ['w', 'x0', 'p', 'lbg', 'ubg', 'lbw', 'ubw'],
                       ['w_next', 'step_inf', 'cost', 'max_slack', 'x_extend', 'lam_g'])
