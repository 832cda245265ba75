"""The planner's map upkeep and replanning policy (replanner.Replanner) without ROS: the faults
of the issue "Safe off the happy path" (no map, empty map, outliers, enclosed goals, the ground)
and the order independence of the result."""
from dataclasses import replace

import numpy as np
import pytest

from planner_pkg.planner_params import PlannerParameters
from planner_pkg.replanner import Code, Replanner, plan_on_cloud
from core_pkg.geometry.segment_check import path_free

START, GOAL = np.array([0.0, 0.0, 2.0]), np.array([20.0, 15.0, 6.0])


def sphere_points(centre, radius, spacing=0.2):
    """Surface points of a sphere (a closed shell, as map_cloud describes obstacles)."""
    n = int(4 * np.pi * radius ** 2 / spacing ** 2)
    i = np.arange(n) + 0.5
    phi, theta = np.arccos(1 - 2 * i / n), np.pi * (1 + 5 ** 0.5) * i
    d = np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], 1)
    return np.asarray(centre) + radius * d


def wall_points(x, y_range, z_range, spacing=0.2):
    ys, zs = np.arange(*y_range, spacing), np.arange(*z_range, spacing)
    yy, zz = np.meshgrid(ys, zs)
    return np.stack([np.full(yy.size, x), yy.ravel(), zz.ravel()], 1)


def paper_points():
    from sim_pkg.sim.worlds import load_world
    return load_world('paper_obstacles').surface_points(0.25)


def dense(waypoints, n=100):
    return np.vstack([a + np.linspace(0, 1, n)[:, None] * (b - a)
                      for a, b in zip(waypoints[:-1], waypoints[1:])])


def test_no_map_waits_instead_of_a_straight_line_through_obstacles():
    r = Replanner()
    r.set_position(START)
    r.set_goal(GOAL)
    out = r.step()
    assert [o.code for o in out] == [Code.WAITING_FOR_MAP]
    assert r.step() == []                          # reported once, no path meanwhile
    r.add_map_points(paper_points())
    out = r.step()
    assert out[0].code == Code.SUCCESS and out[0].waypoints is not None
    from sim_pkg.sim.worlds import load_world
    assert load_world('paper_obstacles').signed_distance(dense(out[0].waypoints)).min() > 0.5


def test_plan_without_map_plans_in_unknown_space():
    r = Replanner(PlannerParameters(plan_without_map=True))
    r.set_position(START)
    r.set_goal(GOAL)
    assert r.step()[0].code == Code.SUCCESS


@pytest.mark.parametrize('cloud', [np.zeros((0, 3)), np.full((5, 3), np.nan)])
def test_empty_map_is_a_map_and_the_volume_grows_to_hold_far_goals(cloud):
    goal = np.array([60.0, -40.0, 8.0])          # far beyond start +- 5 m
    r = Replanner()
    r.add_map_points(cloud)
    r.set_position(START)
    r.set_goal(goal)
    out = r.step()
    assert out[0].code == Code.SUCCESS, out[0].message
    assert np.allclose(out[0].waypoints[[0, -1]], [START, goal])
    # a later goal outside the current box grows it, keeping what is known
    r.set_goal([-50.0, 70.0, 3.0])
    assert r.step()[0].code == Code.SUCCESS


def test_result_does_not_depend_on_the_order_of_map_odometry_and_goal():
    points = paper_points()
    a = Replanner()
    a.add_map_points(points)
    a.step()
    a.set_position(START)
    a.step()
    a.set_goal(GOAL)
    path_a = a.step()[-1].waypoints
    b = Replanner()
    b.set_position(START)
    b.step()
    b.set_goal(GOAL)
    assert b.step()[0].code == Code.WAITING_FOR_MAP
    b.add_map_points(points[::-1])
    path_b = b.step()[-1].waypoints
    assert path_a is not None and np.array_equal(path_a, path_b)


@pytest.mark.parametrize('outlier', [1e4, 1e6])
def test_far_outlier_is_dropped_and_the_grid_stays_bounded(outlier):
    params = PlannerParameters()
    points = np.vstack([paper_points(), [[outlier, 0.0, 3.0]]])
    r = Replanner(params)
    r.add_map_points(points)
    r.set_position(START)
    r.set_goal(GOAL)
    assert r.step()[0].code == Code.SUCCESS
    assert r.dropped_points == 1
    assert r.map.cell_count < 200 * 200 * 100          # the world's size, not the outlier's


def test_outlier_within_max_extent_is_bounded_by_max_cells():
    params = PlannerParameters(max_cells=3_000_000)
    points = np.vstack([paper_points(), [[1500.0, 1500.0, 3.0]]])
    r = Replanner(params)
    r.add_map_points(points)
    r.set_position(START)
    r.set_goal(GOAL)
    out = r.step()
    assert out[0].code == Code.SUCCESS, out[0].message
    assert r.map.cell_count <= params.max_cells
    assert r.dropped_points >= 1


def test_plan_on_cloud_refuses_bad_overrides():
    with pytest.raises(ValueError, match='d_safe must be >= 0'):
        plan_on_cloud(np.zeros((0, 3)), START, GOAL, d_safe=-1.0)


def test_goal_beyond_max_extent_is_refused():
    r = Replanner()
    assert r.set_goal([5000.0, 0.0, 3.0]).code == Code.GOAL_INVALID


def test_enclosed_goal_is_no_path_from_the_flood_fill_not_the_time_limit():
    shell = sphere_points([15.0, 10.0, 6.0], 4.0)
    out = plan_on_cloud(shell, START, [15.0, 10.0, 6.0], time_limit=30.0)
    assert out.code == Code.NO_PATH
    assert 'closed pocket' in out.message and 'goal' in out.message
    # the start walled in: the same, reported for the start
    out = plan_on_cloud(shell, [15.0, 10.0, 6.0], [0.0, 0.0, 2.0], time_limit=30.0)
    assert out.code == Code.NO_PATH and 'start' in out.message


def test_open_shell_is_still_planned_into():
    shell = sphere_points([15.0, 10.0, 6.0], 4.0)
    shell = shell[shell[:, 0] > 12.0]                 # a bowl open towards -x, 3 m wide mouth
    out = plan_on_cloud(shell, START, [15.0, 10.0, 6.0])
    assert out.ok, out.message


def test_ground_is_an_obstacle_inflated_by_d_safe():
    wall = wall_points(10.0, (-15.0, 15.0), (1.6, 12.0))    # a gap of 1.6 m under the wall
    out = plan_on_cloud(wall, [0.0, 0.0, 2.0], [20.0, 0.0, 2.0])
    assert out.ok, out.message
    assert dense(out.waypoints)[:, 2].min() >= 1.0 - 1e-9    # over the wall, not under it
    off = plan_on_cloud(wall, [0.0, 0.0, 2.0], [20.0, 0.0, 2.0], ground_is_obstacle=False)
    assert dense(off.waypoints)[:, 2].min() < 1.0            # the old behaviour: under it


def test_min_altitude_and_snapping_a_low_goal():
    out = plan_on_cloud(np.zeros((0, 3)), START, [20.0, 0.0, 0.8], min_altitude=2.0)
    assert out.code == Code.SUCCESS_SNAPPED and out.waypoints[-1, 2] >= 2.0
    out = plan_on_cloud(np.zeros((0, 3)), START, [20.0, 0.0, 0.3], snap_radius=0.0)
    assert out.code == Code.GOAL_INVALID


def test_paper_obstacles_plan_exists_with_the_ground_clearance():
    out = plan_on_cloud(paper_points(), START, GOAL)
    assert out.code == Code.SUCCESS
    assert dense(out.waypoints)[:, 2].min() >= 1.0 - 1e-9
    assert path_free(out.grid, out.waypoints)


def test_d_safe_change_reinflates_and_replans_the_active_goal():
    # a wall-time limit a loaded machine cannot hit (A* on paper_obstacles at d_safe 1.5 took
    # over the default 3 s beside a hog): the change of algorithm is what is checked
    r = Replanner(replace(PlannerParameters(), time_limit=60.0))
    r.add_map_points(paper_points())
    r.set_position(START)
    r.set_goal(GOAL)
    first = r.step()[0]
    r.set_params(replace(r.params, d_safe=1.5))
    second = r.step()
    assert len(second) == 1 and second[0].ok
    from sim_pkg.sim.worlds import load_world
    world = load_world('paper_obstacles')
    clear = [world.signed_distance(dense(o.waypoints)).min() for o in (first, second[0])]
    assert clear[1] > clear[0] and clear[1] > 1.5 - 0.25 * np.sqrt(3)
    r.set_params(replace(r.params, algorithm='a_star'))
    third = r.step()
    assert third[0].ok and third[0].result.algorithm == 'a_star'
    r.set_params(replace(r.params, snap_radius=0.5))        # not a reason to replan
    assert r.step() == []


def test_sensed_obstacle_on_the_path_replans():
    r = Replanner()
    r.add_map_points(np.zeros((0, 3)))
    r.set_position(START)
    r.set_goal([30.0, 0.0, 2.0])
    assert r.step()[0].ok
    r.add_sensed_points(wall_points(15.0, (-3.0, 3.0), (0.0, 5.0)), START)
    out = r.step()
    assert [o.code for o in out] == [Code.PATH_BLOCKED, Code.SUCCESS]
    assert r.map.path_free(out[1].waypoints)
    r.add_sensed_points(wall_points(25.0, (10.0, 12.0), (0.0, 3.0)), START)  # off the path
    assert r.step() == []


def test_sensed_clouds_do_not_grow_the_map_for_ever():
    """The automatic box is aligned to the coarsest lattice: aligning a box that is already
    aligned must not move it (it grew by one lattice step per cloud, to 2.3e7 cells in 16 s)."""
    from planner_pkg.planner_params import PlannerParameters
    from planner_pkg.replanner import Replanner
    from sim_pkg.sim.worlds import load_world
    world = load_world('paper_obstacles')
    r = Replanner(PlannerParameters())
    r.add_map_points(world.surface_points(0.25))
    r.set_position(world.start)
    r.set_goal(world.goal)
    assert r.step()[0].ok
    cells = r.map.cell_count
    for k in range(5):
        position = world.start + [2.0 * k, 1.5 * k, 0.5 * k]
        r.add_sensed_points(world.points_within(position, 10.0, 0.25), position)
        r.set_position(position)
        r.step()
    assert r.map.cell_count == cells



def test_take_step_inputs_blocks_the_path_and_replans_from_the_step_position():
    """A lockstep step's inputs (the node's and the headless runner's order): a cloud that
    blocks the path, then the step's position; the next step() reports PATH_BLOCKED and plans
    from that position, not from where the cloud was sensed."""
    r = Replanner(PlannerParameters())
    r.add_map_points(np.zeros((0, 3)))
    r.set_position(START)
    r.set_goal(GOAL)
    first = r.step()[0]
    assert first.ok and len(first.waypoints) == 2          # empty map: the straight line
    here = np.array([2.0, 1.5, 2.4])
    wall = wall_points(10.0, (-10.0, 30.0), (0.0, 9.0))    # across the line at x = 10
    r.take_step_inputs([(50_000_000, wall, START)], here)
    np.testing.assert_array_equal(r.position, here)
    assert not path_free(r.inflated(), first.waypoints)
    out = r.step()
    assert [o.code for o in out] == [Code.PATH_BLOCKED, Code.SUCCESS]
    np.testing.assert_allclose(out[1].waypoints[0], here)
    np.testing.assert_allclose(out[1].waypoints[-1], GOAL)
    assert path_free(r.inflated(), out[1].waypoints)
