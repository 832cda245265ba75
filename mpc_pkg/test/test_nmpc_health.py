"""The NMPC's health policy: solve-time percentiles and their thresholds, status levels,
slack / fallback / failsafe counts."""
from mpc_pkg.nmpc_config import NmpcStatus
from mpc_pkg.nmpc_health import (STATUS_LEVELS, WARMUP_SOLVES, NmpcHealth,
                                  solve_time_thresholds)
from core_pkg.health import ERROR, WARN


def test_every_status_has_a_level():
    assert set(STATUS_LEVELS) == set(NmpcStatus)


def test_solve_time_thresholds_follow_dt():
    t = solve_time_thresholds(0.05)
    assert (t.warn, t.error) == (25.0, 50.0)


def test_nmpc_policy():
    h = NmpcHealth(dt=0.05)
    assert h.checks(0, '') == []
    for _ in range(WARMUP_SOLVES):                # left out of the window
        h.step(NmpcStatus.OK, 1000.0, True)
    assert len(h.solve_ms) == 0
    for k in range(1, 101):                       # 1..100 ms
        h.step(NmpcStatus.OK, float(k) * 0.2, True)
    values = dict(h.values(0))
    assert (values['solve_time_p50_ms'], values['solve_time_p95_ms'],
            values['solve_time_p99_ms'], values['solve_time_max_ms']) == (10.0, 19.0, 19.8, 20.0)
    assert values['steps'] == 100 + WARMUP_SOLVES and values['status'] == 'OK'
    assert h.checks(0, '') == []
    h.step(NmpcStatus.SLACK_ACTIVE, 30.0, True)
    h.step(NmpcStatus.SLACK_ACTIVE, 30.0, True)   # p99 of 102 values: 30 ms > 25 ms
    assert h.checks(0, 'slack 0.2 m') == [
        (WARN, 'SLACK_ACTIVE: slack 0.2 m'), (WARN, 'solve time p99 30 ms > 25 ms'),
        (WARN, '2 slack steps since the last report')]
    h.step(NmpcStatus.FAILSAFE, 0.0, False)        # the hover law flew: no solve time
    assert h.checks(3, '') == [(ERROR, 'FAILSAFE'), (WARN, 'solve time p99 30 ms > 25 ms'),
                               (WARN, '1 failsafe steps since the last report'),
                               (WARN, '3 sync timeouts since the last report')]
    assert dict(h.values(3))['failsafe_steps'] == 1 and len(h.solve_ms) == 102


def test_disturbance_values_and_bound_warning():
    h = NmpcHealth(dt=0.05)
    h.disturbance(True, (0.5, -1.0, 0.0), (0.0, 0.0, 0.01), False, 2)
    values = dict(h.values(0))
    assert values['disturbance_estimation'] is True
    assert (values['disturbance_force_x'], values['disturbance_force_y'],
            values['disturbance_torque_z'], values['estimator_resets']) == (0.5, -1.0, 0.01, 2)
    assert h.checks(0, '') == []
    h.disturbance(True, (3.924, 0.0, 0.0), (0.0, 0.0, 0.0), True, 2)
    assert h.checks(0, '') == [(WARN, 'disturbance estimate at its bound')]
    h.step(NmpcStatus.STALE_INPUT, 0.0, False)      # the odometry-loss failsafe flew
    assert (WARN, '1 stale steps since the last report') in h.checks(0, 'odometry lost')
