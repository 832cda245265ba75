"""Campaign scoring: the Wilson interval against Newcombe's published examples, and a flight's
scores against what its records say, computed here by hand."""
import numpy as np
import pytest

from campaign_pkg.scoring import summarise, wilson_interval, worst


@pytest.mark.parametrize('k, n, low, high', [
    # Newcombe (1998), Stat. Med. 17:857, Table I, method 3 (Wilson score, 95 %)
    (81, 263, 0.2553, 0.3662), (15, 148, 0.0624, 0.1605), (0, 20, 0.0, 0.1611),
    (1, 29, 0.0061, 0.1718)])
def test_wilson_interval_is_newcombes(k, n, low, high):
    got = wilson_interval(k, n)
    assert got == pytest.approx((low, high), abs=6e-5)


def test_wilson_interval_without_flights_says_nothing():
    assert wilson_interval(0, 0) == (0.0, 1.0)


def _record(i, outcome='ok', success=True, clearance=2.0):
    scores = None if outcome != 'ok' else {
        'success': success, 'goal_reached': success, 'collisions': 0 if success else 3,
        'min_clearance': clearance, 'tracking_p95': 0.1, 'sim_time': 10.0, 'wall_time': 0.5}
    return {'id': i, 'outcome': outcome, 'error': '', 'spec': None, 'scores': scores}


def test_summary_counts_not_flown_flights_as_failures_and_orders_the_worst():
    records = ([_record(i) for i in range(6)] + [_record(6, success=False, clearance=0.1),
                                                 _record(7, 'crashed'), _record(8, 'hung')])
    s = summarise(records)
    assert (s['flights'], s['successes'], s['collision_flights'], s['goal_missed']) == (9, 6, 1, 1)
    assert s['outcomes'] == {'ok': 7, 'crashed': 1, 'hung': 1}
    assert s['wilson95'] == wilson_interval(6, 9)
    assert s['sim_per_wall'] == pytest.approx(70.0 / 3.5)
    assert [r['id'] for r in worst(records, 4)][:3] == [7, 8, 6]
    assert np.isfinite(s['min_clearance_p5'])
