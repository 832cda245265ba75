"""The stack as data: which nodes run, with which parameter files (in order), overrides, remaps
and namespace, for one drone or a fleet. tools/demo.py starts these specs as processes (as `ros2
run` would), sim_pkg's flight.launch.py turns them into launch_ros Nodes: one description of the
stack. rclpy-free (the parameter files are found through the ament index).

One drone: quadrotor_sim, hlt_planner, nmpc_controller and the lifecycle_manager that brings
the two managed nodes up (in `node_names` order), all under `namespace`. A fleet (a fleet
file's vehicles: name, start, goal): one simulator flying every vehicle, and per drone a
planner (on `static_obstacles`, the cloud without the other drones), an NMPC and a manager
under `/<name>`.

`overrides` (node name -> {parameter: value}) reach the node of that name (every one of a
fleet), after the stack's own values: the demo's and the launch file's options that set a
simulator parameter (`--sensor`, `--disturbance`, `--no-map`, ...) need nothing here.
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

from sim_pkg.sim.fleet import fleet_start_values

SIM, PLANNER, NMPC, MANAGER = 'quadrotor_sim', 'hlt_planner', 'nmpc_controller', \
    'lifecycle_manager'
MANAGED = (PLANNER, NMPC)          # lifecycle nodes, brought up in this order
LOOKAHEAD = 1.0      # [s] a fleet's vehicle_lookahead: the other drones also where they will be


@dataclass(frozen=True)
class NodeSpec:
    """One node of the stack: `ros2 run PACKAGE EXECUTABLE --ros-args --params-file F... -p
    K:=V... -r A:=B... -r __ns:=NAMESPACE`; the node's name is its executable's."""

    package: str
    executable: str
    params_files: tuple = ()            # later files override earlier ones
    params: Mapping = field(default_factory=dict)      # after the files
    remaps: tuple = ()                  # (from, to) topic names
    namespace: str = ''                 # '' or '/name'

    @property
    def name(self) -> str:
        return self.executable

    @property
    def fqn(self) -> str:
        """The fully qualified node name, e.g. '/drone1/hlt_planner'."""
        return f'{self.namespace.rstrip("/")}/{self.name}'

    def ros_args(self) -> list[str]:
        """The remaps and the namespace as --ros-args arguments (the files and parameters are
        given apart: the demo passes them to ros_processes.RosProcess)."""
        out = [a for src, dst in self.remaps for a in ('-r', f'{src}:={dst}')]
        return out + (['-r', f'__ns:={self.namespace}'] if self.namespace else [])


def config(package: str, name: str) -> Path:
    """A package's installed YAML parameter file, share/<package>/config/<name>.yaml."""
    from ament_index_python.packages import get_package_share_directory
    return Path(get_package_share_directory(package)) / 'config' / f'{name}.yaml'


def stack(world: str = 'paper_obstacles', goal: Sequence[float] | None = (20.0, 15.0, 6.0),
          clock: str = 'lockstep', fleet: Sequence[Mapping] | None = None, namespace: str = '',
          overrides: Mapping[str, Mapping] | None = None, planner: bool = True,
          lookahead: float = LOOKAHEAD) -> list[NodeSpec]:
    """The node specs of the stack, the simulator first, each drone's managed nodes in their
    bring-up order and its lifecycle manager last. `goal` [m, map ENU] is the planner's
    `goal` parameter (planned from step 0; None: no goal parameter); a fleet's goals are its
    vehicles'. `planner` False: no planner (the NMPC flies a reference of its own, e.g. the
    spiral). `overrides`: see the module docstring; a name that is no node of the stack is a
    ValueError."""
    if clock not in ('lockstep', 'real_time'):
        raise ValueError(f'clock must be lockstep or real_time, not {clock!r}')
    if fleet is not None and namespace:
        raise ValueError('a fleet namespaces each drone by its name: no namespace')
    sim_time = clock == 'lockstep'
    table1 = config('core_pkg', 'quadrotor_model')     # after each node's own file (README)
    sim = {'world': str(world), 'clock_mode': clock}
    if fleet is not None:
        sim.update({'vehicles': [str(v['name']) for v in fleet],
                    'vehicle_starts': fleet_start_values(fleet), 'vehicle_lookahead': lookahead})
    nodes = [NodeSpec('sim_pkg', SIM, (config('sim_pkg', SIM), table1), sim,
                      namespace=namespace)]
    drones = ([(f'/{v["name"]}', v.get('goal'), (('obstacles', 'static_obstacles'),))
               for v in fleet] if fleet is not None else [(namespace, goal, ())])
    for ns, drone_goal, planner_remaps in drones:
        managed = []
        if planner:
            params = {'use_sim_time': sim_time, 'autostart': False}
            if drone_goal is not None:
                params.update({'use_goal_param': True,
                               'goal': [float(x) for x in drone_goal]})
            managed.append(NodeSpec('planner_pkg', PLANNER, (config('planner_pkg', PLANNER),),
                                    params, planner_remaps, ns))
        managed.append(NodeSpec('mpc_pkg', NMPC, (config('mpc_pkg', NMPC), table1),
                                {'use_sim_time': sim_time, 'autostart': False}, namespace=ns))
        nodes += managed + [NodeSpec('planner_pkg', MANAGER, (),
                                     {'node_names': [n.name for n in managed]}, namespace=ns)]
    return apply_overrides(nodes, overrides or {})


def apply_overrides(nodes: list[NodeSpec], overrides: Mapping[str, Mapping]) -> list[NodeSpec]:
    """`nodes` with each node's `overrides[name]` after its own parameters."""
    unknown = set(overrides) - {n.name for n in nodes}
    if unknown:
        raise ValueError(f'overrides for nodes not in the stack: {sorted(unknown)}')
    return [NodeSpec(n.package, n.executable, n.params_files,
                     {**n.params, **overrides.get(n.name, {})}, n.remaps, n.namespace)
            for n in nodes]


def managed_nodes(nodes: list[NodeSpec], namespace: str = '') -> list[str]:
    """The fully qualified names of the managed nodes of the drone in `namespace`, in the
    bring-up order its lifecycle manager has (`node_names`)."""
    [manager] = [n for n in nodes if n.name == MANAGER and n.namespace == namespace]
    return [f'{namespace.rstrip("/")}/{name}' for name in manager.params['node_names']]


class SetParameter(argparse.Action):
    """A command-line flag that sets node parameters (one line per flag):
    ``add_argument('--sensor', action=SetParameter, dest='quadrotor_sim.sensor_model')`` sets
    the simulator's `sensor_model` to the flag's value; with ``nargs=0, const={NODE: {NAME:
    VALUE}}`` a bare flag sets those values (``--no-map``). `overrides(args)` collects them."""

    def __init__(self, option_strings, dest, nargs=None, const=None, **kwargs):
        super().__init__(option_strings, dest, nargs=nargs, const=const,
                         default=argparse.SUPPRESS, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        found = dict(getattr(namespace, 'node_overrides', {}))
        if self.nargs == 0:
            updates = self.const
        else:
            node, name = self.dest.split('.', 1)
            updates = {node: {name: values}}
        for node, params in updates.items():
            found[node] = {**found.get(node, {}), **params}
        namespace.node_overrides = found


def overrides(args: argparse.Namespace) -> dict:
    """The node parameters the SetParameter flags of `args` set (node -> {name: value})."""
    return dict(getattr(args, 'node_overrides', {}))
