"""sim_pkg's flight.launch.py, checked without the `launch` package (it is not installable here).

The installed launch file is executed against a small stand-in for the parts of `launch` and
`launch_ros` it uses; the stand-in resolves launch arguments, Python expressions and parameter
overrides the way launch_ros does (override strings are parsed as YAML), and the nodes it
describes are then started as real processes with exactly those executables, parameter files,
overrides and namespace. The stack must come up as the launch file promises: the simulator in
lockstep publishing /clock, the planner planning to the launch file's goal, the controller
commanding thrusts, all under the requested namespace.
"""
import importlib.util
import sys
import types
from pathlib import Path

import numpy as np
import pytest
import yaml

pytestmark = pytest.mark.ros


class LaunchConfiguration:
    """A substitution: the launch argument of that name."""

    def __init__(self, name):
        self.name = name

    def resolve(self, args):
        return args[self.name]


class _Recorded:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


def _stand_in_modules():
    """Modules named like launch's, holding recording classes."""
    classes = {
        'launch': {'LaunchDescription': type('LaunchDescription', (_Recorded,), {})},
        'launch.actions': {n: type(n, (_Recorded,), {}) for n in
                           ('DeclareLaunchArgument', 'ExecuteProcess', 'OpaqueFunction')},
        'launch.conditions': {'IfCondition': type('IfCondition', (_Recorded,), {})},
        'launch.substitutions': {'LaunchConfiguration': LaunchConfiguration},
        'launch_ros': {},
        'launch_ros.actions': {'Node': type('Node', (_Recorded,), {})},
    }
    mods = {}
    for name, members in classes.items():
        mod = types.ModuleType(name)
        mod.__dict__.update(members)
        mods[name] = mod
    return mods


def _launch_file() -> Path:
    from ament_index_python.packages import get_package_share_directory
    return Path(get_package_share_directory('sim_pkg')) / 'launch' / 'flight.launch.py'


def load_description(monkeypatch):
    for name, mod in _stand_in_modules().items():
        monkeypatch.setitem(sys.modules, name, mod)
    spec = importlib.util.spec_from_file_location('flight_launch', _launch_file())
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.generate_launch_description()


def interpret(description, overrides):
    """(launch arguments, [(package, executable, params_files, params, namespace, remaps)],
    [(ExecuteProcess command, enabled)]): the launch file's OpaqueFunction called with a
    context holding the launch arguments, as launch does."""
    entities = description.args[0]
    args = {e.args[0]: e.kwargs['default_value'] for e in entities
            if type(e).__name__ == 'DeclareLaunchArgument'}
    unknown = set(overrides) - set(args)
    assert not unknown, f'not launch arguments: {unknown}'
    args.update(overrides)
    context = type('Context', (), {'launch_configurations': args})()
    nodes, processes = [], []
    for e in entities:
        if type(e).__name__ == 'OpaqueFunction':
            for action in e.kwargs['function'](context):
                files, params = [], {}
                for item in action.kwargs.get('parameters', []):
                    if isinstance(item, dict):
                        params.update(item)
                    else:
                        files.append(Path(item))
                nodes.append((action.kwargs['package'], action.kwargs['executable'], files,
                              params, action.kwargs.get('namespace') or '',
                              action.kwargs.get('remappings', [])))
        elif type(e).__name__ == 'ExecuteProcess':
            condition = e.kwargs.get('condition')
            enabled = condition is None or yaml.safe_load(condition.args[0].resolve(args))
            processes.append((e.kwargs['cmd'], enabled))
    return args, nodes, processes


def test_launch_file_is_installed_and_describes_the_stack(monkeypatch):
    from ros_processes import executable
    args, nodes, processes = interpret(load_description(monkeypatch), {})
    assert [(n[0], n[1]) for n in nodes] == [('sim_pkg', 'quadrotor_sim'),
                                            ('planner_pkg', 'hlt_planner'),
                                            ('mpc_pkg', 'nmpc_controller'),
                                            ('planner_pkg', 'lifecycle_manager')]
    for package, name, files, params, _ns, _remaps in nodes:
        executable(package, name)                           # what `ros2 run` would start
        if name == 'lifecycle_manager':                     # no parameter file of its own
            continue
        assert files and all(f.is_file() and f.parent.name == 'config' for f in files), files
        assert set(yaml.safe_load(files[0].read_text())) == {f'/**/{name}'}  # any namespace
        if name in ('quadrotor_sim', 'nmpc_controller'):      # Table 1 from the one model file
            assert [f.name for f in files] == [f'{name}.yaml', 'quadrotor_model.yaml']
    sim, planner, mpc, manager = (n[3] for n in nodes)
    # managed nodes, brought up in order by the lifecycle manager
    assert planner['autostart'] is False and mpc['autostart'] is False
    assert manager == {'node_names': ['hlt_planner', 'nmpc_controller']}
    assert sim == {'world': 'paper_obstacles', 'clock_mode': 'lockstep'}
    assert planner['use_sim_time'] is True and mpc['use_sim_time'] is True  # lockstep -> sim time
    assert planner['use_goal_param'] is True and planner['goal'] == [20.0, 15.0, 6.0]
    assert processes == [(['ros2', 'bag', 'record', '-s', 'mcap', '-a'], False)]
    _, nodes_rt, processes_rt = interpret(load_description(monkeypatch),
                                          {'clock_mode': 'real_time', 'record': 'true'})
    assert nodes_rt[1][3]['use_sim_time'] is False
    assert processes_rt[0][1] is True


@pytest.mark.parametrize('overrides', [
    {}, {'clock_mode': 'real_time', 'namespace': '/drone1'},
    {'sim_params': '{obstacles_rate: 10.0, world_resolution: 0.5}'},
    {'fleet': 'fleet_crossing3.yaml'}])
def test_launch_file_overrides_are_declared_parameters(monkeypatch, overrides):
    """Every override the launch file sets is a parameter of its node's schema (a typo would be
    silently ignored by rclpy), with a value the schema accepts; the nodes are sim_pkg.stack's
    for the same arguments (the demo's description)."""
    from mpc_pkg.nmpc_params import NmpcParameters
    from planner_pkg.lifecycle_params import LifecycleManagerParameters
    from planner_pkg.planner_params import PlannerParameters
    from core_pkg import schema
    from sim_pkg.sim.fleet import read_fleet_file
    from sim_pkg.sim.sim_params import SimParameters
    from sim_pkg.stack import config, stack
    if 'fleet' in overrides:
        overrides = {'fleet': str(config('sim_pkg', 'fleet_crossing3'))}
    args, nodes, _ = interpret(load_description(monkeypatch), overrides)
    schemas = {'quadrotor_sim': SimParameters, 'hlt_planner': PlannerParameters,
               'nmpc_controller': NmpcParameters, 'lifecycle_manager': LifecycleManagerParameters}
    for _package, name, _files, params, _ns, _remaps in nodes:
        names = {n for n, _default, _spec in schema.specs(schemas[name])}
        for key in params:
            assert key == 'use_sim_time' or key in names, f'{name}: {key} is not declared'
        values = {k: v for k, v in params.items() if k != 'use_sim_time'}
        assert schema.errors(schemas[name], values) == [], (name, values)
    specs = stack(args['world'], yaml.safe_load(args['goal']), args['clock_mode'],
                  read_fleet_file(args['fleet']) if args['fleet'] else None, args['namespace'],
                  {'quadrotor_sim': yaml.safe_load(args['sim_params'])})
    assert nodes == [(s.package, s.executable, list(s.params_files), dict(s.params),
                      s.namespace, list(s.remaps)) for s in specs]
    if 'sim_params' in overrides:
        assert nodes[0][3]['obstacles_rate'] == 10.0 and nodes[0][3]['world_resolution'] == 0.5


def test_launch_file_refuses_sim_params_that_are_no_mapping(monkeypatch):
    with pytest.raises(ValueError, match='YAML mapping'):
        interpret(load_description(monkeypatch), {'sim_params': '[1, 2]'})


def test_launched_stack_flies_under_a_namespace(monkeypatch, ros_node, procs):
    from msgs_pkg.msg import MpcStatus, RotorThrust
    from nav_msgs.msg import Path as PathMsg
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from ros_processes import spin_until
    ns = '/drone_launch'
    goal = [12.0, 3.0, 4.0]
    _, nodes, _ = interpret(load_description(monkeypatch),
                            {'namespace': ns, 'goal': str(goal)})
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    paths, thrusts, status, clock = [], [], [], []
    ros_node.create_subscription(PathMsg, ns + '/planned_path', paths.append, latched)
    ros_node.create_subscription(RotorThrust, ns + '/rotor_thrusts', thrusts.append, 10)
    ros_node.create_subscription(MpcStatus, ns + '/mpc_status', status.append, 10)
    ros_node.create_subscription(Clock, '/clock', clock.append, 10)
    started = [procs(package, name, params_file=files, params=params,
                     ros_args=['-r', f'__ns:={namespace}'])
               for package, name, files, params, namespace, _remaps in nodes]
    logs = lambda: '\n'.join(p.output() for p in started)  # noqa: E731
    # GOAL_REACHED needs the follower at the end of the path and the vehicle at the goal: the
    # launched stack has flown there (about 9 s of simulated time)
    reached = lambda: any(s.status == MpcStatus.GOAL_REACHED for s in status)  # noqa: E731
    assert spin_until(ros_node, lambda: paths and thrusts and reached(), timeout=90.0), logs()
    end = paths[-1].poses[-1].pose.position
    assert np.allclose([end.x, end.y, end.z], goal, atol=0.2)   # the launch argument's goal
    assert paths[-1].header.frame_id == 'map'
    # the flight can be over before our /clock reader is matched: the stack keeps stepping
    assert spin_until(ros_node, lambda: clock, timeout=10.0), 'lockstep simulator publishes /clock'
    assert all(np.all(np.isfinite(t.thrust)) for t in thrusts)
