"""The offboard-loss failsafe levels, brakes and holds altitude on the Eq. (5) model."""
import math

import numpy as np
import pytest

from core_pkg.model import frames
from core_pkg.model.quadrotor_model import QuadrotorParams
from core_pkg.model.state import EULER, POSITION, RATES, STATE_SIZE, VELOCITY
from sim_pkg.sim.failsafe import Failsafe
from sim_pkg.sim.simulator import QuadrotorSimulator
from sim_pkg.sim.worlds import load_world

P = QuadrotorParams()


def fly(x0, seconds=10.0):
    sim = QuadrotorSimulator(P, load_world('empty'), x0)
    failsafe = Failsafe(P)
    failsafe.engage(sim.state)
    track = []
    for _ in range(int(round(seconds / sim.dt))):
        sim.command = failsafe.thrust(sim.state)
        assert np.all(sim.command >= 0.0) and np.all(sim.command <= P.thrust_max)
        sim.step()
        track.append(sim.state.copy())
    return np.array(track)


@pytest.mark.parametrize('euler, velocity, rates', [
    ((0.3, -0.4, 1.0), (3.0, -1.0, 0.5), (0.5, -0.3, 0.2)),    # tilted, moving, rotating
    ((0.0, 0.6, -2.5), (5.0, 0.0, -1.0), (0.0, 1.3, 0.0)),     # pitched nose down, fast, climbing
])
def test_failsafe_levels_stops_and_holds_altitude(euler, velocity, rates):
    x0 = np.zeros(STATE_SIZE)
    x0[POSITION] = (2.0, 1.0, -10.0)          # NED: 10 m up
    x0[EULER], x0[VELOCITY], x0[RATES] = euler, velocity, rates
    track = fly(x0)
    end = track[-1]
    v_world = frames.euler_zyx_to_matrix(*end[EULER]) @ end[VELOCITY]
    assert abs(end[EULER][0]) < 1e-3 and abs(end[EULER][1]) < 1e-3        # level
    assert np.linalg.norm(v_world) < 1e-2 and np.linalg.norm(end[RATES]) < 1e-2
    assert end[POSITION][2] == pytest.approx(-10.0, abs=0.05)                # altitude held
    assert np.max(np.abs(track[:, 2] + 10.0)) < 1.5                          # never far off it
    # It brakes: Eq. (5) has no drag, so levelling alone would drift on at the initial speed
    # (speed0 * 10 s); the run-out is a fraction of that.
    speed0 = np.linalg.norm((frames.euler_zyx_to_matrix(*x0[EULER]) @ x0[VELOCITY])[:2])
    assert np.linalg.norm(end[POSITION][:2] - x0[POSITION][:2]) < 0.4 * speed0 * 10.0


def test_failsafe_at_hover_is_hover_thrust():
    x0 = np.zeros(STATE_SIZE)
    x0[POSITION] = (0.0, 0.0, -3.0)
    failsafe = Failsafe(P)
    failsafe.engage(x0)
    assert failsafe.thrust(x0) == pytest.approx([P.hover_thrust] * 4)
    x0[EULER] = (0.0, 0.0, math.pi / 3)          # heading does not matter
    assert failsafe.thrust(x0) == pytest.approx([P.hover_thrust] * 4)


def test_failsafe_thrusts_stay_within_table_1():
    """Like the NMPC, the failsafe keeps every rotor within m g / 4 +- du_max (Table 1), even
    braking hard from a fast, tilted state."""
    import numpy as np
    from core_pkg.model.quadrotor_model import QuadrotorParams
    from sim_pkg.sim.failsafe import Failsafe
    params = QuadrotorParams()
    x = np.zeros(12)
    x[2], x[3], x[6], x[7], x[9:12] = -5.0, 4.0, 0.5, -0.6, [2.0, -2.0, 1.0]
    failsafe = Failsafe(params)
    failsafe.engage(x)
    for vz in (-3.0, 0.0, 3.0):
        x[5] = vz
        f = failsafe.thrust(x)
        assert np.all(np.abs(f - params.hover_thrust) <= params.du_max + 1e-12), f
