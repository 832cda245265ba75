"""FlyTo's state machine (flight.FlightTask), the Replanner's hold and one-off query, the
lifecycle manager's schema: the cores behind the fly_to action, compute_path_to_pose
and the lifecycle bring-up; their constants mirror msgs_pkg's FlyTo.action and MpcStatus.msg."""
import re
from pathlib import Path

import numpy as np
import pytest

from planner_pkg import flight
from planner_pkg.flight import FlightTask, Phase, Result
from planner_pkg.lifecycle_params import LifecycleManagerParameters
from planner_pkg.planner_params import PlannerParameters
from planner_pkg.replanner import Code, Replanner
from core_pkg import schema

PKG = Path(__file__).resolve().parents[1]
MSGS = PKG.parent / 'msgs_pkg'
PATH = np.array([[0.0, 0.0, 2.0], [4.0, 0.0, 2.0], [4.0, 3.0, 2.0]])


def constants(text: str) -> dict:
    return {n: int(v) for n, v in re.findall(r'^uint8 (\w+) = (\d+)', text, re.M)}


def test_codes_match_the_action_and_the_controller_status():
    result, feedback = (MSGS / 'action' / 'FlyTo.action').read_text().split('---')[1:]
    assert constants(result) == {c.name: int(c) for c in Result}
    assert constants(feedback) == {c.name: int(c) for c in Phase}
    mpc = constants((MSGS / 'msg' / 'MpcStatus.msg').read_text())
    assert mpc['GOAL_REACHED'] == flight.CONTROLLER_GOAL_REACHED
    assert mpc['FAILSAFE'] == flight.CONTROLLER_FAILSAFE


def flying_task():
    task = FlightTask(PATH[-1], 'a_star')
    assert task.on_outcome(Code.SUCCESS, 'old goal', PATH, None) is None   # not applied yet
    assert task.phase == Phase.WAITING and task.path is None
    assert not task.goal_applied(np.array([9.0, 9.0, 9.0]))               # another goal
    assert task.goal_applied(PATH[-1].copy())
    assert task.on_outcome(Code.SUCCESS, 'planned', PATH, PATH[0]) is None
    assert task.phase == Phase.PLANNING
    task.on_active_goal(np.array([1.0, 1.0, 1.0]), 100)                   # another path's end
    assert task.phase == Phase.PLANNING
    task.on_active_goal(PATH[-1], 100)
    assert task.phase == Phase.FLYING
    return task


def test_a_task_is_reached_only_by_a_status_after_its_path_was_taken_up():
    task = flying_task()
    stale = task.on_controller(flight.CONTROLLER_GOAL_REACHED, '', 100, PATH[-1])
    assert stale is None and not task.done        # stamped with the take-up: an older status
    assert task.on_controller(0, 'ok', 150, PATH[1]) is None
    ending = task.on_controller(flight.CONTROLLER_GOAL_REACHED, '', 200,
                                PATH[-1] + [0.0, 0.1, 0.0])
    assert ending.code == Result.REACHED and ending.position_error == pytest.approx(0.1)
    assert task.on_controller(flight.CONTROLLER_FAILSAFE, '', 300, PATH[-1]) is None   # ended


@pytest.mark.parametrize('code, result', [(Code.NO_PATH, Result.NO_PATH),
                                          (Code.START_INVALID, Result.NO_PATH),
                                          (Code.EMPTY_MAP, Result.NO_PATH),
                                          (Code.GOAL_INVALID, Result.GOAL_INVALID),
                                          (Code.INVALID_INPUT, Result.GOAL_INVALID)])
def test_planner_failures_end_the_task(code, result):
    task = FlightTask(PATH[-1])
    task.goal_applied(PATH[-1])
    ending = task.on_outcome(code, 'why', None, PATH[0])
    assert ending.code == result and ending.message == 'why'
    assert ending.position_error == pytest.approx(5.0)


def test_blocked_replans_and_failsafe():
    task = flying_task()
    assert task.on_outcome(Code.PATH_BLOCKED, 'blocked', None, PATH[1]) is None
    assert task.phase == Phase.REPLANNING
    assert task.on_outcome(Code.SUCCESS, 'replanned', PATH, PATH[1]) is None
    assert task.phase == Phase.PLANNING and task.taken_up_ns is None
    task.on_active_goal(PATH[-1], 400)
    ending = task.on_controller(flight.CONTROLLER_FAILSAFE, 'solver', 450, PATH[1])
    assert ending.code == Result.FAILSAFE and 'solver' in ending.message


def test_progress_is_the_distance_along_the_path_and_the_reference_time_left():
    task = flying_task()
    here = np.array([2.0, 0.3, 2.0])                  # beside the first segment, 2 m along
    times = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    points = np.array([[0.0, 0.0, 2.0], [1.0, 0.0, 2.0], [2.0, 0.0, 2.0], [4.0, 0.0, 2.0],
                       [4.0, 3.0, 2.0]])
    p = task.progress(here, (times, points))
    assert p.phase == Phase.FLYING
    assert p.distance_remaining == pytest.approx(2.0 + 3.0)
    assert p.time_remaining == pytest.approx(2.0)      # nearest reference sample at t = 2 s
    other = (times, points + 10.0)                     # a trajectory of another path
    assert task.progress(here, other).time_remaining == flight.UNKNOWN


def replanner_on_a_wall():
    r = Replanner(PlannerParameters())
    wall = np.array([[5.0, y, z] for y in np.arange(-3, 3, 0.2) for z in np.arange(0, 5, 0.2)])
    r.add_map_points(wall)
    r.set_position(np.array([0.0, 0.0, 2.0]))
    return r


def test_hold_drops_the_goal_and_returns_the_current_point():
    r = replanner_on_a_wall()
    assert r.set_goal(np.array([10.0, 0.0, 2.0]), 'lazy_theta_star') is None
    [planned] = r.step()
    assert planned.ok and r.path is not None
    r.set_position(np.array([1.0, 0.5, 2.0]))
    hold = r.hold()
    assert hold.code == Code.SUCCESS and np.array_equal(hold.waypoints, [[1.0, 0.5, 2.0]])
    assert r.goal is None and r.path is None and r.step() == []   # no replans of the old goal


def test_plan_query_leaves_the_flight_untouched():
    r = replanner_on_a_wall()
    r.set_goal(np.array([10.0, 0.0, 2.0]))
    [planned] = r.step()
    state = (r.goal.copy(), r.path.copy(), r.map)
    far = r.plan_query(np.array([0.0, 0.0, 2.0]), np.array([30.0, 20.0, 3.0]), 'a_star')
    assert far.ok and np.allclose(far.waypoints[-1], [30.0, 20.0, 3.0])
    assert np.array_equal(r.goal, state[0]) and np.array_equal(r.path, state[1])
    assert r.map is state[2]                          # the box grown for the query is dropped
    assert r.step() == []                             # nothing to replan
    assert r.plan_query(np.array([np.nan, 0, 0]), np.ones(3)).code == Code.INVALID_INPUT
    assert r.plan_query(np.zeros(3), np.array([5000.0, 0, 0])).code == Code.GOAL_INVALID


def test_lifecycle_manager_readme_table():
    text = (PKG / 'README.md').read_text()
    assert schema.readme_differences(LifecycleManagerParameters, text,
                                     'lifecycle_manager') == []
