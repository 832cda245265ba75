"""Several vehicles in one simulated world (issue 13 part 1): the fleet core without ROS, the
simulator's lockstep over several vehicles (it waits for every one and names a silent one), and
the README's fleet flight (tools/demo.py --drones 3: one simulator, a planner and an NMPC per
drone under its namespace) checked from the recorded bag: three drones swap places through a
common crossing point beside paper_obstacles' cylinder, every one reaches its goal within the
Table 1 bounds, keeps d_safe from the obstacles and d_safe between the bodies of any two drones,
and the same flight is flown again, step for step, on a loaded machine."""
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parent.parent
NAMES = ('drone1', 'drone2', 'drone3')


# --- the core (sim_pkg.sim.fleet), no ROS ----------------------------------------------------
def test_fleet_parameters_are_checked_and_give_the_starts():
    from core_pkg import schema as sch
    from sim_pkg.sim.fleet import fleet_starts
    from sim_pkg.sim.sim_params import SimParameters
    with pytest.raises(ValueError, match='unique'):
        sch.build(SimParameters, {'vehicles': ['a', 'a']})
    with pytest.raises(ValueError, match='ROS name tokens'):
        sch.build(SimParameters, {'vehicles': ['drone-1']})
    with pytest.raises(ValueError, match='4 values'):
        sch.build(SimParameters, {'vehicles': ['a', 'b'], 'vehicle_starts': [0.0, 0.0, 1.0, 0.0]})
    p = sch.build(SimParameters, {'vehicles': ['a', 'b'],
                                  'vehicle_starts': [1.0, 2.0, 3.0, 0.5, 4.0, 5.0, 6.0, 0.0]})
    starts = fleet_starts(p.vehicles, p.vehicle_starts, np.zeros(3), 0.0)
    assert [(n, s.tolist(), y) for n, s, y in starts] == [('a', [1.0, 2.0, 3.0], 0.5),
                                                         ('b', [4.0, 5.0, 6.0], 0.0)]
    row = fleet_starts(('a', 'b'), (), np.array([0.0, 0.0, 2.0]), 0.1)
    assert [s.tolist() for _n, s, _y in row] == [[0.0, 0.0, 2.0], [0.0, 2.0, 2.0]]
    assert fleet_starts((), (), np.array([1.0, 1.0, 1.0]), 0.0)[0][0] == ''   # today's vehicle


def test_neighbours_appear_as_points_of_their_body_sphere():
    from sim_pkg.sim.fleet import nearest_vehicles, neighbour_points
    positions = np.array([[0.0, 0.0, 2.0], [3.0, 4.0, 2.0], [30.0, 0.0, 2.0]])
    pts = neighbour_points(positions, 0, r_det=10.0, radius=0.5)
    assert len(pts) == 7                          # the vehicle 30 m away is out of range
    d = np.linalg.norm(pts - positions[0], axis=1)
    assert d.min() == pytest.approx(5.0 - 0.5)    # the nearest point of the sphere, exactly
    assert np.allclose(np.linalg.norm(pts - positions[1], axis=1), 0.5)
    # moving at 2 m/s towards vehicle 0: also where it will be in 0.25 .. 1 s
    v = np.array([[0.0, 0.0, 0.0], [-1.2, -1.6, 0.0], [0.0, 0.0, 0.0]])
    ahead = neighbour_points(positions, 0, 10.0, 0.5, v, lookahead=1.0)
    assert len(ahead) == 7 + 4
    assert np.linalg.norm(ahead - positions[0], axis=1).min() == pytest.approx(5.0 - 2.0 - 0.5)
    distance, nearest = nearest_vehicles(positions)
    assert distance.tolist() == pytest.approx([5.0, 5.0, np.hypot(27.0, 4.0)])
    assert nearest.tolist() == [1, 0, 1]
    assert nearest_vehicles(positions[:1])[0].tolist() == [np.inf]


# --- the simulator in lockstep with two vehicles --------------------------------------------
@pytest.mark.ros
def test_lockstep_fleet_waits_for_every_vehicle_and_names_the_silent_one(ros_node, procs):
    """Both vehicles answer steps 0..4, then only alpha: the fleet stays at step 5 (it never
    steps without beta), re-announces it, and names beta in SimStatus.waiting_for and its
    lockstep_timeouts; alpha is not counted late. Topics per vehicle, one /clock."""
    from msgs_pkg.msg import RotorThrust, SimStatus
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from ros_processes import spin_until
    from std_msgs.msg import Header
    status = {n: [] for n in ('alpha', 'beta')}
    odom = {n: [] for n in status}
    for n in status:
        ros_node.create_subscription(SimStatus, f'/{n}/sim_status', status[n].append, 100)
        ros_node.create_subscription(Odometry, f'/{n}/odom', odom[n].append, 100)
    clock = []
    ros_node.create_subscription(Clock, '/clock', clock.append, 100)
    pubs = {n: ros_node.create_publisher(RotorThrust, f'/{n}/rotor_thrusts', 10) for n in status}
    sim = procs('sim_pkg', 'quadrotor_sim', params={
        'world': 'empty', 'clock_mode': 'lockstep', 'lockstep_timeout': 0.2,
        'lockstep_give_up': 0.0, 'vehicles': ['alpha', 'beta'],
        'vehicle_starts': [0.0, 0.0, 2.0, 0.0, 3.0, 4.0, 2.0, 0.0]})
    assert spin_until(ros_node, lambda: all(status.values()) and all(odom.values()) and all(
        p.get_subscription_count() for p in pubs.values()), 30.0), sim.output()
    assert status['beta'][-1].vehicle == 'beta' and status['alpha'][-1].nearest_vehicle == 'beta'
    assert status['alpha'][-1].vehicle_distance == pytest.approx(5.0)
    assert status['alpha'][-1].fleet_min_distance == pytest.approx(5.0)
    assert odom['beta'][-1].pose.pose.position.y == pytest.approx(4.0)

    def answer(names, step):
        """Send the hover command of `step` for `names` until the fleet is at step + 1."""
        for _ in range(50):
            for n in names:
                for m in status[n][-1:]:
                    if m.step == step:
                        pubs[n].publish(RotorThrust(
                            header=Header(stamp=m.header.stamp, frame_id='base_link'),
                            thrust=[1.962] * 4))
            if spin_until(ros_node, lambda: status['alpha'][-1].step > step, 0.2):
                return

    for step in range(5):
        answer(('alpha', 'beta'), step)
    assert status['alpha'][-1].step == 5, sim.output()
    for m in status['alpha'][-1:]:                 # alpha answers step 5, beta stays silent
        pubs['alpha'].publish(RotorThrust(header=Header(stamp=m.header.stamp,
                                                        frame_id='base_link'), thrust=[1.962] * 4))
    assert spin_until(ros_node, lambda: status['beta'][-1].lockstep_timeouts >= 1, 10.0)
    assert spin_until(ros_node, lambda: status['alpha'][-1].waiting_for == ['beta'], 5.0)
    last = status['alpha'][-1]
    assert last.step == 5 and last.lockstep_timeouts == 0 and last.lockstep_holds == 0
    assert max(m.step for n in status for m in status[n]) == 5      # never stepped without beta
    assert len({c.clock.sec * 10 ** 9 + c.clock.nanosec for c in clock}) == 6   # steps 0..5
    assert 'rotor_thrusts of beta' in sim.output()


@pytest.mark.ros
@pytest.mark.parametrize('params, reason', [
    ({'vehicles': ['drone1', 'drone1']}, 'vehicles must be unique'),
    ({'vehicles': ['a', 'b'], 'vehicle_starts': [0.0, 0.0, 1.0]}, '4 values'),
])
def test_a_bad_fleet_gives_one_fatal_line_and_exit_1(procs, params, reason):
    sim = procs('sim_pkg', 'quadrotor_sim', params={'world': 'empty', **params})
    assert sim.wait(timeout=20.0) == 1, sim.output()
    out = sim.output()
    assert out.count('[FATAL]') == 1 and reason in out and 'Traceback' not in out, out


# --- the fleet flight -----------------------------------------------------------------------
def fly_fleet(tmp_path, hog=False):
    bag = tmp_path / 'bag'
    cmd = [sys.executable, str(REPO / 'tools' / 'demo.py'), '--no-figures', '--drones', '3',
           '--out', str(bag)]
    load = subprocess.Popen([sys.executable, '-c', 'while 1: pass']) if hog else None
    try:
        run = subprocess.run(cmd, capture_output=True, text=True, timeout=600,
                             env=os.environ.copy())
    finally:
        if load is not None:
            load.kill()
            load.wait()
    return run, bag


@pytest.fixture(scope='module')
def crossing(fleet_demo):
    return fleet_demo


def _stamp(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


@pytest.mark.ros
@pytest.mark.slow
def test_three_drones_swap_places_through_a_crossing(crossing):
    from mpc_pkg.nmpc_params import NmpcParameters
    from sim_pkg.analysis.plot_run import read_run
    from core_pkg.model.quadrotor_model import QuadrotorParams
    from test_scenarios import check_flight
    run, bag = crossing
    d_safe, arm = NmpcParameters().d_safe, QuadrotorParams().arm_length
    xyz = lambda p: np.array([p.x, p.y, p.z])  # noqa: E731
    crossing_point = np.array([24.0, 12.0, 4.0])   # tools/demo.py CROSSINGS['paper_obstacles']
    positions = {}
    for name in NAMES:
        data = read_run(bag, f'/{name}')
        start = xyz(data['odom'][0].pose.pose.position)
        goal = xyz(data['planned_path'][-1].poses[-1].pose.position)
        positions[name] = {_stamp(m): xyz(m.pose.pose.position) for m in data['odom']}
        check_flight(data, goal, clearance_min=d_safe - 0.05)        # goal, Table 1 bounds
        assert data['sim_status'][-1].vehicle == name
        assert data['sim_status'][-1].vehicle_collision_count == 0
        # the swap: from one side of the crossing point to the other, straight through it
        line = goal - start
        assert np.linalg.norm(np.cross(line, crossing_point - start)) / \
            np.linalg.norm(line) < 0.01, (name, start, goal)
        assert np.dot(crossing_point - start, goal - crossing_point) > 0
    # bodies (spheres of arm length) never closer than d_safe, from the odometry alone
    common = sorted(set.intersection(*(set(p) for p in positions.values())))
    assert len(common) > 100
    gap = min(np.linalg.norm(positions[a][k] - positions[b][k]) - 2.0 * arm
              for k in common for i, a in enumerate(NAMES) for b in NAMES[i + 1:])
    assert gap >= d_safe, gap
    assert 'goals reached 3 of 3' in run.stdout and 'vehicle collisions 0' in run.stdout


@pytest.mark.ros
@pytest.mark.slow
def test_the_fleet_flies_the_same_on_a_loaded_machine(crossing, tmp_path):
    """Lockstep with three drones is still a function of its inputs: with a CPU-bound process
    beside it the same rotor thrusts are commanded at every step of every drone (1e-9 N)."""
    from test_scenarios import recorded_steps
    _, bag = crossing
    run, loaded = fly_fleet(tmp_path, hog=True)
    assert run.returncode == 0, run.stdout + run.stderr
    topics = tuple(f'/{n}/rotor_thrusts' for n in NAMES)
    a, b = recorded_steps(bag, topics), recorded_steps(loaded, topics)
    for t in topics:
        ta, tb = {}, {}
        for k, _raw, m in a[t]:
            ta.setdefault(k, np.array(m.thrust))
        for k, _raw, m in b[t]:
            tb.setdefault(k, np.array(m.thrust))
        common = sorted(set(ta) & set(tb))
        assert min(ta) == min(tb) == 0 and len(common) > 100
        assert max(float(np.abs(ta[k] - tb[k]).max()) for k in common) <= 1e-9, t


# --- the launch file's fleet ----------------------------------------------------------------
def test_launch_file_takes_a_fleet_file(monkeypatch):
    """flight.launch.py fleet:=FILE describes one simulator with the file's vehicles and a
    planner (on static_obstacles) and an NMPC per drone in its namespace, with declared
    parameters only; without a fleet file it describes today's single stack only."""
    from ament_index_python.packages import get_package_share_directory
    from mpc_pkg.nmpc_params import NmpcParameters
    from planner_pkg.lifecycle_params import LifecycleManagerParameters
    from planner_pkg.planner_params import PlannerParameters
    from core_pkg import schema
    from sim_pkg.sim.fleet import read_fleet_file
    from sim_pkg.sim.sim_params import SimParameters
    from test_launch_file import interpret, load_description
    fleet_file = Path(get_package_share_directory('sim_pkg')) / 'config' / 'fleet_crossing3.yaml'
    _, single, _ = interpret(load_description(monkeypatch), {})
    assert [(n[1], n[4]) for n in single] == [
        ('quadrotor_sim', ''), ('hlt_planner', ''), ('nmpc_controller', ''),
        ('lifecycle_manager', '')]
    _, nodes, _ = interpret(load_description(monkeypatch), {'fleet': str(fleet_file)})
    vehicles = read_fleet_file(fleet_file)
    names = [v['name'] for v in vehicles]
    assert names == list(NAMES)
    from demo import fleet_layout                  # the file is ./demo.sh --drones 3
    for mine, theirs in zip(vehicles, fleet_layout('crossing', 3, 'paper_obstacles')):
        assert mine['name'] == theirs['name']
        assert np.allclose(mine['start'], theirs['start']) and np.allclose(mine['goal'],
                                                                           theirs['goal'])
    found = [(n[1], n[4]) for n in nodes]
    assert found == [('quadrotor_sim', '')] + [
        (exe, f'/{n}') for n in names
        for exe in ('hlt_planner', 'nmpc_controller', 'lifecycle_manager')]
    schemas = {'quadrotor_sim': SimParameters, 'hlt_planner': PlannerParameters,
               'nmpc_controller': NmpcParameters, 'lifecycle_manager': LifecycleManagerParameters}
    for _package, exe, _files, all_params, ns, remaps in nodes:
        params = {k: v for k, v in all_params.items() if k != 'use_sim_time'}
        assert schema.errors(schemas[exe], params) == [], params
        if exe in ('hlt_planner', 'nmpc_controller'):
            assert params['autostart'] is False         # brought up by the drone's manager
        if exe == 'lifecycle_manager':
            assert params['node_names'] == ['hlt_planner', 'nmpc_controller']
        if exe == 'hlt_planner':
            assert remaps == [('obstacles', 'static_obstacles')]
            goal = next(v['goal'] for v in vehicles if f"/{v['name']}" == ns)
            assert params['goal'] == goal
    sim = nodes[0][3]
    assert sim['vehicles'] == names and len(sim['vehicle_starts']) == 4 * len(names)
