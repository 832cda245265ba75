"""The node's control step (control_loop.ControlLoop: reference manager, obstacle memory,
NMPC, safety layer) in closed loop with sim_pkg's simulator, no ROS: the failure behaviour of
mpc_pkg/README.md."""
import numpy as np
import pytest

import nmpc_scenarios as sc
from mpc_pkg.control_loop import ControlLoop
from mpc_pkg.nmpc import NmpcController
from mpc_pkg.nmpc_config import NmpcStatus
from mpc_pkg.nmpc_params import NmpcParameters
from core_pkg.model import frames
from core_pkg.model.quadrotor_model import QuadrotorParams
from core_pkg.model.state import POSITION, VELOCITY
from sim_pkg.sim.simulator import QuadrotorSimulator

PARAMS = QuadrotorParams()
HOVER = np.array([0.0, 0.0, 1.0])            # map [m]


@pytest.fixture(scope='module')
def nmpc(nmpc_config):
    return NmpcController(nmpc_config)


def make_loop(nmpc, **values):
    nmpc.reset()
    v = NmpcParameters(**values)
    nmpc.set_bounds(v_max=v.v_max, d_safe=v.d_safe)
    return ControlLoop(v, nmpc)


def hover_sim(position=HOVER):
    return QuadrotorSimulator(PARAMS, sc.open_world(), sc.hover_state(position))


def true_positions(log):
    return frames.ned_to_enu(log.x_true[:, POSITION])


@pytest.mark.parametrize('jump', [10.0, 20.0, 50.0])
def test_odometry_jump_while_hovering_holds_altitude_and_resumes(nmpc, jump):
    """An estimator reset shifts the odometry `jump` m in x for 2 s while hovering at 1 m."""
    loop = make_loop(nmpc)
    sim = hover_sim()
    log = sc.run_control_loop(loop, sim, 200,
                              offset=lambda k: (jump, 0.0, 0.0) if 40 <= k < 80 else (0, 0, 0))
    p = true_positions(log)
    assert log.altitude.min() > 1.0 - 0.5                  # never loses more than 0.5 m
    assert np.all(log.altitude > 0.0)
    assert np.abs(p[:, :2]).max() < 0.5                   # it held where it physically was
    assert log.status[40] == NmpcStatus.ODOM_JUMP          # reported at the jump and back
    assert log.status[80] == NmpcStatus.ODOM_JUMP
    assert sum('ODOM_JUMP' in text for _, text in log.events) == 2
    assert np.all(np.isin(log.status[:40], [NmpcStatus.NO_REFERENCE]))
    assert np.all(log.status[100:] == NmpcStatus.NO_REFERENCE)    # consistent again: resumed
    assert np.all(np.abs(log.thrust - PARAMS.hover_thrust) <= PARAMS.du_max + 1e-9)


def test_odometry_jump_in_spiral_mode_continues_the_helix_where_it_is(nmpc):
    loop = make_loop(nmpc, mode='spiral', spiral_duration=30.0)
    sim = hover_sim((0.0, 0.0, 2.0))
    log = sc.run_control_loop(loop, sim, 300,
                              offset=lambda k: (20.0, 0.0, 0.0) if k >= 100 else (0, 0, 0))
    assert log.status[100] == NmpcStatus.ODOM_JUMP
    assert log.altitude.min() > 1.5
    assert np.all(log.status[150:] == NmpcStatus.OK)
    # after the jump the reference is the helix shifted by the jump (estimate frame)
    err = np.linalg.norm(true_positions(log)[1:] + [20.0, 0.0, 0.0] - log.p_ref, axis=1)
    assert err[250:].max() < 0.6


def test_repeated_solver_failures_hand_over_to_the_hover_hold_failsafe(nmpc, monkeypatch):
    loop = make_loop(nmpc)
    sim = hover_sim()
    real_step = nmpc._step

    class Broken:
        def __call__(self, *args):
            raise RuntimeError('hpipm: forced failure')

        def reset(self):
            pass
    broken = Broken()

    def before(k):
        if k == 20:
            monkeypatch.setattr(nmpc, '_step', broken)
        if k == 220:
            monkeypatch.setattr(nmpc, '_step', real_step)
    sim.state[VELOCITY] = [0.5, 0.0, 0.0]    # moving 0.5 m/s forward at the start
    log = sc.run_control_loop(loop, sim, 260, before_step=before)
    failing = log.status[20:220]
    assert np.all(failing[:2] == NmpcStatus.SOLVER_FAILED_FALLBACK)
    assert np.all(failing[2:] == NmpcStatus.FAILSAFE)
    assert sum('FAILSAFE' in text for _, text in log.events) == 1
    p = true_positions(log)
    hold = p[22]                    # where the failsafe took over (the estimate is true here)
    assert np.linalg.norm(p[120:221] - hold, axis=1).max() < 0.3     # it holds position
    assert log.altitude[20:221].min() > 1.0 - 0.3
    assert np.all(np.abs(log.thrust - PARAMS.hover_thrust) <= PARAMS.du_max + 1e-9)
    assert np.all(log.status[222:] == NmpcStatus.NO_REFERENCE)        # the NMPC is back


def test_nothing_non_finite_is_returned(nmpc):
    loop = make_loop(nmpc)
    x, pos, vel, yaw = sc.estimate(sc.hover_state(HOVER))
    loop.step(x, pos, vel, yaw)
    bad = x.copy()
    bad[VELOCITY] = np.nan
    for _ in range(5):
        out = loop.step(bad, pos, vel, yaw)
        assert np.all(np.isfinite(out.thrust))
        assert out.predicted is None or np.all(np.isfinite(out.predicted))
    assert out.status == NmpcStatus.FAILSAFE
    np.testing.assert_allclose(out.thrust, PARAMS.hover_thrust)


def test_a_planned_path_is_flown_to_goal_reached(nmpc):
    loop = make_loop(nmpc, v_cruise=1.5)
    sim = hover_sim()
    waypoints = np.array([[0.0, 0.0, 1.0], [4.0, 0.0, 1.5], [4.0, 3.0, 1.5]])
    x, pos, vel, _ = sc.estimate(sim.state)
    loop.adopt(loop.reference.prepare_path(waypoints, pos, vel))
    log = sc.run_control_loop(loop, sim, 300)
    assert log.status[-1] == NmpcStatus.GOAL_REACHED
    assert np.linalg.norm(true_positions(log)[-1] - waypoints[-1]) < 0.3


def test_live_cruise_speed_re_times_the_path(nmpc):
    loop = make_loop(nmpc)
    waypoints = np.array([[0.0, 0.0, 1.0], [30.0, 0.0, 1.0]])
    sim = hover_sim()
    x, pos, vel, _ = sc.estimate(sim.state)
    loop.adopt(loop.reference.prepare_path(waypoints, pos, vel))

    def slow_down(k):
        if k == 100:
            loop.set_values(NmpcParameters(v_cruise=0.5))
    log = sc.run_control_loop(loop, sim, 200, before_step=slow_down)
    speed = np.linalg.norm(np.diff(log.p_ref, axis=0), axis=1) / 0.05
    assert speed[60:99].max() == pytest.approx(2.0, abs=0.05)
    assert speed[101:].max() <= 0.5 + 1e-6


def test_a_one_pose_path_away_is_a_goal_flown_smoothed_to_goal_reached(nmpc):
    """A planned_path of one pose 3 m from the vehicle: smoothed from where the vehicle is (a
    straight 3 m segment from it), flown without slack to GOAL_REACHED; the same pose at the
    vehicle is a hold."""
    loop = make_loop(nmpc)
    sim = hover_sim()
    goal = HOVER + [3.0, 0.0, 0.0]
    x, pos, vel, _ = sc.estimate(sim.state)
    prepared = loop.reference.prepare_path(goal[None], pos, vel)
    assert not prepared.is_hold(loop.values.goal_tolerance)
    assert prepared.path.length == pytest.approx(3.0, abs=1e-9)
    assert loop.reference.prepare_path(pos[None], pos, vel).is_hold(
        loop.values.goal_tolerance)
    loop.adopt(prepared)
    log = sc.run_control_loop(loop, sim, 400)
    assert NmpcStatus.SLACK_ACTIVE not in log.status
    assert log.status[-1] == NmpcStatus.GOAL_REACHED
    assert np.linalg.norm(true_positions(log)[-1] - goal) < loop.values.goal_tolerance


def test_take_up_flies_a_path_and_holds_at_a_one_point_path(nmpc):
    """take_up (the node's and the headless runner's): a path of several waypoints is
    adopted (the reference follows it); a path of one point within goal_tolerance of the
    vehicle is a hold at that point, with zero reference velocity."""
    loop = make_loop(nmpc)
    here, v0 = np.array([0.0, 0.0, 2.0]), np.zeros(3)
    path = np.array([[0.0, 0.0, 2.0], [6.0, 0.0, 2.0]])
    prepared = loop.path_preparer(here, v0)(path)
    assert not loop.take_up(prepared)
    assert loop.reference.prepared is prepared
    np.testing.assert_allclose(prepared.goal, [6.0, 0.0, 2.0])
    ref = loop.reference.step(here)
    assert ref.status == NmpcStatus.OK and ref.positions[-1, 0] > here[0]
    target = here + [0.5 * loop.values.goal_tolerance, 0.0, 0.0]
    assert loop.take_up(loop.path_preparer(here, v0)(target[None]))
    ref = loop.reference.step(here)
    np.testing.assert_array_equal(ref.positions, np.tile(target, (len(ref.positions), 1)))
    np.testing.assert_array_equal(ref.velocities, 0.0)


def test_path_preparer_smooths_around_the_known_obstacles(nmpc):
    """The preparer checks the smoothed corners against the obstacles known when it was made:
    a corner whose Bézier cut would pass within d_safe of a known point is cut less (the smoothed
    path stays farther from the point than without the check)."""
    loop = make_loop(nmpc)
    here, v0 = np.array([0.0, 0.0, 2.0]), np.zeros(3)
    corner = np.array([[0.0, 0.0, 2.0], [8.0, 0.0, 2.0], [8.0, 8.0, 2.0]])
    free = loop.path_preparer(here, v0)(corner)
    obstacle = np.array([[6.9, 1.1, 2.0]])        # inside the corner, near the cut
    loop.obstacles.add_known(obstacle)
    checked = loop.path_preparer(here, v0)(corner)

    def clearance(prepared):
        return np.min(np.linalg.norm(prepared.path.points - obstacle, axis=1))
    assert clearance(checked) > clearance(free)


def test_obstacle_memory_known_is_the_thinned_union_of_every_cloud():
    """add_known appends only the points of new voxels: after any sequence of clouds (map,
    overlapping sensed clouds, repeats) `known` is exactly thin(vstack(all clouds)) at
    resolution / 2, points and order; the sensed cloud is the newest one thinned."""
    from mpc_pkg.tracking import ObstacleMemory, thin
    rng = np.random.default_rng(11)
    memory = ObstacleMemory(0.3, 0.25)
    clouds = [rng.uniform(-5.0, 5.0, (400, 3)), rng.uniform(0.0, 8.0, (300, 3))]
    clouds.append(np.vstack([clouds[0][:50], rng.uniform(-1.0, 1.0, (200, 3))]))
    clouds.append(clouds[1])                           # a repeated cloud adds nothing
    for i, cloud in enumerate(clouds):
        if i == 0:
            memory.add_known(cloud)
        else:
            memory.add_sensed(cloud)
        want = thin(np.vstack(clouds[:i + 1]), 0.125)
        np.testing.assert_array_equal(memory.known, want)
    np.testing.assert_array_equal(memory.sensed, thin(clouds[-1], 0.3))
    voxels = np.floor(memory.known / 0.125)
    assert len(np.unique(voxels, axis=0)) == len(voxels)       # one point per voxel
    far = np.array([[1e6, 0.0, 0.0], [1e6 + 0.01, 0.0, 0.0]])   # beyond the packed keys
    memory.add_known(far)
    np.testing.assert_array_equal(memory.known[-1], far[0])
    np.testing.assert_array_equal(memory.known, thin(np.vstack(clouds + [far]), 0.125))
