"""NMPC core, one solve at a time, on both solver paths (conftest.nmpc_config)."""
import math

import numpy as np
import pytest

from mpc_pkg.nmpc import NmpcController, keep_slots, nearest_points
from mpc_pkg.nmpc_config import NmpcConfig, NmpcStatus
from core_pkg.model.quadrotor_model import QuadrotorParams
from core_pkg.model.state import POSITION, PSI, THETA

PARAMS = QuadrotorParams()
U_EQ = PARAMS.mass * PARAMS.gravity / 4.0
N = 25


@pytest.fixture(scope='module')
def controller(nmpc_config):
    return NmpcController(nmpc_config, PARAMS)


@pytest.fixture
def ctl(controller):
    controller.reset()
    yield controller
    controller.reset()


def hover_state(position=(1.0, -2.0, -3.0), psi=0.3):
    x = np.zeros(12)
    x[POSITION] = position
    x[PSI] = psi
    return x


def assert_thrust_valid(result):
    assert result.thrust.shape == (4,) and np.all(np.isfinite(result.thrust))
    assert np.all(result.thrust >= U_EQ - 1.96 - 1e-12)
    assert np.all(result.thrust <= U_EQ + 1.96 + 1e-12)
    np.testing.assert_allclose(result.thrust, U_EQ + result.du, atol=1e-12)
    for value in (result.cost, result.max_slack, result.solve_time_ms):
        assert math.isfinite(value)
    assert np.all(np.isfinite(result.predicted_states))


def test_hover_reference_gives_hover_thrust(ctl):
    x0 = hover_state()
    result = ctl.solve(x0, np.tile(x0, (N, 1)))
    assert result.status == NmpcStatus.OK, result.message
    np.testing.assert_allclose(result.thrust, [U_EQ] * 4, atol=1e-6)
    np.testing.assert_allclose(result.du, 0.0, atol=1e-6)
    assert result.predicted_states.shape == (N + 1, 12)
    np.testing.assert_allclose(result.predicted_states, np.tile(x0, (N + 1, 1)), atol=1e-5)
    assert result.max_slack < 1e-3 and result.cost < 1e-8


def test_reference_above_commands_climb(ctl):
    # NED: z up is negative; a reference 1 m above must raise every rotor's thrust first.
    x0 = hover_state()
    ref = np.tile(x0, (N, 1))
    ref[:, 2] -= 1.0
    result = ctl.solve(x0, ref)
    assert result.status == NmpcStatus.OK
    assert np.all(result.du > 0.1)
    assert result.predicted_states[-1, 2] < x0[2] - 0.3
    assert_thrust_valid(result)


def test_yaw_reference_across_the_wrap_is_the_short_way(ctl):
    # psi = pi - 0.05 and a reference 0.1 rad further, written wrapped (-pi + 0.05) or not:
    # the same plan, turning +0.1 rad, never the 2 pi - 0.1 the other way round.
    x0 = hover_state(psi=math.pi - 0.05)
    plans = []
    for psi_ref in (-math.pi + 0.05, math.pi + 0.05, math.pi + 0.05 + 4 * math.pi):
        ctl.reset()
        ref = np.tile(x0, (N, 1))
        ref[:, PSI] = psi_ref
        plans.append(ctl.solve(x0, ref))
    for other in plans[1:]:
        np.testing.assert_allclose(other.du, plans[0].du, atol=1e-7)
    psi_plan = plans[0].predicted_states[:, PSI]
    # (yaw authority is small: gamma = 2.17 mm, so the plan turns slowly but the right way)
    assert np.all(np.diff(psi_plan) > 0.0) and np.all(psi_plan < x0[PSI] + 0.1)
    # yaw torque tau3 = c(-F1 + F2 - F3 + F4) > 0 turns psi positive
    du = plans[0].du
    assert -du[0] + du[1] - du[2] + du[3] > 0.0


def test_warm_start_follows_a_wrapped_state(ctl):
    # The simulator wraps psi to [-pi, pi): the warm start must follow it, not fight it.
    x0 = hover_state(psi=math.pi - 0.01)
    ref = np.tile(x0, (N, 1))
    ctl.solve(x0, ref)
    x1 = x0.copy()
    x1[PSI] = -math.pi + 0.01                  # wrapped: 0.02 rad past the reference pi - 0.01
    ref1 = np.tile(x1, (N, 1))
    ref1[:, PSI] = math.pi - 0.01
    guess = ctl._warm_start(x1)              # the shifted plan, moved next to the new psi
    assert np.all(np.abs(guess[ctl._x_idx[:, PSI]] - x1[PSI]) < 0.1)
    result = ctl.solve(x1, ref1)
    assert result.status == NmpcStatus.OK
    assert abs(result.predicted_states[-1, 8] - x1[PSI]) < 0.1
    assert np.all(np.abs(result.du) < 0.5)


def test_start_inside_safety_distance_takes_the_slack(ctl):
    x0 = hover_state()
    obstacle = x0[POSITION] + np.array([0.5, 0.0, 0.0])    # 0.5 m < d_safe = 1 m
    result = ctl.solve(x0, np.tile(x0, (N, 1)), obstacle[None, :])
    assert result.status == NmpcStatus.SLACK_ACTIVE
    assert result.max_slack > 1e-3 and 'relaxed' in result.message
    assert_thrust_valid(result)
    # it backs away from the point
    assert result.predicted_states[-1, 0] < x0[0] - 0.05


def test_feasible_obstacle_leaves_slack_zero(ctl):
    x0 = hover_state()
    far = x0[POSITION] + np.array([[3.0, 0.0, 0.0], [0.0, -2.0, 0.0]])
    result = ctl.solve(x0, np.tile(x0, (N, 1)), far)
    assert result.status == NmpcStatus.OK
    assert result.max_slack < 1e-4
    np.testing.assert_allclose(result.du, 0.0, atol=1e-5)


def test_nearest_obstacle_points_are_used():
    x0 = hover_state()
    rng = np.random.default_rng(1)
    cloud = x0[POSITION] + rng.uniform(-6.0, 6.0, size=(300, 3))
    cloud = np.vstack([cloud, [[np.nan, 0.0, 0.0]]])       # non-finite points are dropped
    chosen = nearest_points(x0[POSITION], cloud, 8)
    dist = np.sort(np.linalg.norm(cloud[:-1] - x0[POSITION], axis=1))
    np.testing.assert_allclose(np.sort(np.linalg.norm(chosen - x0[POSITION], axis=1)), dist[:8])
    padded = nearest_points(x0[POSITION], cloud[:3], 8)
    assert np.all(np.linalg.norm(padded[3:] - x0[POSITION], axis=1) > 100.0)


def test_obstacle_points_keep_their_qp_rows_from_step_to_step():
    """A point selected again stays in its row (its multipliers warm-start that row); a new
    point takes the freed row of the nearest departed point; the set is unchanged."""
    previous = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [5.0, 0.0, 0.0], [9.0, 0.0, 0.0]])
    # nearest_points' order is arbitrary: the same set shuffled, then two points replaced
    shuffled = previous[[3, 1, 0, 2]]
    np.testing.assert_array_equal(keep_slots(previous, shuffled), previous)
    current = np.array([[9.0, 0.0, 0.0], [5.2, 0.0, 0.0], [0.0, 0.0, 0.0], [1.1, 0.0, 0.0]])
    out = keep_slots(previous, current)
    np.testing.assert_array_equal(out, [[0.0, 0.0, 0.0], [1.1, 0.0, 0.0], [5.2, 0.0, 0.0],
                                        [9.0, 0.0, 0.0]])
    assert keep_slots(None, current) is current


def test_wrong_shapes_raise(ctl):
    x0 = hover_state()
    with pytest.raises(ValueError):
        ctl.solve(x0[:11], np.tile(x0, (N, 1)))
    with pytest.raises(ValueError):
        ctl.solve(x0, np.tile(x0, (N - 1, 1)))
    with pytest.raises(ValueError):
        ctl.solve(x0, np.tile(x0, (N, 1)), np.zeros((5, 2)))


@pytest.mark.parametrize('where', ['x0', 'x_ref'])
def test_non_finite_input_falls_back_to_previous_plan(ctl, where):
    x0 = hover_state()
    ref = np.tile(x0, (N, 1))
    ref[:, 2] -= 1.0
    first = ctl.solve(x0, ref)
    assert first.status == NmpcStatus.OK
    planned_second_input = ctl._plan[ctl._du_idx[1]].copy()
    x_bad, ref_bad = x0.copy(), ref.copy()
    if where == 'x0':
        x_bad[4] = np.nan
    else:
        ref_bad[7, 0] = np.inf
    result = ctl.solve(x_bad, ref_bad)
    assert result.status == NmpcStatus.SOLVER_FAILED_FALLBACK
    assert where in result.message
    assert_thrust_valid(result)
    # the shifted previous plan: its second input
    np.testing.assert_allclose(result.du, planned_second_input)
    assert np.linalg.norm(result.du - first.du) > 1e-6


def test_solver_exception_falls_back_and_recovers(ctl, monkeypatch):
    x0 = hover_state()
    ref = np.tile(x0, (N, 1))
    ref[:, 0] += 1.0
    ctl.solve(x0, ref)
    good_step = ctl._step

    def broken(*args):
        raise RuntimeError('Error in Function::call for nmpc_sqp_step\nconic process failed')
    monkeypatch.setattr(ctl, '_step', broken)
    result = ctl.solve(x0, ref)
    assert result.status == NmpcStatus.SOLVER_FAILED_FALLBACK
    assert 'conic process failed' in result.message
    assert_thrust_valid(result)
    monkeypatch.setattr(ctl, '_step', good_step)
    assert ctl.solve(x0, ref).status == NmpcStatus.OK


def test_nan_solution_falls_back_then_hovers_when_plan_used_up(ctl, monkeypatch):
    x0 = hover_state()
    ref = np.tile(x0, (N, 1))
    ref[:, 1] += 1.0
    ctl.solve(x0, ref)
    good_step = ctl._step

    def nan_step(*args):
        out = list(good_step(*args))
        out[0] = out[0] * np.nan
        return out
    monkeypatch.setattr(ctl, '_step', nan_step)
    results = [ctl.solve(x0, ref) for _ in range(N + 2)]
    assert all(r.status == NmpcStatus.SOLVER_FAILED_FALLBACK for r in results)
    for r in results:
        assert_thrust_valid(r)
    assert 'non-finite solution' in results[0].message
    np.testing.assert_allclose(results[-1].du, 0.0)          # plan used up: hover
    assert 'hover' in results[-1].message


def test_infeasible_qp_is_a_solver_failure(ctl):
    # theta beyond the hard Euler bound (1.2 rad) cannot be brought back within one interval:
    # the QP is infeasible, hpipm fails, and the controller falls back instead of raising.
    x0 = hover_state()
    x0[THETA] = 1.45
    result = ctl.solve(x0, np.tile(hover_state(), (N, 1)))
    assert result.status == NmpcStatus.SOLVER_FAILED_FALLBACK
    assert 'QP solver failed' in result.message
    np.testing.assert_allclose(result.du, 0.0)                # no plan yet: hover
    assert_thrust_valid(result)


def test_without_previous_plan_the_fallback_is_hover(ctl):
    x0 = hover_state()
    x0[0] = np.nan
    result = ctl.solve(x0, np.tile(hover_state(), (N, 1)))
    assert result.status == NmpcStatus.SOLVER_FAILED_FALLBACK
    np.testing.assert_allclose(result.thrust, U_EQ)
    assert_thrust_valid(result)


@pytest.mark.parametrize('bad', [dict(horizon=0), dict(dt=-0.1), dict(q_diag=(1.0,) * 11),
                                 dict(r_diag=(0.0,) * 4), dict(euler_max=1.6),
                                 dict(hpipm_mode='fast'), dict(d_safe=math.nan),
                                 dict(n_obstacles=65)])
def test_invalid_config_is_rejected(bad):
    with pytest.raises(ValueError):
        NmpcConfig(**bad)
