"""Interfaces C (/diagnostics) and D (marker topics) of the real node processes: levels against
faults (a start in collision -> ERROR, odometry lost -> WARN), the markers of a lockstep flight,
and every topic of the Foxglove layout live or in the sample bags."""
import numpy as np
import pytest

pytestmark = pytest.mark.ros

OK, WARN, ERROR = b'\x00', b'\x01', b'\x02'
NS = ['-r', '__ns:=/drone1']


def watch_diagnostics(ros_node):
    """The newest DiagnosticStatus per status name, and every status received."""
    from diagnostic_msgs.msg import DiagnosticArray
    latest, history = {}, []

    def on(msg):
        for s in msg.status:
            latest[s.name] = s
            history.append(s)
    ros_node.create_subscription(DiagnosticArray, '/diagnostics', on, 50)
    return latest, history


def latched_markers(ros_node, topic, store):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from visualization_msgs.msg import MarkerArray
    ros_node.create_subscription(MarkerArray, topic, lambda m: store.append(m), QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL))


def values(status):
    return {kv.key: kv.value for kv in status.values}


def test_simulator_start_in_collision_is_error_and_its_markers(ros_node, procs, tmp_path):
    from ros_processes import spin_until
    from visualization_msgs.msg import Marker
    sim = procs('sim_pkg', 'quadrotor_sim', params={
        'world': 'paper_obstacles', 'clock_mode': 'real_time', 'start_from_world': False,
        'initial_position': [0.0, 0.0, 0.1]},           # 0.1 m above the ground < 0.25 m
        ros_args=NS)
    rec = procs('sim_pkg', 'bag_record', args=[tmp_path / 'bag', 'odom', 'sim_status'],
                ros_args=NS)
    latest, _ = watch_diagnostics(ros_node)
    world_map, obstacles = [], []
    latched_markers(ros_node, '/drone1/quadrotor_sim/markers/map', world_map)
    from visualization_msgs.msg import MarkerArray
    ros_node.create_subscription(MarkerArray, '/drone1/quadrotor_sim/markers/obstacles',
                                 obstacles.append, 10)
    # namespaced: the status is named after the node, /diagnostics stays absolute
    assert spin_until(ros_node, lambda: '/drone1/quadrotor_sim' in latest and world_map
                      and obstacles, 30.0), sim.output()
    s = latest['/drone1/quadrotor_sim']
    assert s.level == ERROR and s.hardware_id == 'sim', s
    assert 'in collision: clearance 0.100 m' in s.message
    assert 'no rotor_thrusts yet' in s.message              # and the command input is missing
    v = values(s)
    assert v['in_collision'] == 'true' and float(v['clearance_m']) == pytest.approx(0.1, abs=1e-3)
    assert float(v['odom.rate_hz']) > 5.0                   # real time: 20 Hz of wall stamps
    (m,) = world_map[-1].markers
    assert (m.header.frame_id, m.ns, m.type, m.scale.x) == ('map', 'map', Marker.CUBE_LIST, 0.5)
    cubes = np.array([[p.x, p.y, p.z] for p in m.points])
    from sim_pkg.sim.worlds import load_world
    # every cube centre is within half a voxel diagonal of a true obstacle surface
    assert len(cubes) > 100
    assert np.abs(load_world('paper_obstacles').signed_distance(cubes)).max() <= 0.5 * 3 ** 0.5
    (o,) = obstacles[-1].markers
    near = np.array([[p.x, p.y, p.z] for p in o.points])
    assert o.type == Marker.POINTS and len(near) > 0
    assert np.linalg.norm(near - [0.0, 0.0, 0.1], axis=1).max() <= 10.0 + 0.5 * 3 ** 0.5  # r_det
    # the recorder reports what it records (rates from its counts, wall clock)
    assert spin_until(ros_node, lambda: '/drone1/bag_record' in latest and float(
        values(latest['/drone1/bag_record']).get('/drone1/odom.rate_hz', 0)) > 5.0, 20.0), \
        rec.output()
    r = latest['/drone1/bag_record']
    assert r.level == OK and r.hardware_id == '/drone1'
    assert values(r)['topics'] == '2' and values(r)['write_errors'] == '0'


def test_nmpc_odometry_lost_is_stale_warn(ros_node, procs):
    from ros_processes import spin_until
    sim = procs('sim_pkg', 'quadrotor_sim', params={
        'world': 'empty', 'clock_mode': 'real_time', 'start_from_world': False,
        'initial_position': [0.0, 0.0, 2.0], 'obstacles_rate': 0.0})
    nmpc = procs('mpc_pkg', 'nmpc_controller', params={'mode': 'spiral', 'compiled': False})
    latest, history = watch_diagnostics(ros_node)
    horizon = []
    from visualization_msgs.msg import MarkerArray
    ros_node.create_subscription(MarkerArray, '/nmpc_controller/markers/horizon',
                                 horizon.append, 10)

    def flying():
        s = latest.get('/nmpc_controller')
        return s is not None and int(values(s)['steps']) > 20 and horizon
    assert spin_until(ros_node, flying, 60.0), nmpc.output()
    s = latest['/nmpc_controller']
    assert 'odom' not in s.message and s.hardware_id == '/', s
    v = values(s)
    assert float(v['odom.rate_hz']) > 5.0 and float(v['rotor_thrusts.rate_hz']) > 5.0
    assert 0.0 < float(v['solve_time_p50_ms']) <= float(v['solve_time_p99_ms']) \
        <= float(v['solve_time_max_ms'])
    (m,) = horizon[-1].markers
    assert m.header.frame_id == 'map' and m.ns == 'horizon' and len(m.points) > 10
    sim.stop()                                              # odometry stops
    n = len(history)
    assert spin_until(ros_node, lambda: any(
        'odom stale' in h.message for h in history[n:] if h.name == '/nmpc_controller'), 10.0)
    s = [h for h in history[n:] if 'odom stale' in h.message][-1]
    assert s.level == WARN, s
    assert nmpc.proc.poll() is None


def test_lockstep_flight_publishes_every_marker_and_ok_diagnostics(ros_node, procs):
    """The paper's flight for a few steps: each node reports OK, the planner's markers show the
    path it published and its inflated map, the NMPC's its reference and horizon; every marker
    topic the layout names is in the graph with type MarkerArray."""
    from nav_msgs.msg import Path as PathMsg
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from ros_processes import spin_until
    from visualization_msgs.msg import Marker
    goal = [20.0, 15.0, 6.0]
    procs('sim_pkg', 'quadrotor_sim', params={'world': 'paper_obstacles',
                                              'clock_mode': 'lockstep'})
    planner = procs('planner_pkg', 'hlt_planner', params={
        'use_sim_time': True, 'use_goal_param': True, 'goal': goal})
    nmpc = procs('mpc_pkg', 'nmpc_controller', params={'use_sim_time': True})
    latest, _ = watch_diagnostics(ros_node)
    paths, reference, planned = [], [], []
    latched_markers(ros_node, '/hlt_planner/markers/paths', paths)
    latched_markers(ros_node, '/nmpc_controller/markers/reference', reference)
    ros_node.create_subscription(PathMsg, 'planned_path', planned.append, QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL))
    names = ('/quadrotor_sim', '/hlt_planner', '/nmpc_controller')

    def up():
        return paths and reference and planned and all(
            n in latest and int(values(latest[n]).get('odom.count', 0)) > 40 for n in names[1:])
    assert spin_until(ros_node, up, 90.0), planner.output() + nmpc.output()
    assert spin_until(ros_node, lambda: all(n in latest for n in names), 5.0)
    for n in names[:2]:
        assert latest[n].level == OK, (n, latest[n])
    # the NMPC: OK, unless a loaded machine made its solves slow (a WARN about solve time only)
    s = latest['/nmpc_controller']
    assert s.level == OK or (s.level == WARN and s.message.startswith('solve time p99')), s
    p = values(latest['/hlt_planner'])
    assert p['result'] == 'SUCCESS' and int(p['map_occupied_voxels']) > 1000
    assert float(p['odom.rate_hz']) == pytest.approx(20.0, rel=1e-6)   # stamps: sim time
    assert p['path_count'] == '1'
    by_ns = {m.ns: m for m in paths[-1].markers}
    assert set(by_ns) == {'planned_path', 'waypoints', 'inflated_map'}
    line = np.array([[q.x, q.y, q.z] for q in by_ns['planned_path'].points])
    sent = np.array([[q.pose.position.x, q.pose.position.y, q.pose.position.z]
                     for q in planned[-1].poses])
    assert np.array_equal(line, sent) and by_ns['planned_path'].type == Marker.LINE_STRIP
    assert all(m.header.frame_id == 'map' for m in paths[-1].markers)
    skin = np.array([[q.x, q.y, q.z] for q in by_ns['inflated_map'].points])
    from sim_pkg.sim.worlds import load_world
    # the skin of the map inflated by d_safe = 1 m, thinned to 0.5 m voxels, above the inflated
    # ground (z > 1.5 m): within d_safe + a voxel diagonal of the surfaces, mostly d_safe out
    # (the map holds surface points only, so the obstacles' insides have a skin too)
    d = load_world('paper_obstacles').signed_distance(skin[skin[:, 2] > 1.5])
    assert len(d) > 100 and np.abs(d).max() <= 1.0 + 0.5 * 3 ** 0.5
    assert np.mean(np.abs(d - 1.0) < 0.45) > 0.5
    (ref,) = reference[-1].markers
    ref_pts = np.array([[q.x, q.y, q.z] for q in ref.points])
    assert np.linalg.norm(ref_pts[-1] - goal) < 0.2 and ref.type == Marker.LINE_STRIP
    n = values(latest['/nmpc_controller'])
    # tracking, or already there: how far a lockstep flight has got in wall time is not fixed
    assert n['status'] in ('OK', 'GOAL_REACHED') and int(n['slack_steps']) == 0
    # every marker topic of the Foxglove layout and /diagnostics are in the graph, with their type
    from test_foxglove_layout import layout_names
    _, named, _ = layout_names()
    live = {t for t in named if '/markers/' in t} | {'/diagnostics'}
    assert len(live) == 6, live          # 2 of the simulator, 1 of the planner, 2 of the NMPC
    graph = dict(ros_node.get_topic_names_and_types())
    for t in sorted(live):
        kind = 'diagnostic_msgs/msg/DiagnosticArray' if t == '/diagnostics' else \
            'visualization_msgs/msg/MarkerArray'
        assert graph.get(t) == [kind], (t, graph.get(t))
