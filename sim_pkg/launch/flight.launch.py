"""The whole stack for users with a full ROS 2 Jazzy install (launch, ros2cli, rosbag2):

    ros2 launch sim_pkg flight.launch.py world:=paper_obstacles goal:='[20.0, 15.0, 6.0]'
    ros2 launch sim_pkg flight.launch.py namespace:=/drone1 record:=true
    ros2 launch sim_pkg flight.launch.py fleet:=<share/sim_pkg>/config/fleet_crossing3.yaml

Same nodes and YAML parameter files as ./demo.sh. With clock_mode:=lockstep (default) the
simulator publishes /clock and the other nodes run on simulated time. The planner and the NMPC
are managed (lifecycle) nodes started unconfigured; planner_pkg's lifecycle_manager brings them
up in order (configure both, then activate both), as Nav2's lifecycle manager does.
simulator publishes /clock and the other nodes run on simulated time. With a fleet file
(``fleet:=FILE``: names, starts, goals; ``sim_pkg.sim.fleet.read_fleet_file``) one simulator
flies every vehicle and each drone gets a planner and an NMPC under ``/<name>`` (the planner
on ``static_obstacles``: the cloud without the other drones), as ``./demo.sh --fleet FILE``.
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, GroupAction, OpaqueFunction
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import Node, PushRosNamespace


def _config(package, name):
    return os.path.join(get_package_share_directory(package), 'config', f'{name}.yaml')


def fleet_nodes(context):
    """The fleet of the launch argument ``fleet`` (none without one): the simulator with
    ``vehicles`` / ``vehicle_starts``, per drone a planner and an NMPC in its namespace."""
    from sim_pkg.sim.fleet import fleet_start_values, read_fleet_file
    path = context.launch_configurations.get('fleet', '')
    if not path:
        return []
    vehicles = read_fleet_file(path)
    clock_mode = context.launch_configurations['clock_mode']
    sim_time = clock_mode == 'lockstep'
    table1 = _config('core_pkg', 'quadrotor_model')
    nodes = [Node(package='sim_pkg', executable='quadrotor_sim', output='screen',
                  parameters=[_config('sim_pkg', 'quadrotor_sim'), table1,
                              {'world': context.launch_configurations['world'],
                               'clock_mode': clock_mode,
                               'vehicles': [str(v['name']) for v in vehicles],
                               'vehicle_starts': fleet_start_values(vehicles),
                               'vehicle_lookahead': 1.0}])]
    for v in vehicles:
        nodes += [
            Node(package='planner_pkg', executable='hlt_planner', output='screen',
                 namespace=str(v['name']), remappings=[('obstacles', 'static_obstacles')],
                 parameters=[_config('planner_pkg', 'hlt_planner'),
                             {'use_sim_time': sim_time, 'use_goal_param': True,
                              'goal': [float(x) for x in v['goal']], 'autostart': False}]),
            Node(package='mpc_pkg', executable='nmpc_controller', output='screen',
                 namespace=str(v['name']),
                 parameters=[_config('mpc_pkg', 'nmpc_controller'), table1,
                             {'use_sim_time': sim_time, 'autostart': False}]),
            Node(package='planner_pkg', executable='lifecycle_manager', output='screen',
                 namespace=str(v['name']),
                 parameters=[{'node_names': ['hlt_planner', 'nmpc_controller']}])]
    return nodes


def generate_launch_description():
    world = LaunchConfiguration('world')
    goal = LaunchConfiguration('goal')
    clock_mode = LaunchConfiguration('clock_mode')
    sim_time = PythonExpression(["'", clock_mode, "' == 'lockstep'"])
    # Table 1, shared by simulator and NMPC; after each node's own file (a file that brings the
    # wildcard /** before a node's own section would override the overrides given later)
    table1 = _config('core_pkg', 'quadrotor_model')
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
        GroupAction([
            PushRosNamespace(LaunchConfiguration('namespace')),
            Node(package='sim_pkg', executable='quadrotor_sim', output='screen',
                 parameters=[_config('sim_pkg', 'quadrotor_sim'), table1,
                             {'world': world, 'clock_mode': clock_mode}]),
            Node(package='planner_pkg', executable='hlt_planner', output='screen',
                 parameters=[_config('planner_pkg', 'hlt_planner'),
                             {'use_sim_time': sim_time, 'use_goal_param': True, 'goal': goal,
                              'autostart': False}]),
            Node(package='mpc_pkg', executable='nmpc_controller', output='screen',
                 parameters=[_config('mpc_pkg', 'nmpc_controller'), table1,
                             {'use_sim_time': sim_time, 'autostart': False}]),
            Node(package='planner_pkg', executable='lifecycle_manager', output='screen',
                 parameters=[{'node_names': ['hlt_planner', 'nmpc_controller']}]),
        ], condition=IfCondition(PythonExpression(["'", LaunchConfiguration('fleet'),
                                                   "' == ''"]))),
        OpaqueFunction(function=fleet_nodes),
        ExecuteProcess(cmd=['ros2', 'bag', 'record', '-s', 'mcap', '-a'], output='screen',
                       condition=IfCondition(LaunchConfiguration('record'))),
    ])
