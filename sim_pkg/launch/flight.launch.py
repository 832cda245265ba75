"""The whole stack for users with a full ROS 2 Jazzy install (launch, ros2cli, rosbag2):

    ros2 launch sim_pkg flight.launch.py world:=paper_obstacles goal:='[20.0, 15.0, 6.0]'
    ros2 launch sim_pkg flight.launch.py namespace:=/drone1 record:=true
    ros2 launch sim_pkg flight.launch.py fleet:=<share/sim_pkg>/config/fleet_crossing3.yaml
    ros2 launch sim_pkg flight.launch.py sim_params:='{obstacles_rate: 10.0}'

The nodes are sim_pkg.stack's, as ./demo.sh starts them: the same executables, YAML parameter
files, overrides, remaps and namespaces. With clock_mode:=lockstep (default) the simulator
publishes /clock and the other nodes run on simulated time. The planner and the NMPC are managed
(lifecycle) nodes started unconfigured; planner_pkg's lifecycle_manager brings them up in order
(configure both, then activate both) and, on Ctrl-C, takes them down in reverse order, as Nav2's
lifecycle manager does. With a fleet file (``fleet:=FILE``: names, starts, goals;
``sim_pkg.sim.fleet.read_fleet_file``) one simulator flies every vehicle and each drone gets a
planner, an NMPC and a lifecycle manager under ``/<name>``. ``sim_params`` (a YAML mapping)
overrides simulator parameters.
"""
import yaml
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, OpaqueFunction
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def stack_nodes(context):
    """The launch_ros Nodes of sim_pkg.stack.stack for the launch arguments."""
    from sim_pkg.sim.fleet import read_fleet_file
    from sim_pkg.stack import SIM, stack
    args = context.launch_configurations
    sim_params = yaml.safe_load(args['sim_params']) or {}
    if not isinstance(sim_params, dict):
        raise ValueError(f"sim_params must be a YAML mapping, not {args['sim_params']!r}")
    specs = stack(world=args['world'], goal=yaml.safe_load(args['goal']),
                  clock=args['clock_mode'], namespace=args['namespace'],
                  fleet=read_fleet_file(args['fleet']) if args['fleet'] else None,
                  overrides={SIM: sim_params})
    return [Node(package=s.package, executable=s.executable, output='screen',
                 namespace=s.namespace or None, remappings=list(s.remaps),
                 parameters=[str(f) for f in s.params_files] + [dict(s.params)])
            for s in specs]


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument('world', default_value='paper_obstacles'),
        DeclareLaunchArgument('goal', default_value='[20.0, 15.0, 6.0]',
                              description='goal in map (ENU) [m]'),
        DeclareLaunchArgument('clock_mode', default_value='lockstep',
                              description='lockstep or real_time'),
        DeclareLaunchArgument('namespace', default_value=''),
        DeclareLaunchArgument('record', default_value='false',
                              description='also run ros2 bag record -s mcap -a'),
        DeclareLaunchArgument('fleet', default_value='',
                              description='fleet file (names, starts, goals): one simulator, a '
                                          'planner and an NMPC per drone; empty = one stack'),
        DeclareLaunchArgument('sim_params', default_value='{}',
                              description='simulator parameters (YAML mapping), e.g. '
                                          "'{obstacles_rate: 10.0}'"),
        OpaqueFunction(function=stack_nodes),
        ExecuteProcess(cmd=['ros2', 'bag', 'record', '-s', 'mcap', '-a'], output='screen',
                       condition=IfCondition(LaunchConfiguration('record'))),
    ])
