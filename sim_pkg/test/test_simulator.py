"""Simulator core: command validation and clamping, clearance/collision, never a NaN state."""
import math

import numpy as np
import pytest

from core_pkg.model.quadrotor_model import QuadrotorParams
from core_pkg.model.state import PHI, PSI
from sim_pkg.sim.simulator import QuadrotorSimulator, wrap_angle
from sim_pkg.sim.worlds import builtin_world_names, load_world

P = QuadrotorParams()


def make_sim(world='empty', position_ned=(0.0, 0.0, -2.0)):
    x0 = np.zeros(12)
    x0[0:3] = position_ned
    return QuadrotorSimulator(P, load_world(world), x0)


def test_default_thrust_bound_is_table1():
    assert make_sim().thrust_max == pytest.approx(0.8 * 9.81 / 4 + 1.96)


@pytest.mark.parametrize('bad', [
    [float('nan'), 1.0, 1.0, 1.0], [1.0, float('inf'), 1.0, 1.0], [1.0, 1.0, 1.0, -float('inf')],
    [1.0, 2.0, 3.0], [1.0] * 5, [],
])
def test_bad_commands_are_rejected_and_state_stays_finite(bad):
    sim = make_sim()
    assert sim.set_command([2.5, 2.5, 2.5, 2.5])
    assert not sim.set_command(bad)
    assert sim.command == pytest.approx([2.5] * 4)          # last valid command held
    assert sim.counters.rejected_commands == 1
    for _ in range(40):
        sim.set_command(bad)
        sim.step()
    assert np.all(np.isfinite(sim.state))
    assert sim.counters.rejected_commands == 41


def test_commands_are_clamped_to_zero_and_fmax():
    sim = make_sim()
    assert sim.set_command([-3.0, 100.0, 1.0, 3.0])
    assert sim.command == pytest.approx([0.0, sim.thrust_max, 1.0, 3.0])
    assert sim.counters.clamped_commands == 1
    assert sim.set_command([1.0, 1.0, 1.0, 1.0])
    assert sim.counters.clamped_commands == 1


def test_extreme_commands_never_give_nan():
    """Full differential thrust flips the vehicle through the Euler singularity: the state stays
    finite."""
    sim = make_sim()
    rng = np.random.default_rng(0)
    for _ in range(400):
        sim.set_command(rng.choice([0.0, 1e6], size=4))
        sim.step()
        assert np.all(np.isfinite(sim.state))
        assert -math.pi <= sim.state[PSI] < math.pi and -math.pi <= sim.state[PHI] < math.pi


def test_clearance_and_collision_against_true_geometry():
    world = load_world('paper_obstacles')
    probe = world.surface_points(0.5)[0]                     # a point on an obstacle surface, ENU
    x0 = np.zeros(12)
    x0[0:3] = [probe[1], probe[0], -probe[2]]               # ENU -> NED by hand
    sim = QuadrotorSimulator(P, world, x0, vehicle_radius=0.25)
    assert sim.clearance == pytest.approx(0.0, abs=1e-6)
    assert sim.in_collision
    sim.step()
    assert sim.counters.collisions == 1
    free = make_sim('paper_obstacles', position_ned=(-12.0, -12.0, -14.0))   # far from all
    assert free.clearance > 10.0 and not free.in_collision


def test_the_ground_is_an_obstacle_by_default():
    low = make_sim('empty', position_ned=(0.0, 0.0, -0.2))           # 0.2 m above ground
    assert low.clearance == pytest.approx(0.2) and low.in_collision
    above = make_sim('paper_obstacles', position_ned=(-5.0, -5.0, -1.0))
    assert above.clearance == pytest.approx(1.0)                     # ground nearer than obstacles
    x0 = np.zeros(12)
    x0[0:3] = (0.0, 0.0, -0.2)
    off = QuadrotorSimulator(P, load_world('empty'), x0, ground_is_obstacle=False)
    assert off.clearance == float('inf') and not off.in_collision
    low.set_command([0.0] * 4)                                       # falls through the ground
    for _ in range(10):
        low.step()
    assert low.clearance < 0.0 and low.counters.collisions == 10


@pytest.mark.parametrize('name', builtin_world_names())
def test_builtin_world_starts_are_above_ground_and_free(name):
    world = load_world(name)
    start = world.start
    x0 = np.zeros(12)
    x0[0:3] = [start[1], start[0], -start[2]]
    sim = QuadrotorSimulator(P, world, x0)
    assert start[2] >= 1.0 and not sim.in_collision and sim.clearance >= 1.0


def test_wrap_angle():
    assert wrap_angle(math.pi) == pytest.approx(-math.pi)
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(0.3) == pytest.approx(0.3)


def test_invalid_construction():
    with pytest.raises(ValueError):
        QuadrotorSimulator(P, load_world('empty'), np.full(12, np.nan))
    with pytest.raises(ValueError):
        QuadrotorSimulator(P, load_world('empty'), np.zeros(12), dt=0.0)
