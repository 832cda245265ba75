"""The whole stack for users with a full ROS 2 Jazzy install (launch, ros2cli, rosbag2):

    ros2 launch sim_pkg flight.launch.py world:=paper_obstacles goal:='[20.0, 15.0, 6.0]'
    ros2 launch sim_pkg flight.launch.py namespace:=/drone1 record:=true

Same nodes and YAML parameter files as ./demo.sh. With clock_mode:=lockstep (default) the
simulator publishes /clock and the other nodes run on simulated time. The planner and the NMPC
are managed (lifecycle) nodes started unconfigured; planner_pkg's lifecycle_manager brings them
up in order (configure both, then activate both), as Nav2's lifecycle manager does.
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, GroupAction
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import Node, PushRosNamespace


def _config(package, name):
    return os.path.join(get_package_share_directory(package), 'config', f'{name}.yaml')


def generate_launch_description():
    world = LaunchConfiguration('world')
    goal = LaunchConfiguration('goal')
    clock_mode = LaunchConfiguration('clock_mode')
    sim_time = PythonExpression(["'", clock_mode, "' == 'lockstep'"])
    # Table 1, shared by simulator and NMPC; after each node's own file (a file that brings the
    # wildcard /** before a node's own section would override the overrides given later)
    table1 = _config('sim_pkg', 'quadrotor_model')
    return LaunchDescription([
        DeclareLaunchArgument('world', default_value='paper_obstacles'),
        DeclareLaunchArgument('goal', default_value='[20.0, 15.0, 6.0]',
                              description='goal in map (ENU) [m]'),
        DeclareLaunchArgument('clock_mode', default_value='lockstep',
                              description='lockstep or real_time'),
        DeclareLaunchArgument('namespace', default_value=''),
        DeclareLaunchArgument('record', default_value='false',
                              description='also run ros2 bag record -s mcap -a'),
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
        ]),
        ExecuteProcess(cmd=['ros2', 'bag', 'record', '-s', 'mcap', '-a'], output='screen',
                       condition=IfCondition(LaunchConfiguration('record'))),
    ])
