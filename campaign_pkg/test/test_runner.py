"""The headless runner in-process (the DDS equivalence is tests/test_runner_equivalence.py):
the simulator steps with exactly the command the NMPC answered, the planner's path of step 0 is
flown to GOAL_REACHED, a flight flown twice in one process is the same to the bit (the cached
NMPC starts cold), and a fleet's vehicles each have an NMPC of their own."""
import numpy as np

from campaign_pkg.runner import FlightRunner, FlightSpec, VehicleSpec, controller
from core_pkg.model import frames
from core_pkg.model.quadrotor_model import rk4_step
from mpc_pkg.nmpc_config import NmpcStatus
from core_pkg.model.state import PHI, PSI
from sim_pkg.sim.simulator import initial_state, wrap_angle

START, GOAL = (0.0, 0.0, 2.0), (6.0, 2.0, 3.0)


def test_a_flight_in_the_empty_world_reaches_its_goal_stepping_with_its_commands():
    runner = FlightRunner(FlightSpec('empty', (VehicleSpec('', START, GOAL),), duration=30.0))
    p = runner.p
    x = initial_state(np.array(START), 0.0)
    runner.step(0)
    v = runner.vehicles[0]
    want = rk4_step(x, v.steps[0].thrust, p.dt, p.quadrotor(), p.substeps)   # Eq. (5)
    want[[PHI, PSI]] = [wrap_angle(want[PHI]), wrap_angle(want[PSI])]
    np.testing.assert_array_equal(v.sim.state, want)
    paths = [r for r in v.reports if r.waypoints is not None]
    assert [r.step for r in paths] == [0]
    np.testing.assert_allclose(paths[0].waypoints[[0, -1]], [START, GOAL])   # empty: straight
    for k in range(1, 600):
        runner.step(k)
        if v.reached:
            break
    assert v.reached and v.steps[-1].status == NmpcStatus.GOAL_REACHED
    assert np.linalg.norm(frames.ned_to_enu(v.sim.state[:3]) - GOAL) < p.vehicle_radius + 0.3
    assert all(s.clearance > 1.0 for s in v.steps)       # the ground is 2 m below, no obstacle


def test_a_flight_flown_twice_in_one_process_is_the_same():
    spec = FlightSpec('paper_obstacles', (VehicleSpec('', (0.0, 0.0, 2.0), (20.0, 15.0, 6.0)),),
                      duration=4.0)
    a, b = FlightRunner(spec), FlightRunner(spec)
    a.run()
    b.run()
    np.testing.assert_array_equal([s.thrust for s in a.vehicles[0].steps],
                                  [s.thrust for s in b.vehicles[0].steps])


def test_each_vehicle_of_a_fleet_has_its_own_nmpc():
    spec = FlightSpec('empty', (VehicleSpec('a', (0.0, 0.0, 2.0), (6.0, 0.0, 2.0)),
                                VehicleSpec('b', (0.0, 4.0, 2.0), (6.0, 4.0, 2.0))),
                      duration=1.0)
    runner = FlightRunner(spec)
    first, second = (v.loop.nmpc for v in runner.vehicles)
    assert first is not second
    assert first is controller(spec.nmpc_parameters(), 0)
    runner.run()
    a, b = runner.vehicles
    assert len(a.steps) == len(b.steps) == 21
    assert min(s.vehicle_distance for s in a.steps) > 3.9
    # each sees the other in its cloud (4 m < r_det): the commands are each one's own
    assert not np.array_equal([s.thrust for s in a.steps], [s.thrust for s in b.steps])
