"""sim_pkg.stack: the one description of the stack the demo and the launch file start."""
import argparse

import pytest

from sim_pkg.stack import SetParameter, managed_nodes, overrides, stack

FLEET = [{'name': 'drone1', 'start': [0.0, 0.0, 1.0], 'goal': [5.0, 0.0, 2.0]},
         {'name': 'drone2', 'start': [0.0, 3.0, 1.0], 'goal': [5.0, 3.0, 2.0]}]


def test_one_drone_simulator_first_managed_nodes_in_bring_up_order_then_the_manager():
    nodes = stack('forest', (1.0, 2.0, 3.0), 'lockstep', namespace='/d')
    assert [(n.package, n.executable, n.namespace) for n in nodes] == [
        ('sim_pkg', 'quadrotor_sim', '/d'), ('planner_pkg', 'hlt_planner', '/d'),
        ('mpc_pkg', 'nmpc_controller', '/d'), ('planner_pkg', 'lifecycle_manager', '/d')]
    sim, planner, nmpc, manager = nodes
    assert sim.params == {'world': 'forest', 'clock_mode': 'lockstep'}
    assert planner.params == {'use_sim_time': True, 'autostart': False, 'use_goal_param': True,
                              'goal': [1.0, 2.0, 3.0]}
    assert nmpc.params == {'use_sim_time': True, 'autostart': False}
    assert manager.params == {'node_names': ['hlt_planner', 'nmpc_controller']}
    assert managed_nodes(nodes, '/d') == ['/d/hlt_planner', '/d/nmpc_controller']
    assert planner.fqn == '/d/hlt_planner' and planner.ros_args() == ['-r', '__ns:=/d']
    # Table 1 after the node's own file, for the two nodes that fly the model
    assert [f.name for f in sim.params_files] == ['quadrotor_sim.yaml', 'quadrotor_model.yaml']
    assert [f.name for f in nmpc.params_files] == ['nmpc_controller.yaml',
                                                   'quadrotor_model.yaml']
    assert [f.name for f in planner.params_files] == ['hlt_planner.yaml']
    assert all(f.is_file() for n in nodes for f in n.params_files)


def test_real_time_no_goal_no_planner():
    nodes = stack(goal=None, clock='real_time', planner=False)
    assert [n.executable for n in nodes] == ['quadrotor_sim', 'nmpc_controller',
                                             'lifecycle_manager']
    assert nodes[1].params['use_sim_time'] is False and nodes[1].fqn == '/nmpc_controller'
    assert nodes[2].params == {'node_names': ['nmpc_controller']}
    assert 'goal' not in stack(goal=None)[1].params


def test_fleet_one_simulator_and_per_drone_planner_nmpc_and_manager():
    nodes = stack('paper_obstacles', fleet=FLEET, lookahead=0.5)
    assert [(n.executable, n.namespace) for n in nodes] == [('quadrotor_sim', '')] + [
        (exe, f'/drone{k}') for k in (1, 2)
        for exe in ('hlt_planner', 'nmpc_controller', 'lifecycle_manager')]
    sim = nodes[0].params
    assert sim['vehicles'] == ['drone1', 'drone2'] and sim['vehicle_lookahead'] == 0.5
    assert len(sim['vehicle_starts']) == 8
    planner = nodes[4]
    assert planner.params['goal'] == [5.0, 3.0, 2.0]
    assert planner.remaps == (('obstacles', 'static_obstacles'),)
    assert planner.ros_args() == ['-r', 'obstacles:=static_obstacles', '-r', '__ns:=/drone2']
    assert managed_nodes(nodes, '/drone2') == ['/drone2/hlt_planner', '/drone2/nmpc_controller']


def test_overrides_come_after_the_stack_values_and_must_name_a_node():
    nodes = stack(overrides={'quadrotor_sim': {'paused': True, 'clock_mode': 'real_time'},
                             'nmpc_controller': {'compiled': False}})
    assert nodes[0].params == {'world': 'paper_obstacles', 'clock_mode': 'real_time',
                               'paused': True}
    assert nodes[2].params['compiled'] is False
    fleet = stack(fleet=FLEET, overrides={'nmpc_controller': {'mode': 'path'}})
    assert [n.params.get('mode') for n in fleet if n.name == 'nmpc_controller'] == ['path'] * 2
    with pytest.raises(ValueError, match='quadrotor_simm'):
        stack(overrides={'quadrotor_simm': {'paused': True}})
    with pytest.raises(ValueError, match='clock'):
        stack(clock='warp')
    with pytest.raises(ValueError, match='namespace'):
        stack(fleet=FLEET, namespace='/x')


def test_set_parameter_flags_collect_overrides_one_line_each():
    ap = argparse.ArgumentParser()
    ap.add_argument('--sensor', action=SetParameter, dest='quadrotor_sim.sensor_model')
    ap.add_argument('--no-map', action=SetParameter, nargs=0,
                    const={'quadrotor_sim': {'publish_map': False},
                           'hlt_planner': {'plan_without_map': True}})
    ap.add_argument('--rate', action=SetParameter, type=float,
                    dest='quadrotor_sim.obstacles_rate')
    assert overrides(ap.parse_args([])) == {}
    assert overrides(ap.parse_args(['--sensor', 'lidar', '--no-map', '--rate', '10'])) == {
        'quadrotor_sim': {'sensor_model': 'lidar', 'publish_map': False, 'obstacles_rate': 10.0},
        'hlt_planner': {'plan_without_map': True}}
