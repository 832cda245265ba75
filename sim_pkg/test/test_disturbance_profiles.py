"""Disturbance profiles: every profile is valid for the schema, calm is the defaults, field's
turbulence is MIL-F-8785C moderate; the precedence explicit parameter > profile > default, on a
real rclpy node; the profiles assemble into the cores."""
import pytest

from core_pkg.model.quadrotor_model import QuadrotorParams
from core_pkg import schema as sch
from sim_pkg.sim import disturbance_params as dp
from sim_pkg.sim.sim_params import SimParameters
from sim_pkg.sim.wind import mil_f_8785c_low_altitude

P = QuadrotorParams()


def test_the_profiles_are_the_documented_ones_and_valid():
    assert dp.profile_names() == ['calm', 'breezy', 'gusty', 'payload', 'field']
    assert dp.profile('calm') == {}
    for name in dp.profile_names():
        values = sch.build(SimParameters, {**dp.profile(name), 'disturbance': name})
        dp.plant_params(values, P), dp.wind_params(values)      # the cores accept them
        dp.odometry_noise(values), dp.imu_noise(values)
    assert dp.profile('payload')['payload_mass'] == pytest.approx(0.2 * P.mass)
    assert dp.profile('field')['payload_mass'] == pytest.approx(0.1 * P.mass)
    assert dp.profile('field')['motor_time_constant'] == 0.03


def test_turbulence_numbers_are_mil_f_8785c_at_6_m():
    sigma_moderate, length = mil_f_8785c_low_altitude(6.0, 30 * 0.514444)
    sigma_light, _ = mil_f_8785c_low_altitude(6.0, 15 * 0.514444)
    assert dp.profile('field')['wind_turbulence_sigma'] == pytest.approx(sigma_moderate,
                                                                         abs=5e-4)
    assert dp.profile('gusty')['wind_turbulence_sigma'] == pytest.approx(sigma_light, abs=5e-4)
    assert SimParameters().wind_turbulence_length == pytest.approx(length, abs=0.05)


def test_default_plant_is_the_controllers_model():
    plant = dp.plant_params(SimParameters(), P)
    assert plant.model() == P and plant.thrust_max == P.thrust_max
    other = QuadrotorParams(du_max=1.0)                 # another vehicle: its own F_max
    assert dp.plant_params(SimParameters(), other).thrust_max == other.thrust_max
    assert dp.plant_params(SimParameters(rotor_thrust_max=3.0), P).thrust_max == 3.0


def test_inconsistent_gusts_and_rates_are_refused():
    problems = sch.errors(SimParameters, {'wind_gust_start': [1.0], 'wind_gust_duration': [1.0],
                                          'wind_gust_amplitude': [1.0, 0.0]})
    assert problems and 'wind_gust_amplitude' in problems[0]
    assert 'odom_rate' in sch.errors(SimParameters, {'odom_rate': 25.0})[0]
    with pytest.raises(ValueError, match='disturbance must be one of'):
        dp.profile('hurricane')


def test_explicit_parameters_win_over_the_profile_on_a_node():
    rclpy = pytest.importorskip('rclpy')
    from rclpy.parameter import Parameter
    from core_pkg.ros_io.parameters import NodeParameters
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node('quadrotor_sim', context=context, parameter_overrides=[
            Parameter('disturbance', value='field'), Parameter('payload_mass', value=0.0),
            Parameter('odom_latency', value=2)])
        values = NodeParameters(node, SimParameters).values
        field = dp.profile('field')
        assert values.disturbance == 'field'
        assert values.payload_mass == 0.0 and values.odom_latency == 2        # explicit
        assert values.motor_time_constant == field['motor_time_constant']    # the profile
        assert values.wind_turbulence_sigma == tuple(field['wind_turbulence_sigma'])
        assert values.wind_turbulence_length == SimParameters().wind_turbulence_length
        assert list(node.get_parameter('drag_rotor').value) == field['drag_rotor']
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


@pytest.mark.parametrize('name', dp.profile_names())
def test_every_profile_is_a_function_of_the_seed(name):
    """The simulator core with the profile's plant and wind, and its odometry and IMU, twice with
    the same seed: bit-identical states, winds, wrenches and measurements over 200 steps."""
    import numpy as np

    from sim_pkg.sim.imu import ImuSensor
    from sim_pkg.sim.odometry_noise import OdometrySensor
    from sim_pkg.sim.simulator import QuadrotorSimulator
    from sim_pkg.sim.worlds import load_world
    p = sch.build(SimParameters, {**dp.profile(name), 'disturbance': name,
                                  'disturbance_seed': 9})

    def run():
        x0 = np.zeros(12)
        x0[2] = -5.0
        sim = QuadrotorSimulator(P, load_world('empty'), x0, plant=dp.plant_params(p, P),
                                 wind=dp.wind_params(p), seed=p.disturbance_seed)
        odom = OdometrySensor(dp.odometry_noise(p), p.dt, p.disturbance_seed)
        imu = ImuSensor(dp.imu_noise(p), p.dt, p.disturbance_seed)
        out = []
        for k in range(200):
            sim.set_command(np.full(4, 1.05 * P.hover_thrust) + 0.02 * np.sin(0.2 * k))
            sim.step()
            z, _stamp = odom.measure(sim.counters.steps, sim.state, k)
            reading = imu.measure(sim.counters.steps, sim.state, sim.specific_force)
            out.append(np.concatenate([sim.state, sim.wind_enu, *sim.true_disturbance(), z,
                                       reading.orientation, reading.angular_velocity,
                                       reading.linear_acceleration]))
        return np.array(out)
    assert np.array_equal(run(), run())
