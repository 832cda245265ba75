"""Compiled mode (generated stage Jacobians + our HPIPM driver) against the uncompiled path
(CasADi's VM and its own hpipm interface): the same QP steps, and the disk cache."""
import shutil
import subprocess
import sys

import numpy as np
import pytest

from mpc_pkg import codegen
from mpc_pkg.nmpc import NmpcController
from mpc_pkg.nmpc_config import NmpcConfig, NmpcStatus
from core_pkg.model.state import POSITION, THETA

pytestmark = pytest.mark.skipif(shutil.which('gcc') is None, reason='compiled mode needs gcc')

# Both QPs solved far tighter than in flight (and in a mode that checks every residual, not only
# complementarity as speed_abs does), so the two interior-point paths must agree.
TIGHT = dict(hpipm_tolerance=1e-10, hpipm_iter_max=200, hpipm_mode='balance')


def problem(n):
    x0 = np.zeros(12)
    x0[2] = -2.0
    x0[3] = 1.0                               # moving forward at 1 m/s
    ref = np.tile(x0, (n, 1))
    ref[:, 0] += np.linspace(0.5, 4.0, n)
    ref[:, 1] += 0.5
    # one point on the reference line (its row binds: a non-zero multiplier), one far away
    obstacles = np.array([[1.6, 0.6, -2.0], [0.0, 1.5, -2.5], [9.0, 9.0, 9.0]])
    return x0, ref, obstacles


@pytest.mark.parametrize('size', [dict(horizon=4, n_obstacles=2), dict()])
def test_compiled_driver_takes_the_same_steps_as_casadis_hpipm(tmp_path, size):
    compiled = NmpcController(NmpcConfig(cache_dir=str(tmp_path), **TIGHT, **size))
    plain = NmpcController(NmpcConfig(compiled=False, **TIGHT, **size))
    x0, ref, obstacles = problem(compiled.config.horizon)
    for _ in range(4):                       # includes warm-started solves
        a, b = compiled.solve(x0, ref, obstacles), plain.solve(x0, ref, obstacles)
        assert a.status == b.status
        np.testing.assert_allclose(a.du, b.du, atol=1e-6)
        np.testing.assert_allclose(a.predicted_states, b.predicted_states, atol=1e-6)
        np.testing.assert_allclose(compiled._plan, plain._plan, atol=1e-6)    # slacks too
        assert a.cost == pytest.approx(b.cost, rel=1e-6)
        assert a.max_slack == pytest.approx(b.max_slack, abs=1e-6)
        x0 = a.predicted_states[1]
        ref = np.vstack([ref[1:], ref[-1]])


def test_slack_rows_match_when_the_start_is_inside_d_safe(tmp_path):
    """Each soft row has its own slack: the violated obstacle rows and nothing else."""
    compiled = NmpcController(NmpcConfig(cache_dir=str(tmp_path), **TIGHT))
    plain = NmpcController(NmpcConfig(compiled=False, **TIGHT))
    x0 = np.zeros(12)
    x0[2] = -3.0
    near = x0[POSITION] + np.array([[0.4, 0.0, 0.0], [0.0, 0.6, 0.0]])
    ref = np.tile(x0, (25, 1))
    a, b = compiled.solve(x0, ref, near), plain.solve(x0, ref, near)
    assert a.status == b.status == NmpcStatus.SLACK_ACTIVE
    np.testing.assert_allclose(compiled._plan, plain._plan, atol=1e-6)
    slacks = compiled._plan[compiled.layout.s_index]          # (N, 9 + k)
    assert np.all(slacks[:, :9] < 1e-6)                       # p, v, omega rows: none needed
    assert slacks[0, 9] > 0.4 and slacks[0, 10] > 0.2         # both points are too close


def test_infeasible_qp_fails_cleanly_and_the_next_solve_recovers(tmp_path):
    ctl = NmpcController(NmpcConfig(cache_dir=str(tmp_path)))
    x0, ref, obstacles = problem(25)
    assert ctl.solve(x0, ref, obstacles).status == NmpcStatus.OK
    tilted = x0.copy()
    tilted[THETA] = 1.45                         # beyond the hard Euler bound: infeasible QP
    failed = ctl.solve(tilted, ref, obstacles)
    assert failed.status == NmpcStatus.SOLVER_FAILED_FALLBACK
    assert 'QP solver failed: hpipm' in failed.message
    assert np.all(np.isfinite(failed.thrust))
    # the failed QP's multipliers are not used as a warm start: the next QP solves
    assert ctl.solve(x0, ref, obstacles).status == NmpcStatus.OK


def test_cache_is_reused_and_keyed_by_what_defines_the_code(tmp_path):
    first = NmpcController(NmpcConfig(cache_dir=str(tmp_path), horizon=4))
    assert first.compiled_now
    assert len(list(tmp_path.glob('nmpc_stage_jacobians_*.so'))) == 1
    assert len(list(tmp_path.glob('nmpc_hpipm_qp_*.so'))) == 1
    again = NmpcController(NmpcConfig(cache_dir=str(tmp_path), horizon=4))
    assert not again.compiled_now                    # warm cache: loaded, not rebuilt
    # d_safe and the weights are data of the driver: no new code
    assert not NmpcController(NmpcConfig(cache_dir=str(tmp_path), horizon=4, d_safe=0.8,
                                         q_diag=(2.0,) * 12)).compiled_now
    # another interval length is another model discretisation: new Jacobians, same driver
    assert NmpcController(NmpcConfig(cache_dir=str(tmp_path), horizon=4, dt=0.04)).compiled_now
    assert len(list(tmp_path.glob('nmpc_stage_jacobians_*.so'))) == 2
    assert len(list(tmp_path.glob('nmpc_hpipm_qp_*.so'))) == 1


def test_a_corrupt_cached_library_is_rebuilt(tmp_path):
    # built in another process: a library this process has loaded stays mapped, and truncating
    # it here would crash the process, not test the cache
    build = ('from mpc_pkg.nmpc import NmpcController; from mpc_pkg.nmpc_config import NmpcConfig; '
             f'NmpcController(NmpcConfig(cache_dir={str(tmp_path)!r}, horizon=4))')
    subprocess.run([sys.executable, '-c', build], check=True, capture_output=True)
    libraries = sorted(tmp_path.glob('nmpc_*.so'))
    assert len(libraries) == 2
    for so in libraries:
        so.write_bytes(so.read_bytes()[:100])             # truncated, e.g. by a full disk
    again = NmpcController(NmpcConfig(cache_dir=str(tmp_path), horizon=4))
    assert again.compiled_now
    x0, ref, obstacles = problem(4)
    fresh = NmpcController(NmpcConfig(cache_dir=str(tmp_path / 'fresh'), horizon=4))
    a, b = again.solve(x0, ref, obstacles), fresh.solve(x0, ref, obstacles)
    assert a.status == b.status != NmpcStatus.SOLVER_FAILED_FALLBACK
    np.testing.assert_array_equal(a.du, b.du)


def test_cache_key_covers_settings_and_sources(tmp_path):
    src = tmp_path / 'model.py'
    src.write_text('a = 1\n')
    key = codegen.cache_key({'horizon': 25}, [str(src)])
    assert key == codegen.cache_key({'horizon': 25}, [str(src)])
    assert key != codegen.cache_key({'horizon': 24}, [str(src)])
    src.write_text('a = 2\n')
    assert key != codegen.cache_key({'horizon': 25}, [str(src)])


def resolve_iterations(tmp_path, warm_mu):
    """IPM iterations of re-solving, warm-started, the QP the controller has just solved, and
    the two steps of the applied input (the solve and the re-solve)."""
    ctl = NmpcController(NmpcConfig(cache_dir=str(tmp_path), sqp_iterations=1,
                                    hpipm_warm_mu=warm_mu))
    x0, ref, obstacles = problem(25)
    ctl.solve(x0, ref, obstacles)
    step = ctl._step
    x, du, first = step._x - step._dx, step._du - step._ddu, step._ddu[0].copy()
    step._x[:], step._du[:] = x, du                 # the same QP, around the same iterate
    assert step._lib.nmpc_qp_solve(*step._args) == 0
    return int(step._info[0]), first, step._ddu[0].copy()


def test_a_warm_start_at_the_solution_needs_one_or_two_iterations(tmp_path):
    """The warm start keeps the last solution's multipliers (each pair at lambda t >= warm_mu):
    re-solving the same QP converges at once to the same step. HPIPM's own warm start clips
    lambda at 0.1, which puts the obstacle rows' far upper bounds (t ~ BIG) at lambda t ~ 1e3
    and needs the iterations of a fresh start."""
    iterations, first, again = resolve_iterations(tmp_path, 0.1)
    assert iterations <= 2
    np.testing.assert_allclose(again, first, atol=0.05)    # the QP tolerance (1e-2) apart
    assert resolve_iterations(tmp_path, 0.0)[0] > iterations
    with pytest.raises(ValueError, match='hpipm_warm_mu'):   # speed_abs would take no step
        NmpcConfig(hpipm_warm_mu=5e-3)
