"""The plant (plant.PlantParams/Plant inside QuadrotorSimulator): the ideal plant is today's
simulator bit for bit; drag, payload, thrust gains, motor lag and thrust limits against
accelerations computed by hand; true_disturbance reproduces the plant's accelerations through
Eq. (5); the IMU's specific force."""
import math

import numpy as np
import pytest

from core_pkg.model import frames
from core_pkg.model.quadrotor_model import QuadrotorParams, rk4_step, state_derivative
from core_pkg.model.state import EULER, PHI, PSI
from sim_pkg.sim.plant import PlantParams
from sim_pkg.sim.simulator import QuadrotorSimulator, wrap_angle
from sim_pkg.sim.wind import WindParams
from sim_pkg.sim.worlds import load_world

P = QuadrotorParams()
HOVER = P.hover_thrust
DRAG = dict(drag_parasitic=(0.005, 0.005, 0.01), drag_rotor=(0.155, 0.155, 0.0))


def sim_with(plant=None, wind=None, x0=None, seed=0):
    if x0 is None:
        x0 = np.zeros(12)
        x0[2] = -5.0                      # 5 m up (NED)
    return QuadrotorSimulator(P, load_world('empty'), x0, plant=plant, wind=wind, seed=seed)


def test_the_ideal_plant_is_todays_simulator_bit_for_bit():
    """Today's step: rk4_step(x, F, dt, Table 1, 10) then wrap phi and psi."""
    rng = np.random.default_rng(11)
    x = np.zeros(12)
    x[2] = -5.0
    sim = sim_with(x0=x)
    for _ in range(300):
        u = HOVER + rng.uniform(-0.3, 0.3, size=4)
        sim.set_command(u)
        sim.step()
        x = rk4_step(x, np.clip(u, 0.0, P.thrust_max), 0.05, P, 10)
        x[PHI], x[PSI] = wrap_angle(x[PHI]), wrap_angle(x[PSI])
        assert np.array_equal(sim.state, x)
    force, torque = sim.true_disturbance()
    assert np.array_equal(force, np.zeros(3)) and np.abs(torque).max() == 0.0


def test_steady_wind_drag_on_a_vehicle_at_rest_by_hand():
    """Level, yaw 0 (body FRD = NED), at rest in a wind (map ENU) (-2.4, 3.2, 0) = NED
    (3.2, -2.4, 0): airspeed a = -w = (-3.2, 2.4, 0); D = -c_p |a| a - c_r a."""
    sim = sim_with(PlantParams.ideal(P, **DRAG), WindParams(steady=(-2.4, 3.2, 0.0)))
    d_ned = np.array([0.005 * 3.2 * 3.2 + 0.155 * 3.2, -(0.005 * 2.4 * 2.4 + 0.155 * 2.4), 0.0])
    force, torque = sim.true_disturbance()
    assert force == pytest.approx([d_ned[1], d_ned[0], 0.0], abs=1e-12)      # ENU
    assert torque == pytest.approx(np.zeros(3), abs=1e-15)
    assert sim.x_dot[3:6] == pytest.approx(d_ned / P.mass, abs=1e-12)
    assert frames.frd_to_flu(sim.specific_force) == pytest.approx(
        frames.frd_to_flu(d_ned / P.mass) + [0.0, 0.0, 9.81], abs=1e-12)


def test_drag_in_the_body_axes_when_yawed():
    """Yaw 90 deg (nose east) flying east at 2 m/s (body x) in still air: parasitic drag on the
    body x axis only, c_p = 0.005 x 4 + c_r 0.155 x 2 = 0.33 N towards the west."""
    x0 = np.zeros(12)
    x0[2], x0[3], x0[PSI] = -5.0, 2.0, math.pi / 2.0
    sim = sim_with(PlantParams.ideal(P, **DRAG), x0=x0)
    force, _ = sim.true_disturbance()
    assert force == pytest.approx([-(0.005 * 4.0 + 0.155 * 2.0), 0.0, 0.0], abs=1e-12)


def test_payload_sags_by_hand():
    """Hover thrust of 0.8 kg on 0.96 kg: NED z acceleration g (1 - 0.8 / 0.96); the wrench on
    Eq. (5)'s 0.8 kg that gives it is 0.8 x that, downwards."""
    sim = sim_with(PlantParams.ideal(P, mass=0.96))
    a = 9.81 * (1.0 - 0.8 / 0.96)
    assert sim.x_dot[5] == pytest.approx(a, abs=1e-12)
    force, _ = sim.true_disturbance()
    assert force == pytest.approx([0.0, 0.0, -0.8 * a], abs=1e-12)
    sim.step()
    assert -sim.position_enu[2] + 5.0 == pytest.approx(0.5 * a * 0.05 ** 2, abs=1e-12)


def test_a_weak_rotor_gives_a_pitch_torque_and_less_thrust():
    """k_1 = 0.9 at hover: rotor 1 lacks 0.1 F; tau_2 = L (F1 - F3) loses 0.1 F L (body y = NED
    east = ENU x, at yaw 0), tau_3 = gamma (-F1 + F2 - F3 + F4) gains 0.1 F gamma (body z =
    down = ENU -z), and the total thrust loses 0.1 F (a force downwards)."""
    sim = sim_with(PlantParams.ideal(P, thrust_gain=(0.9, 1.0, 1.0, 1.0)))
    force, torque = sim.true_disturbance()
    assert torque == pytest.approx([-0.1 * HOVER * P.arm_length, 0.0, -0.1 * HOVER * P.gamma],
                                   abs=1e-12)
    assert force == pytest.approx([0.0, 0.0, -0.1 * HOVER], abs=1e-12)


def test_motor_lag_is_first_order_and_exact_over_a_step():
    """tau_m = 30 ms, command stepped +0.5 N on every rotor: after dt the rotor thrusts are
    c + (f0 - c) e^(-dt/tau); the climb speed 4 x 0.5 (dt - tau (1 - e^(-dt/tau))) / m."""
    tau, dt = 0.03, 0.05
    sim = sim_with(PlantParams.ideal(P, motor_time_constant=tau))
    sim.set_command(np.full(4, HOVER + 0.5))
    sim.step()
    e = math.exp(-dt / tau)
    assert sim.plant.rotor == pytest.approx(np.full(4, HOVER + 0.5 - 0.5 * e), abs=1e-12)
    up = frames.ned_to_enu(frames.euler_zyx_to_matrix(*sim.state[EULER]) @ sim.state[3:6])[2]
    assert up == pytest.approx(4.0 * 0.5 * (dt - tau * (1.0 - e)) / P.mass, abs=1e-12)
    force, _ = sim.true_disturbance()      # the thrust still missing, 4 x 0.5 e, downwards
    assert force == pytest.approx([0.0, 0.0, -4.0 * 0.5 * e], abs=1e-12)


def test_a_rotor_cannot_pull_nor_exceed_f_max():
    sim = sim_with(PlantParams.ideal(P, thrust_gain=(2.0, 2.0, 2.0, 2.0), thrust_max=3.0))
    assert sim.set_command([2.0, 2.0, 2.0, 2.0])
    sim.step()
    assert sim.plant.rotor_thrusts() == pytest.approx([3.0] * 4)
    assert sim.set_command([-1.0, 5.0, 1.0, 1.0])           # clamped to [0, 3]
    assert sim.command == pytest.approx([0.0, 3.0, 1.0, 1.0])
    assert sim.counters.clamped_commands == 1


def test_true_disturbance_added_to_eq5_gives_the_plant_accelerations():
    """Everything at once, a tilted spinning vehicle: Eq. (5) with Table 1, the held command and
    the published wrench (rotated back from map ENU) reproduces x_dot of the plant."""
    plant = PlantParams.ideal(P, mass=0.88, thrust_gain=(1.0, 0.95, 1.05, 0.9),
                              motor_time_constant=0.03, **DRAG)
    wind = WindParams(steady=(1.0, -2.0, 0.5), sigma=(1.0, 1.0, 0.5), length=(20.0, 20.0, 5.0),
                      airspeed=5.0)
    x0 = np.array([1.0, 2.0, -5.0, 1.5, -0.5, 0.3, 0.2, -0.15, 0.7, 0.3, -0.2, 0.1])
    sim = sim_with(plant, wind, x0=x0, seed=4)
    rng = np.random.default_rng(2)
    for _ in range(20):
        sim.set_command(HOVER * 1.1 + rng.uniform(-0.3, 0.3, size=4))
        sim.step()
        force_enu, torque_enu = sim.true_disturbance()
        r = frames.euler_zyx_to_matrix(*sim.state[EULER])          # FRD -> NED
        force, torque = frames.enu_to_ned(force_enu), r.T @ frames.enu_to_ned(torque_enu)
        rebuilt = state_derivative(sim.state, sim.command, P, force=force, torque=torque)
        assert rebuilt == pytest.approx(sim.x_dot, abs=1e-12)
        assert np.abs(force_enu).max() > 0.05 and np.abs(torque_enu).max() > 1e-3


def test_specific_force_hover_free_fall_and_a_known_climb():
    sim = sim_with()
    assert frames.frd_to_flu(sim.specific_force) == pytest.approx([0.0, 0.0, 9.81], abs=1e-12)
    sim.set_command([0.0] * 4)                         # free fall: the accelerometer reads 0
    sim.step()
    assert sim.specific_force == pytest.approx(np.zeros(3), abs=1e-12)
    x0 = np.zeros(12)
    x0[2], x0[PHI], x0[9] = -5.0, 0.3, 0.4            # rolled 0.3 rad and rolling
    sim = sim_with(x0=x0)
    sim.set_command(np.full(4, 1.2 * HOVER))          # T = 1.2 m g along body up
    sim.step()
    assert frames.frd_to_flu(sim.specific_force) == pytest.approx([0.0, 0.0, 1.2 * 9.81],
                                                                  abs=1e-12)


def test_the_simulator_core_is_deterministic_per_seed():
    """The same seed twice: bit-identical states, winds and wrenches; another seed differs."""
    plant = PlantParams.ideal(P, mass=0.88, motor_time_constant=0.03, **DRAG)
    wind = WindParams(steady=(-1.2, 1.6, 0.0), sigma=(2.979, 2.979, 1.543),
                      length=(43.1, 43.1, 6.0), airspeed=5.0)

    def run(seed):
        sim, out = sim_with(plant, wind, seed=seed), []
        for k in range(200):
            sim.set_command(np.full(4, HOVER * 1.1) + 0.01 * math.sin(0.1 * k))
            sim.step()
            out.append(np.concatenate([sim.state, sim.wind_enu, *sim.true_disturbance()]))
        return np.array(out)

    a, b, c = run(3), run(3), run(4)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
