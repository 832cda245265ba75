"""The planner's health policy: result levels and dropped map points."""
from planner_pkg.planner_health import RESULT_LEVELS, PlannerHealth
from planner_pkg.outcome import Code
from core_pkg.health import ERROR, OK, WARN


def test_every_code_has_a_level():
    assert set(RESULT_LEVELS) == set(Code)


def test_planner_policy():
    h = PlannerHealth()
    assert h.checks(None, 'no goal yet', 0) == []
    assert h.checks(Code.SUCCESS, '6 waypoints', 0) == []
    assert h.checks(Code.NO_PATH, 'no path', 0) == [(ERROR, 'NO_PATH: no path')]
    assert h.checks(Code.GOAL_INVALID, 'in an obstacle', 5) == [
        (WARN, 'GOAL_INVALID: in an obstacle'),
        (WARN, '5 map points dropped since the last report')]
    assert h.checks(Code.SUCCESS, 'ok', 5) == []
    values = dict(PlannerHealth.values(None, 'idle', 120, 5, 2))
    assert values == {'result': 'NO_GOAL', 'result_message': 'idle', 'map_occupied_voxels': 120,
                      'map_dropped_points': 5, 'path_count': 2}
    assert RESULT_LEVELS[Code.SUCCESS_SNAPPED] == OK
