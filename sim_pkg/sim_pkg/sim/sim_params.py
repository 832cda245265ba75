"""Parameters of the node ``quadrotor_sim``, written once (rclpy-free schema, see
``core_pkg.schema``): the README table, the ROS descriptors, the start-up and run-time
checks and config/quadrotor_sim.yaml all follow from this class.

Frames: positions in ``map`` (REP-103 ENU) [m], yaw about map z [rad], 0 = facing east.
"""
from __future__ import annotations

from dataclasses import dataclass

from core_pkg.schema import ModelParameters, param
from sim_pkg.sim.disturbance_params import DisturbanceParameters
from sim_pkg.sim.fleet import fleet_errors
from sim_pkg.sim.sensor_params import SensorParameters

CLOCK_MODES = ('real_time', 'lockstep')


@dataclass(frozen=True)
class SimParameters(SensorParameters, DisturbanceParameters, ModelParameters):
    """Table 1, the disturbances (the plant's, the wind's, the odometry's and the IMU's,
    ``disturbance_params``) and the obstacle sensor (``sensor_params``), inherited, plus the
    world, the clock and the command handling."""

    world: str = param('paper_obstacles', 'built-in world (empty, paper_obstacles, forest, '
                       'city) or a path to a .yaml world file or a .3dmap voxel map')
    world_resolution: float = param(1.0, 'voxel edge of a .3dmap world', 'm', low=0.0,
                                    low_open=True)
    seed: int = param(-1, "seed of the random world generators; -1 keeps the world file's seed",
                      low=-1)
    clock_mode: str = param('real_time', 'real_time: a wall timer steps the model; lockstep: '
                            'the simulator publishes /clock and each step waits for the '
                            'command answering it', choices=CLOCK_MODES)
    dt: float = param(0.05, 'integration step = control period', 's', low=0.0, low_open=True)
    substeps: int = param(10, 'RK4 substeps per step', low=1)
    duration: float = param(0.0, 'stop after this much simulated time; 0 = until shutdown', 's',
                            low=0.0, live=True)
    paused: bool = param(False, 'do not step; lockstep re-announces the current step every '
                         'lockstep_timeout and holds the command answering it until unpaused',
                         live=True)
    lockstep_timeout: float = param(0.5, 'lockstep: a command later than this is late (the step '
                                    'is counted and re-announced, again every lockstep_timeout); '
                                    'also the re-announce period while paused', 's', low=0.0,
                                    low_open=True)
    lockstep_give_up: float = param(10.0, 'lockstep: wall time after which a step without its '
                                    'command is taken with the held one (counted); 0 = wait for '
                                    'ever', 's', low=0.0, live=True)
    lockstep_wait_first_command: bool = param(True, 'lockstep: do not advance before the first '
                                              'command arrives (deterministic start)')
    command_timeout: float = param(0.5, 'real_time: wall time without a valid command after '
                                   'which the failsafe flies (level, brake, hold altitude)', 's',
                                   low=0.0, low_open=True, live=True)
    command_source: str = param('', "the only node whose rotor_thrusts are accepted, as "
                                "'name' or '/namespace/name'; '' = any node", live=True)
    vehicle_radius: float = param(0.25, 'collision when the clearance is below this', 'm',
                                  low=0.0, live=True)
    ground_is_obstacle: bool = param(True, 'the ground plane z = 0 counts in the clearance and '
                                     'the collision flag')
    start_from_world: bool = param(True, "start at the world file's start position if it has "
                                   'one')
    initial_position: tuple = param((0.0, 0.0, 1.0), 'start position in map (ENU)', 'm', size=3)
    initial_yaw: float = param(0.0, 'start heading about map z, 0 = facing east', 'rad')
    vehicles: tuple = param((), 'names of the vehicles of a fleet, each with its topics under '
                            '<name>/ (odom, rotor_thrusts, obstacles, ...); empty = one vehicle '
                            'with the topics without a prefix', element=str)
    vehicle_starts: tuple = param((), 'fleet: x, y, z [m, map] and yaw [rad] of each vehicle, 4 '
                                  'values per vehicle; empty = the start above, each next '
                                  'vehicle 2 m north of the one before', element=float)
    vehicle_margin: float = param(0.5, "fleet: the other vehicles appear in a vehicle's obstacles "
                                  'cloud as a sphere of radius arm_length + vehicle_margin', 'm',
                                  low=0.0)
    vehicle_lookahead: float = param(0.0, 'fleet: each other vehicle also where it will be in up '
                                     'to this time at its current velocity (every 0.25 s), as '
                                     'the nearest point of its body sphere; 0 = where it is',
                                     's', low=0.0)
    r_det: float = param(10.0, 'detection radius of the obstacle sensor', 'm', low=0.0,
                         low_open=True, live=True)
    obstacles_rate: float = param(5.0, 'obstacle cloud rate in simulated time; 0 = off', 'Hz',
                                  low=0.0, live=True)
    obstacles_spacing: float = param(0.25, 'spacing of the obstacle surface points', 'm', low=0.0,
                                     low_open=True, live=True)
    map_cloud_spacing: float = param(0.25, 'spacing of the points of the whole-map cloud', 'm',
                                     low=0.0, low_open=True)
    frame_id: str = param('map', 'world frame of odometry and clouds (ENU)')
    child_frame_id: str = param('base_link', 'body frame of the odometry twist (FLU)')

    @staticmethod
    def consistency(values: dict) -> list[str]:
        return (fleet_errors(tuple(values['vehicles']), tuple(values['vehicle_starts']))
                + DisturbanceParameters.disturbance_errors(values)
                + SensorParameters.sensor_errors(values))

    def cloud_due(self, step: int) -> bool:
        """Whether the obstacles cloud goes out at lockstep step `step` (every
        1 / (obstacles_rate dt) steps, from step 0; never with obstacles_rate 0)."""
        if self.obstacles_rate <= 0.0:
            return False
        return step % max(1, int(round(1.0 / (self.obstacles_rate * self.dt)))) == 0

    def load_world(self):
        """The world of ``world``, ``world_resolution`` and ``seed`` (-1: the file's own)."""
        from sim_pkg.sim.worlds import load_world
        return load_world(self.world, resolution=self.world_resolution,
                          seed=self.seed if self.seed >= 0 else None)
