"""The paper_obstacles flight (HLT* plan, the node's ControlLoop) under real-world disturbances,
judged from the true state: for the offset-free NMPC's scenario tests and
benchmark_disturbances.py.

The plant is sim_pkg's simulator core with its disturbances, assembled as the simulator node
does it from its parameters (``sim_pkg.sim.disturbance_params``: a named profile, then single
values): ``QuadrotorSimulator`` with the plant (motors, gains, drag, payload) in the wind
(steady, Dryden, gusts), ``OdometrySensor`` (noise, biases, latency, rate, outage) and
``ImuSensor``. Each step the loop gets what the node would: the odometry the sensor publishes
(none in an outage or between two samples of a slower odometry), and the IMU; odometry older
than odom_timeout runs ControlLoop.step_lost, as the node does. Frames: map (ENU) for the
world, the model's NED/FRD inside.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

import nmpc_scenarios as sc
from core_pkg.geometry.segment_check import segment_free
from core_pkg.model import frames
from core_pkg.model.quadrotor_model import QuadrotorParams
from core_pkg.model.state import POSITION
from mpc_pkg.control_loop import ControlLoop
from mpc_pkg.disturbance_estimator import ImuSample
from mpc_pkg.nmpc import NmpcController
from mpc_pkg.nmpc_params import NmpcParameters
from mpc_pkg.tracking import ReferenceManager
from sim_pkg.sim import disturbance_params as dp
from sim_pkg.sim.imu import ImuSensor
from sim_pkg.sim.odometry_noise import OdometrySensor
from sim_pkg.sim.sim_params import SimParameters
from sim_pkg.sim.simulator import QuadrotorSimulator

TABLE1 = QuadrotorParams()


@dataclass(frozen=True)
class Condition:
    """A disturbance set-up: a named profile of sim_pkg (config/disturbance_profiles.yaml) and
    single disturbance parameters over it, (name, value) pairs, as the node takes them."""

    name: str
    profile: str = 'calm'
    values: tuple = ()

    def parameters(self) -> SimParameters:
        return SimParameters(**{**dp.profile(self.profile), **dict(self.values)})


_BREEZY = dp.profile('breezy')
# The benchmark's conditions (issue 18's table; the cross winds are perpendicular to
# paper_obstacles' start -> goal line, to the left, as sim_pkg's profiles have them).
CONDITIONS = {c.name: c for c in (
    Condition('nominal'),
    Condition('motor lag 30 ms', values=(('motor_time_constant', 0.03),)),
    Condition('drag', values=(('drag_parasitic', tuple(_BREEZY['drag_parasitic'])),
                              ('drag_rotor', tuple(_BREEZY['drag_rotor'])))),
    Condition('steady 4 m/s cross wind + drag', 'breezy'),
    Condition('gusty', 'gusty'),
    Condition('+20 % payload', 'payload'),
    Condition('odometry noise 5 cm, 5 cm/s, 0.01 rad', values=(
        ('odom_position_noise', 0.05), ('odom_velocity_noise', 0.05),
        ('odom_attitude_noise', 0.01))),
    Condition('field', 'field'),
)}


@functools.lru_cache(maxsize=1)
def paper_plan() -> tuple:
    """(world, prepared path) of paper_obstacles as the stack flies it (nmpc_scenarios
    .paper_flight: the planner's Replanner, the node's smoothing and timing)."""
    flight = sc.paper_flight()
    prepared = ReferenceManager(NmpcParameters()).prepare_path(
        flight.waypoints, flight.world.start, np.zeros(3),
        lambda a, b: segment_free(flight.grid, a, b, outside_blocked=False))
    return flight.world, prepared


def imu_sample(reading) -> ImuSample:
    """sim_pkg's ImuReading (REP-103: orientation of base_link in map, FLU) in the model
    frames, as the node reads the imu message."""
    return ImuSample.from_ros(reading.orientation, reading.angular_velocity,
                              reading.linear_acceleration)


@dataclass
class FlightLog:
    """A paper_obstacles flight: true states, commands, statuses, the loop's estimates."""

    condition: str
    estimation: bool
    log: sc.LoopLog
    solve_ms: np.ndarray              # (steps,) NMPC solve times [ms] (nan: not solved)
    estimator_ms: np.ndarray          # (steps,) estimator share of each step [ms]
    disturbance: np.ndarray           # (steps, 6) the estimate after each step (NED, FRD)
    true_force: np.ndarray            # (steps, 3) the plant's true external force, map [N]
    world: object

    @property
    def positions(self) -> np.ndarray:
        """True positions (map) [m], per state."""
        return frames.ned_to_enu(self.log.x_true[:, POSITION])

    @property
    def goal_error(self) -> float:
        return float(np.linalg.norm(self.positions[-1] - self.world.goal))

    @property
    def tracking_error(self) -> np.ndarray:
        """|p - p_ref| per step (true position against the step's reference) [m]."""
        return np.linalg.norm(self.positions[:-1] - self.log.p_ref, axis=1)

    @property
    def clearance(self) -> np.ndarray:
        """True clearance to the world's solids per state [m]."""
        return self.world.signed_distance(self.positions)


def fly_paper(condition: Condition, nmpc: NmpcController, estimation: bool = True,
              duration: Optional[float] = None, imu: bool = True,
              before_step: Optional[Callable[[int, ControlLoop], None]] = None,
              **values) -> FlightLog:
    """Fly the paper_obstacles plan with the node's ControlLoop on `condition`'s plant from a
    hover at the start; the whole world's surface (0.25 m) is the sensed cloud. Default
    duration: the reference's plus 4 s. imu=False: the loop gets no IMU. before_step(k, loop)
    runs before each step (live parameter changes). `values`: NmpcParameters."""
    world, prepared = paper_plan()
    p = condition.parameters()
    nmpc.reset()
    v = NmpcParameters(disturbance_estimation=estimation, **values)
    nmpc.set_bounds(v_max=v.v_max, d_safe=v.d_safe)
    loop = ControlLoop(v, nmpc)
    loop.obstacles.add_sensed(world.surface_points(0.25))
    loop.adopt(prepared)
    sim = QuadrotorSimulator(TABLE1, world, sc.hover_state(world.start), v.dt, p.substeps,
                             plant=dp.plant_params(p, TABLE1), wind=dp.wind_params(p),
                             seed=p.disturbance_seed)
    odometry = OdometrySensor(dp.odometry_noise(p), v.dt, p.disturbance_seed)
    imu_sensor = ImuSensor(dp.imu_noise(p), v.dt, p.disturbance_seed)
    steps = int(round((duration or prepared.timed.duration + 4.0) / v.dt))
    solve_ms, est_ms, dist, true_force = [], [], [], []
    last, used = None, None           # newest odometry (state, step), the one last used

    def control(k: int):
        nonlocal last, used
        measured = odometry.measure(k, sim.state, k)
        if measured is not None:
            last = measured
        reading = imu_sample(imu_sensor.measure(k, sim.state, sim.specific_force))
        age = math.inf if last is None else (k - last[1]) * v.dt
        if age > v.odom_timeout:
            return loop.step_lost(reading if imu else None, age, k * v.dt)
        new, used = last[1] != used, last[1]
        return loop.step(*sc.estimate(last[0]), new_measurement=new,
                         stamp=(last[1] if new else k) * v.dt)

    def record(k: int, out) -> None:
        solve_ms.append(out.result.solve_time_ms if out.result is not None else math.nan)
        est_ms.append(loop.estimator_ms)
        dist.append(loop.estimator.disturbance)
        true_force.append(sim.true_disturbance()[0])
    log = sc.run_control_loop(loop, sim, steps, before_step=None if before_step is None
                              else (lambda k: before_step(k, loop)), control=control,
                              after_step=record)
    return FlightLog(condition.name, estimation, log, np.array(solve_ms), np.array(est_ms),
                     np.array(dist), np.array(true_force), world)
