"""World events: the obstacle moves at the step the event names, and the sensors, the clearance
and the collisions see the moved world; malformed events are refused naming the entry."""
import numpy as np
import pytest

from core_pkg.model import frames
from core_pkg.model.quadrotor_model import QuadrotorParams
from sim_pkg.sim.sensors.range_sensor import RangeSensor, SensorConfig
from sim_pkg.sim.simulator import QuadrotorSimulator
from sim_pkg.sim.worlds import Box, Cylinder, Sphere, VoxelSet, World
from sim_pkg.sim.worlds.events import WorldEvents, moved, parse_world_events

DT = 0.05


def hover_state(position):
    return frames.ros_to_model_state(np.asarray(position, float), np.array([0, 0, 0, 1.0]),
                                     np.zeros(3), np.zeros(3))


def test_moved_primitives_are_translated_copies():
    assert moved(Box((1, 2, 3), (1, 1, 1), 0.3), (1, 0, -1)) == Box((2, 2, 2), (1, 1, 1), 0.3)
    assert moved(Sphere((0, 0, 1), 2.0), (0, 3, 0)) == Sphere((0, 3, 1), 2.0)
    assert moved(Cylinder((1, 1), 0.5, 0, 4), (1, 2, 3)) == Cylinder((2, 3), 0.5, 3, 7)


def test_event_moves_the_box_at_the_step_it_names():
    box = Box((5.0, 0.0, 2.0), (1.0, 4.0, 4.0))
    world = World('w', [-20, -20, 0], [20, 20, 20], (Sphere((0, 9, 2), 1.0), box))
    events = WorldEvents(parse_world_events((1.0, 1, 0.0, 6.0, 0.0), world))
    sim = QuadrotorSimulator(QuadrotorParams(), world, hover_state([0, 0, 2]), dt=DT,
                             ground_is_obstacle=False)
    lidar = RangeSensor(SensorConfig('lidar', r_det=10.0, lidar_channels=1,
                                     lidar_horizontal_samples=4))
    before = world.points_within(np.array([0.0, 0.0, 2.0]), 10.0, 0.25)   # fills the caches
    assert np.any(np.abs(box.signed_distance(before)) < 1e-9)
    seen, clearance = {}, {}
    for k in range(1, 31):
        # the node's order: events due at t_k, then the step to t_k (clearance), then the cloud
        events.apply_due(world, k * DT)
        sim.step()
        seen[k] = lidar.scan(world, sim.state, k).ranges[0]       # ray along +x
        clearance[k] = sim.clearance
    assert seen[19] == pytest.approx(4.5, abs=1e-3)    # the box face, until t = 0.95 s
    assert np.isinf(seen[20]) and np.isinf(seen[30])   # at t = 1.00 s it is gone
    assert clearance[19] == pytest.approx(4.5, abs=1e-3)
    assert clearance[20] > 4.9                          # now the sphere / the moved box
    assert world.obstacles[1] == Box((5.0, 6.0, 2.0), (1.0, 4.0, 4.0)) and not events.pending
    # the surface model's cache follows the move too
    pts = world.points_within(np.array([0.0, 0.0, 2.0]), 10.0, 0.25)
    assert not np.any((np.abs(box.signed_distance(pts)) < 1e-9) & (pts[:, 1] < 3.9))
    assert np.any(np.abs(world.obstacles[1].signed_distance(pts)) < 1e-9)


def test_bad_events_are_refused_naming_the_entry():
    occ = np.zeros((2, 2, 2), dtype=bool)
    world = World('w', [0, 0, 0], [9, 9, 9], (Box((1, 1, 1), (1, 1, 1)), VoxelSet(occ, 1.0)))
    for values, reason in (((1.0, 0, 0, 0), '5 numbers per event'),
                           ((1.0, 2, 0, 0, 0), 'obstacle 2 does not exist'),
                           ((1.0, 1, 0, 0, 0), 'VoxelSet, which cannot move'),
                           ((-1.0, 0, 0, 0, 0), 'time must be >= 0'),
                           ((1.0, 0.5, 0, 0, 0), 'integer')):
        with pytest.raises(ValueError, match=reason):
            parse_world_events(values, world)
    two = parse_world_events((3.0, 0, 1, 0, 0, 1.0, 0, 0, 1, 0), world)
    assert [e.time for e in two] == [1.0, 3.0]
