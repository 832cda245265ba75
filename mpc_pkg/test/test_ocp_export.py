"""The stage-wise export of the OCP (ocp.stage_form), which the acados baseline
(benchmarks/acados_baseline.py) builds its OCP from: dimensions, cost and bounds must be those
of the whole-problem Ocp that our solvers use (the benchmark checks the converged plans of both
sides agree; this checks the shared export without acados)."""
import casadi as ca
import numpy as np

from mpc_pkg.nmpc_config import NmpcConfig
from mpc_pkg.ocp import (BIG, BOXED_STATES, N_SOFT_BOX, NU, NX, Ocp, dynamics_expression,
                         stage_form)
from core_pkg.model.quadrotor_model import QuadrotorParams
from core_pkg.model.state import PHI, THETA

CONFIG = NmpcConfig(horizon=6, n_obstacles=3, q_diag=(1.0, 2.0, 3.0) + (0.5,) * 9,
                    r_diag=(1.0, 2.0, 3.0, 4.0), v_max=4.0, d_safe=0.8,
                    slack_weight_linear=7.0, slack_weight_quadratic=11.0, compiled=False)


def test_dimensions_and_box_bounds_are_the_configs():
    form = stage_form(CONFIG)
    assert (form.horizon, form.n_obstacles, form.dt) == (6, 3, CONFIG.dt)
    assert form.n_soft == Ocp(CONFIG, QuadrotorParams()).layout.stage_slacks == N_SOFT_BOX + 3
    assert tuple(form.idx_bx) == BOXED_STATES
    ref = np.arange(NX, dtype=float)
    lo, hi = form.box(ref)
    expected = {0: (0.0, 2.5), 1: (1.0, 2.5), 2: (2.0, 2.5), 3: (0.0, 4.0), 4: (0.0, 4.0),
                5: (0.0, 4.0), PHI: (0.0, 1.2), THETA: (0.0, 1.2), 9: (0.0, 2.0),
                10: (0.0, 2.0), 11: (0.0, 2.0)}
    for row, state in enumerate(form.idx_bx):
        centre, width = expected[state]
        assert (lo[row], hi[row]) == (centre - width, centre + width), state
        assert form.soft_bx[row] == (state not in (PHI, THETA))


def test_cost_is_the_ocp_objective():
    """1/2 y'Wy + 1/2 Z s^2 + z s summed over the stages equals Ocp's objective (Eq. (9) and
    the exact penalty) at random points."""
    ocp = Ocp(CONFIG, QuadrotorParams())
    form = stage_form(CONFIG)
    lay = ocp.layout
    objective = ca.Function('f', [ocp.w, ocp.p], [ocp.objective])
    rng = np.random.default_rng(3)
    for _ in range(3):
        w = rng.normal(size=lay.size)
        w[lay.s_index] = np.abs(w[lay.s_index])
        x_ref = rng.normal(size=(CONFIG.horizon, NX))
        p = lay.pack_parameters(x_ref, rng.normal(size=(3, 3)))
        x, du, s = w[lay.x_index], w[lay.du_index], w[lay.s_index]
        staged = (0.5 * np.sum(form.weight_x * (x[1:] - x_ref) ** 2)
                  + 0.5 * np.sum(form.weight_du * du ** 2)
                  + np.sum(0.5 * form.slack_quadratic * s ** 2 + form.slack_linear * s))
        assert np.isclose(float(objective(w, p)), staged, rtol=1e-12)


def test_obstacle_rows_and_dynamics_are_the_ocps():
    """The obstacle rows of a stage (soft, d_safe <= row <= BIG) and F(x, du) are the Ocp's:
    Ocp's row is distance + slack >= d_safe, evaluated here at zero slack."""
    ocp = Ocp(CONFIG, QuadrotorParams())
    form = stage_form(CONFIG)
    lay = ocp.layout
    rng = np.random.default_rng(5)
    x, pts = rng.normal(size=NX), rng.normal(size=9)
    xs, ps = ca.SX.sym('x', NX), ca.SX.sym('o', 9)
    rows = ca.Function('h', [xs, ps], [form.distances(xs, ps)])(x, pts).full().ravel()
    w = np.zeros(lay.size)
    w[lay.x_index] = x
    p = lay.pack_parameters(np.zeros((CONFIG.horizon, NX)), pts.reshape(3, 3))
    g = ca.Function('g', [ocp.w, ocp.p], [ocp.g])(w, p).full().ravel()
    start = ocp._bound_rows[0] + 2 * N_SOFT_BOX      # stage 1's obstacle rows
    np.testing.assert_allclose(rows, g[start:start + 3], rtol=1e-14)
    assert np.all(ocp.lbg[start:start + 3] == form.d_safe)
    assert np.all(ocp.ubg[start:start + 3] == BIG)
    du = rng.normal(size=NU)
    us = ca.SX.sym('du', NU)
    f = ca.Function('F', [xs, us], [dynamics_expression(xs, us, CONFIG, QuadrotorParams())])
    np.testing.assert_array_equal(f(x, du).full(), ocp.dynamics(x, du, np.zeros(6)).full())


def test_benchmark_skips_acados_without_its_venv(monkeypatch, tmp_path):
    """Without .venv-acados the benchmark names the script that makes it and runs the rest."""
    import benchmark_nmpc
    monkeypatch.setattr(benchmark_nmpc, 'ACADOS_VENV', tmp_path / 'missing')
    with np.testing.assert_raises_regex(FileNotFoundError, 'setup_acados.sh'):
        benchmark_nmpc.AcadosProcess()
