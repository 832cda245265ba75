"""The plant's and the sensors' disturbance parameters of ``quadrotor_sim`` (rclpy-free schema,
part of ``sim_params.SimParameters``), the named profiles that set them, and their assembly into
the cores (``plant``, ``wind``, ``odometry_noise``, ``imu``).

Precedence: a parameter given explicitly (``-p``, a parameter file) wins over the profile named
by ``disturbance``, which wins over the default here. The defaults are the ideal world of
``calm`` (Table 1, no wind, perfect odometry and IMU): the profiles in
config/disturbance_profiles.yaml list only what differs. Frames: wind in map ENU; drag
coefficients per body axis (x forward, y lateral, z vertical); noise in the odometry's and the
IMU's frames (isotropic).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import yaml

from core_pkg.model.quadrotor_model import QuadrotorParams
from core_pkg.schema import param, specs, value_errors
from sim_pkg.sim.imu import ImuNoise, ImuSensor
from sim_pkg.sim.odometry_noise import OdometryNoise, OdometrySensor
from sim_pkg.sim.plant import PlantParams
from sim_pkg.sim.wind import Gust, WindParams

PROFILE_KEY = 'disturbance'
DESCRIPTION_KEY = 'description'


def profiles_file() -> Path:
    """Installed share/sim_pkg/config/disturbance_profiles.yaml, else the source tree's."""
    source = Path(__file__).resolve().parents[2] / 'config' / 'disturbance_profiles.yaml'
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
        share = Path(get_package_share_directory('sim_pkg')) / 'config' / source.name
    except (ImportError, PackageNotFoundError, OSError):
        return source
    return share if share.is_file() else source


def _read_profiles() -> dict:
    doc = yaml.safe_load(profiles_file().read_text()) or {}
    return {name: dict(values or {}) for name, values in doc.items()}


_PROFILES = _read_profiles()
# MIL-F-8785C low altitude at 6 m (wind.mil_f_8785c_low_altitude), rounded: L_u, L_v, L_w [m]
_LENGTHS_6M = (43.1, 43.1, 6.0)


@dataclass(frozen=True)
class DisturbanceParameters:
    """The disturbances, each quantity on its own; ``disturbance`` names a profile."""

    disturbance: str = param('calm', 'named profile of config/disturbance_profiles.yaml; a '
                             'parameter given explicitly wins over it',
                             choices=tuple(_PROFILES))
    disturbance_seed: int = param(0, 'seed of the turbulence and the sensor noise (each '
                                  "vehicle's own stream)", low=0)
    payload_mass: float = param(0.0, "mass added to Table 1's m, at the centre (inertia "
                                'unchanged); the controller is not told', 'kg', low=0.0)
    rotor_thrust_gain: tuple = param((1.0, 1.0, 1.0, 1.0), 'rotor thrust per commanded thrust, '
                                     'F1..F4', size=4, low=0.0)
    motor_time_constant: float = param(0.0, "first-order lag of each rotor's thrust towards "
                                       'the command; 0 = instant', 's', low=0.0)
    rotor_thrust_max: float = param(0.0, 'F_max per rotor: commands and rotor thrusts are '
                                    "clamped to [0, F_max]; 0 = the model's m g / 4 + du_max",
                                    'N', low=0.0)
    drag_parasitic: tuple = param((0.0, 0.0, 0.0), 'parasitic drag c_p per body axis (x, y, '
                                  'z): -c_p |a| a of the airspeed a', 'N s^2/m^2', size=3,
                                  low=0.0)
    drag_rotor: tuple = param((0.0, 0.0, 0.0), 'rotor drag (H-force) c_r per body axis: -c_r a',
                              'N s/m', size=3, low=0.0)
    wind_steady: tuple = param((0.0, 0.0, 0.0), 'steady wind in map (ENU)', 'm/s', size=3)
    wind_turbulence_sigma: tuple = param((0.0, 0.0, 0.0), 'Dryden intensities sigma_u, v, w '
                                         '(u along the steady wind, w up)', 'm/s', size=3,
                                         low=0.0)
    wind_turbulence_length: tuple = param(_LENGTHS_6M, 'Dryden length scales L_u, v, w '
                                          '(default: MIL-F-8785C at 6 m)', 'm', size=3, low=0.0,
                                          low_open=True)
    wind_turbulence_airspeed: float = param(5.0, 'airspeed V of the frozen turbulence (time '
                                            'scale L / V)', 'm/s', low=0.0, low_open=True)
    wind_gust_amplitude: tuple = param((), '1 - cos gusts: peak wind of each, 3 values (map '
                                       'ENU) per gust', 'm/s', element=float)
    wind_gust_start: tuple = param((), '1 - cos gusts: start time of each', 's', low=0.0,
                                   element=float)
    wind_gust_duration: tuple = param((), '1 - cos gusts: duration of each', 's', low=0.0,
                                      low_open=True, element=float)
    odom_position_noise: float = param(0.0, 'odometry white noise on the position', 'm',
                                       low=0.0)
    odom_velocity_noise: float = param(0.0, 'odometry white noise on the velocity', 'm/s',
                                       low=0.0)
    odom_attitude_noise: float = param(0.0, 'odometry white noise on each Euler angle', 'rad',
                                       low=0.0)
    odom_omega_noise: float = param(0.0, 'odometry white noise on the body rates', 'rad/s',
                                    low=0.0)
    odom_position_bias_walk: float = param(0.0, 'odometry position bias random walk',
                                           'm/sqrt(s)', low=0.0)
    odom_velocity_bias_walk: float = param(0.0, 'odometry velocity bias random walk',
                                           'm/s/sqrt(s)', low=0.0)
    odom_attitude_bias_walk: float = param(0.0, 'odometry attitude bias random walk',
                                           'rad/sqrt(s)', low=0.0)
    odom_omega_bias_walk: float = param(0.0, 'odometry body-rate bias random walk',
                                        'rad/s/sqrt(s)', low=0.0)
    odom_latency: int = param(0, 'the odom of step k measures step k - latency and carries its '
                              'stamp', 'steps', low=0)
    odom_rate: float = param(0.0, 'odometry rate, at most 1 / dt; 0 = every step', 'Hz', low=0.0)
    odom_outage_start: float = param(0.0, 'no odometry from this time ...', 's', low=0.0)
    odom_outage_duration: float = param(0.0, '... for this long; 0 = no outage', 's', low=0.0)
    imu_accel_noise: float = param(0.0, 'IMU accelerometer white noise', 'm/s^2', low=0.0)
    imu_gyro_noise: float = param(0.0, 'IMU gyro white noise', 'rad/s', low=0.0)
    imu_attitude_noise: float = param(0.0, 'IMU orientation white noise on each Euler angle',
                                      'rad', low=0.0)
    imu_accel_bias_walk: float = param(0.0, 'IMU accelerometer bias random walk',
                                       'm/s^2/sqrt(s)', low=0.0)
    imu_gyro_bias_walk: float = param(0.0, 'IMU gyro bias random walk', 'rad/s/sqrt(s)',
                                      low=0.0)

    @staticmethod
    def defaults_after(name: str, value) -> dict:
        """After `name` is declared with `value`: the defaults of the parameters declared
        later (the profile's values for ``disturbance``; a given parameter still wins)."""
        return profile(value) if name == PROFILE_KEY else {}

    @staticmethod
    def disturbance_errors(values: dict) -> list[str]:
        """Rules between the disturbance parameters (``SimParameters.consistency``)."""
        n = len(values['wind_gust_start'])
        out = []
        if len(values['wind_gust_duration']) != n or len(values['wind_gust_amplitude']) != 3 * n:
            out.append(f"{n} wind_gust_start need {n} wind_gust_duration and {3 * n} "
                       f"wind_gust_amplitude values, got {len(values['wind_gust_duration'])} "
                       f"and {len(values['wind_gust_amplitude'])}")
        if values['odom_rate'] > 1.0 / values['dt'] + 1e-9:
            out.append(f"odom_rate {values['odom_rate']} Hz is above the step rate "
                       f"1 / dt = {1.0 / values['dt']:g} Hz")
        if values['payload_mass'] + values['mass'] <= 0.0 or not math.isfinite(
                values['payload_mass']):
            out.append('mass + payload_mass must be > 0')
        return out


def profile_names() -> list[str]:
    return list(_PROFILES)


def profile(name: str) -> dict:
    """The parameter values of a named profile, typed as the schema's defaults; ValueError for
    an unknown name or a value the schema refuses."""
    if name not in _PROFILES:
        raise ValueError(f"disturbance must be one of {', '.join(_PROFILES)}; got '{name}'")
    fields = {n: (d, s) for n, d, s in specs(DisturbanceParameters)}
    values, problems = {}, []
    for key, value in _PROFILES[name].items():
        if key == DESCRIPTION_KEY:
            continue
        if key not in fields or key in (PROFILE_KEY,):
            problems.append(f'{key} is not a disturbance parameter')
            continue
        default, spec = fields[key]
        if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if isinstance(default, tuple) and isinstance(value, list):
            value = [float(v) if spec.element is float and isinstance(v, int) else v
                     for v in value]
        problems += value_errors(key, value, default, spec)
        values[key] = value
    if problems:
        raise ValueError(f"disturbance profile '{name}' ({profiles_file()}): "
                         + '; '.join(problems))
    return values


def plant_params(p, model: QuadrotorParams) -> PlantParams:
    """The plant of parameters `p` (a SimParameters) on the controller's model."""
    return PlantParams.ideal(model, mass=model.mass + p.payload_mass,
                             thrust_gain=tuple(p.rotor_thrust_gain),
                             motor_time_constant=p.motor_time_constant,
                             thrust_max=p.rotor_thrust_max or model.thrust_max,
                             drag_parasitic=tuple(p.drag_parasitic),
                             drag_rotor=tuple(p.drag_rotor))


def wind_params(p) -> WindParams:
    a = p.wind_gust_amplitude
    gusts = tuple(Gust(tuple(a[3 * i:3 * i + 3]), start, duration) for i, (start, duration)
                  in enumerate(zip(p.wind_gust_start, p.wind_gust_duration)))
    return WindParams(tuple(p.wind_steady), tuple(p.wind_turbulence_sigma),
                      tuple(p.wind_turbulence_length), p.wind_turbulence_airspeed, gusts)


def odometry_noise(p) -> OdometryNoise:
    return OdometryNoise(p.odom_position_noise, p.odom_velocity_noise, p.odom_attitude_noise,
                         p.odom_omega_noise, p.odom_position_bias_walk,
                         p.odom_velocity_bias_walk, p.odom_attitude_bias_walk,
                         p.odom_omega_bias_walk, p.odom_latency, p.odom_rate,
                         p.odom_outage_start, p.odom_outage_duration)


def odometry_sensor(p, vehicle: int) -> OdometrySensor:
    """Vehicle `vehicle`'s odometry sensor of the simulator's parameters `p` (its noise, its
    seed): the node's (sim_outputs) and the headless runner's (campaign_pkg)."""
    return OdometrySensor(odometry_noise(p), p.dt, p.disturbance_seed, vehicle)


def imu_noise(p) -> ImuNoise:
    return ImuNoise(p.imu_accel_noise, p.imu_gyro_noise, p.imu_attitude_noise,
                    p.imu_accel_bias_walk, p.imu_gyro_bias_walk)


def imu_sensor(p, vehicle: int) -> ImuSensor:
    """Vehicle `vehicle`'s IMU of the simulator's parameters `p` (its noise, its seed): the
    node's (sim_outputs) and the headless runner's (campaign_pkg)."""
    return ImuSensor(imu_noise(p), p.dt, p.disturbance_seed, vehicle)
