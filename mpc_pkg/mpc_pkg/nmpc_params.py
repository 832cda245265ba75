"""Parameters of the `nmpc_controller` node: one schema (core_pkg.schema), rclpy-free.

The OCP's defaults are those of NmpcConfig (Table 1 plus the measured solver set-up); the model
parameters (Table 1) come from ModelParameters. Live ones take effect at the next control step:
v_max and d_safe change the OCP's bounds (NmpcController.set_bounds), the speed-profile values
re-time the reference (ReferenceManager.set_limits), goal_tolerance the goal test.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

from mpc_pkg.nmpc_config import MAX_OBSTACLES, NmpcConfig
from mpc_pkg.reference import SpeedLimits
from core_pkg.geometry.map_params import MapUpdateParameters
from core_pkg.schema import ModelParameters, param

_CFG = NmpcConfig()
MODES = ('path', 'spiral')
# Sane upper bounds: the vehicle of Table 1 cannot reach more (its thrust-to-weight is about
# 2 with du_max = 1.96 N), and a larger value silently disables the bound.
V_MAX_HIGH = 20.0          # [m/s]
A_MAX_HIGH = 10.0          # [m/s^2]
HORIZON_HIGH = 200         # [-] stages: the QP grows linearly, beyond this a step takes > dt


@dataclass(frozen=True)
class NmpcParameters(MapUpdateParameters, ModelParameters):
    """Every parameter of nmpc_controller: Table 1 and the obstacle memory's map update
    (inherited), the OCP, the reference, the node's inputs and the safety layer."""

    mode: str = param('path', 'path: track planned_path; spiral: fly the helix of Section 4.1, '
                      'no planner', choices=MODES)
    horizon: int = param(_CFG.horizon, 'prediction = control horizon N_p = N_c', low=1,
                         high=HORIZON_HIGH)
    dt: float = param(_CFG.dt, 'sample time of the OCP and control period', 's', low=0.0,
                      low_open=True, high=1.0)
    q_diag: tuple = param(_CFG.q_diag, 'Q diagonal (p, v, euler, omega)', low=0.0, size=12)
    r_diag: tuple = param(_CFG.r_diag, 'R diagonal on du', '1/N^2', low=0.0, low_open=True,
                          size=4)
    v_max: float = param(_CFG.v_max, 'soft bound on each body velocity component, and the '
                         'speed profile never exceeds it', 'm/s', low=0.0, low_open=True,
                         high=V_MAX_HIGH, live=True)
    omega_max: float = param(_CFG.omega_max, 'soft bound on each body rate', 'rad/s', low=0.0,
                             low_open=True)
    tracking_error_max: float = param(_CFG.tracking_error_max, 'soft bound on |p - p_ref| '
                                      'per axis', 'm', low=0.0, low_open=True)
    euler_max: float = param(_CFG.euler_max, 'hard bound on |roll|, |pitch| (W is singular '
                             'at pi/2)', 'rad', low=0.0, low_open=True, high=1.5)
    d_safe: float = param(_CFG.d_safe, 'soft safe distance to the obstacle points, also the '
                          'inflation of the smoothing check', 'm', low=0.0, high=10.0, live=True)
    n_obstacles: int = param(_CFG.n_obstacles, 'k nearest obstacle points in the OCP', low=1,
                             high=MAX_OBSTACLES)
    sqp_iterations: int = param(_CFG.sqp_iterations, 'SQP iterations per step at most; 1 = '
                                'real-time iteration', low=1, high=20)
    sqp_step_tolerance: float = param(_CFG.sqp_step_tolerance, 'no further SQP iteration once '
                                      'the applied input moved less: max |d du_0| below this',
                                      'N', low=0.0)
    compiled: bool = param(_CFG.compiled, 'compiled, disk-cached solver (gcc on first use; '
                           'without gcc the uncompiled one, with a warning)')
    cache_dir: str = param('', 'compiled solver cache; empty = ~/.cache/quadrotor_nmpc')
    v_cruise: float = param(2.0, 'reference speed on straight pieces (<= v_max)', 'm/s',
                            low=0.0, low_open=True, high=V_MAX_HIGH, live=True)
    a_max: float = param(1.0, 'reference tangential acceleration and braking', 'm/s^2',
                         low=0.0, low_open=True, high=A_MAX_HIGH, live=True)
    a_lat_max: float = param(1.5, 'reference lateral acceleration in corners', 'm/s^2',
                             low=0.0, low_open=True, high=A_MAX_HIGH, live=True)
    corner_distance: float = param(1.5, 'Bezier corner size along each segment', 'm', low=0.0)
    max_lead: float = param(1.5, 'the reference waits when this far ahead of the vehicle', 'm',
                            low=0.0, low_open=True)
    smoothing_resolution: float = param(0.25, 'voxel size of the map the smoothed path is '
                                        'checked on', 'm', low=0.0, low_open=True)
    goal_tolerance: float = param(0.3, 'GOAL_REACHED within this distance of the path end',
                                  'm', low=0.0, low_open=True, live=True)
    odom_timeout: float = param(0.5, 'STALE_INPUT after this long without odometry (node '
                                'clock)', 's', low=0.0, low_open=True)
    obstacle_spacing: float = param(0.3, 'obstacle points are thinned to one per voxel of this '
                                    'size', 'm', low=0.0)
    spiral_radius: float = param(3.0, 'helix radius', 'm', low=0.0, low_open=True)
    spiral_angular_speed: float = param(0.4, 'helix rate (counter-clockwise seen from above)',
                                        'rad/s')
    spiral_climb_rate: float = param(0.1, 'helix climb rate', 'm/s')
    spiral_duration: float = param(60.0, 'helix length in time, then hover', 's', low=0.0)
    spiral_center: tuple = param((0.0, 0.0, 0.0), 'helix centre in map (when not from start)',
                                 'm', size=3)
    spiral_center_from_start: bool = param(True, 'centre the helix so that it starts at the '
                                           'vehicle')
    jump_distance: float = param(1.0, 'ODOM_JUMP when the odometry is this far from where the '
                                 'last plan predicted it, beyond v_max dt', 'm', low=0.0,
                                 low_open=True)
    failsafe_after: int = param(3, 'consecutive solver failures before the hover failsafe '
                                'takes over', low=1, high=1000)
    disturbance_estimation: bool = param(True, 'offset-free NMPC: predict with the EKF '
                                         'estimate of the external force and torque (off = '
                                         'Eq. (5) alone)', live=True)
    lockstep_sync: bool = param(True, 'with use_sim_time: solve step k only with odom, '
                                'sim_status, cloud and planner ack of step k-1 (README: lockstep)')
    sync_timeout: float = param(3.0, 'lockstep: wall time to wait for the inputs of a step '
                                'before solving with what is there', 's', low=0.0,
                                low_open=True)
    frame_id: str = param('map', 'world frame (ENU) expected on inputs and used on outputs')
    autostart: bool = param(True, 'configure and activate by itself (lifecycle); false: wait '
                            'for a lifecycle manager (ros2 lifecycle set)')

    @staticmethod
    def consistency(values: dict) -> list[str]:
        out = []
        if values['v_cruise'] > values['v_max']:
            out.append(f"v_cruise ({values['v_cruise']}) must be <= v_max ({values['v_max']})")
        hover = values['mass'] * values['gravity'] / 4.0
        if values['du_max'] > hover:
            out.append(f"du_max ({values['du_max']}) must be <= m g / 4 ({hover:.3f}): a rotor "
                       'cannot pull')
        if not math.isfinite(values['horizon'] * values['dt']):
            out.append('horizon * dt must be finite')
        return out + MapUpdateParameters.map_errors(values)

    def nmpc_config(self) -> NmpcConfig:
        """The NMPC core's settings (the solver internals keep NmpcConfig's defaults)."""
        return replace(_CFG, horizon=self.horizon, dt=self.dt, q_diag=self.q_diag,
                       r_diag=self.r_diag, du_max=self.du_max, v_max=self.v_max,
                       omega_max=self.omega_max, tracking_error_max=self.tracking_error_max,
                       euler_max=self.euler_max, d_safe=max(self.d_safe, 1e-6),
                       n_obstacles=self.n_obstacles, sqp_iterations=self.sqp_iterations,
                       sqp_step_tolerance=self.sqp_step_tolerance, compiled=self.compiled,
                       cache_dir=self.cache_dir)

    def speed_limits(self) -> SpeedLimits:
        return SpeedLimits(v_cruise=self.v_cruise, v_max=self.v_max, a_max=self.a_max,
                           a_lat_max=self.a_lat_max)
