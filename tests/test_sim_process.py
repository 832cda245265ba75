"""quadrotor_sim as a real process over DDS, against an independent RK4 of Eq. (5) in this file."""
import math

import numpy as np
import pytest

pytestmark = pytest.mark.ros

M, G, JX, JY, JZ, L, GAMMA = 0.8, 9.81, 0.0244, 0.0244, 0.0436, 0.162, 2.17e-3   # Table 1
DT, SUBSTEPS = 0.05, 10


def paper_dynamics(x, f):
    """Eq. (5) in NED/FRD, written out again here on purpose (not imported from sim_pkg)."""
    phi, th, psi = x[6:9]
    v, w = x[3:6], x[9:12]
    c, s = np.cos, np.sin
    r = np.array([
        [c(th) * c(psi), c(th) * s(psi), -s(th)],
        [s(th) * c(psi) * s(phi) - s(psi) * c(phi), s(th) * s(psi) * s(phi) + c(psi) * c(phi), c(th) * s(phi)],
        [s(th) * c(psi) * c(phi) + s(psi) * s(phi), s(th) * s(psi) * c(phi) - c(psi) * s(phi), c(th) * c(phi)]])
    wmat = np.array([[1, s(phi) * np.tan(th), c(phi) * np.tan(th)],
                     [0, c(phi), -s(phi)],
                     [0, s(phi) / c(th), c(phi) / c(th)]])
    j = np.diag([JX, JY, JZ])
    b_acc = -np.array([0, 0, 1.0]) * f.sum() / M
    tau = np.array([L * (-f[1] + f[3]), L * (f[0] - f[2]), GAMMA * (-f[0] + f[1] - f[2] + f[3])])
    return np.concatenate([r.T @ v, -np.cross(w, v) + G * r @ np.array([0, 0, 1.0]) + b_acc,
                           wmat @ w, np.linalg.solve(j, -np.cross(w, j @ w) + tau)])


def rk4(x, f):
    h = DT / SUBSTEPS
    for _ in range(SUBSTEPS):
        k1 = paper_dynamics(x, f)
        k2 = paper_dynamics(x + h / 2 * k1, f)
        k3 = paper_dynamics(x + h / 2 * k2, f)
        k4 = paper_dynamics(x + h * k3, f)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def thrust_schedule(k):
    hover = M * G / 4
    return hover + np.array([0.05 * math.sin(0.3 * k), 0.04 * math.cos(0.2 * k),
                             -0.03 * math.sin(0.25 * k), 0.1])


def test_sim_process_matches_independent_rk4(ros_node, procs):
    from msgs_pkg.msg import RotorThrust
    from nav_msgs.msg import Odometry
    from ros_processes import spin_until

    sim = procs('sim_pkg', 'quadrotor_sim', params={
        'world': 'empty', 'clock_mode': 'lockstep', 'start_from_world': False,
        'initial_position': [1.0, 2.0, 3.0], 'initial_yaw': 0.0, 'obstacles_rate': 0.0})
    odoms = []
    pub = ros_node.create_publisher(RotorThrust, 'rotor_thrusts', 10)

    def on_odom(msg):
        k = round((msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9) / DT)
        if odoms and k <= odoms[-1][0]:
            return   # lockstep re-announces step 0 until the first command
        odoms.append((k, msg))
        pub.publish(RotorThrust(header=msg.header, thrust=thrust_schedule(k).tolist()))

    ros_node.create_subscription(Odometry, 'odom', on_odom, 10)
    assert spin_until(ros_node, lambda: len(odoms) > 40, timeout=30.0), sim.output()

    # Independent reference: ENU (1, 2, 3) facing east = NED (2, 1, -3), psi = +90 deg.
    x = np.zeros(12)
    x[0:3], x[8] = [2.0, 1.0, -3.0], math.pi / 2
    worst = 0.0
    for k, msg in odoms[:41]:
        p = msg.pose.pose.position
        expected_enu = np.array([x[1], x[0], -x[2]])
        worst = max(worst, np.max(np.abs(np.array([p.x, p.y, p.z]) - expected_enu)))
        t = msg.twist.twist.linear
        assert np.array([t.x, t.y, t.z]) == pytest.approx([x[3], -x[4], -x[5]], abs=1e-6)  # FLU
        assert msg.header.frame_id == 'map' and msg.child_frame_id == 'base_link'
        x = rk4(x, thrust_schedule(k))
    assert [k for k, _ in odoms[:41]] == list(range(41))
    assert worst < 1e-6
    moved = np.linalg.norm(np.array([odoms[40][1].pose.pose.position.x - 1.0,
                                     odoms[40][1].pose.pose.position.z - 3.0]))
    assert moved > 0.05          # the schedule really moved the vehicle (the test can fail)


def test_sim_process_exits_cleanly_on_sigint(procs, ros_node):
    from nav_msgs.msg import Odometry
    from ros_processes import spin_until
    sim = procs('sim_pkg', 'quadrotor_sim', params={'world': 'forest', 'clock_mode': 'real_time'})
    got = []
    ros_node.create_subscription(Odometry, 'odom', got.append, 10)
    assert spin_until(ros_node, lambda: len(got) > 5, timeout=20.0), sim.output()
    code, seconds = sim.stop()
    assert code == 0, sim.output()
    assert seconds < 2.0


def test_sim_process_clouds_status_and_bad_commands(ros_node, procs):
    """map_cloud reaches a late transient-local subscriber; the obstacle cloud holds only points
    within r_det and shows every obstacle within range; NaN commands are counted, never applied."""
    from msgs_pkg.msg import RotorThrust, SimStatus
    from nav_msgs.msg import Odometry
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from ros_processes import spin_until
    from sensor_msgs.msg import PointCloud2
    from sim_pkg.ros_io.point_cloud import cloud_to_xyz
    from sim_pkg.sim.worlds import load_world

    sim = procs('sim_pkg', 'quadrotor_sim', params={
        'world': 'paper_obstacles', 'clock_mode': 'real_time', 'r_det': 10.0,
        'obstacles_rate': 5.0, 'obstacles_spacing': 0.5})
    odom, clouds, status = [], [], []
    ros_node.create_subscription(Odometry, 'odom', odom.append, 10)
    ros_node.create_subscription(PointCloud2, 'obstacles', clouds.append, 10)
    ros_node.create_subscription(SimStatus, 'sim_status', status.append, 10)
    assert spin_until(ros_node, lambda: len(clouds) >= 2 and odom, timeout=20.0), sim.output()

    # A subscriber created well after the single publication still gets the whole map.
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    maps = []
    ros_node.create_subscription(PointCloud2, 'map_cloud', maps.append, latched)
    assert spin_until(ros_node, lambda: maps, timeout=10.0)

    world = load_world('paper_obstacles')
    map_pts = cloud_to_xyz(maps[0])
    assert maps[0].header.frame_id == 'map'
    assert np.max(np.abs(world.signed_distance(map_pts))) < 1e-4   # float32 on the surfaces

    p = odom[-1].pose.pose.position
    centre = np.array([p.x, p.y, p.z])     # hovering-ish near the start; a cloud from ~now
    pts = cloud_to_xyz(clouds[-1])
    assert len(pts) > 0
    assert np.all(np.linalg.norm(pts - centre, axis=1) <= 10.0 + 0.05)
    for ob in world.obstacles:
        d = float(ob.signed_distance(centre[None, :])[0])
        if d <= 9.5:       # margin for the motion between that cloud and the last odometry
            assert np.min(np.abs(ob.signed_distance(pts))) < 1e-4, f'{ob} missing from the cloud'

    pub = ros_node.create_publisher(RotorThrust, 'rotor_thrusts', 10)
    # a message published before discovery matched the simulator's subscription is lost
    assert spin_until(ros_node, lambda: pub.get_subscription_count() > 0, timeout=10.0)
    for _ in range(3):
        pub.publish(RotorThrust(thrust=[float('nan'), 1.0, 1.0, 1.0]))
        spin_until(ros_node, lambda: False, timeout=0.1)
    assert spin_until(ros_node, lambda: status[-1].rejected_commands >= 3, timeout=5.0)
    last = odom[-1].pose.pose
    assert all(np.isfinite([last.position.x, last.position.y, last.position.z,
                            last.orientation.w]))
    assert status[-1].applied_thrust == pytest.approx([M * G / 4] * 4)
    assert 'rejected non-finite rotor_thrusts' in sim.output()


def test_lockstep_holds_the_last_command_after_a_timeout(ros_node, procs):
    from msgs_pkg.msg import RotorThrust, SimStatus
    from ros_processes import spin_until

    sim = procs('sim_pkg', 'quadrotor_sim', params={
        'world': 'empty', 'clock_mode': 'lockstep', 'lockstep_timeout': 0.2,
        'obstacles_rate': 0.0})
    status = []
    ros_node.create_subscription(SimStatus, 'sim_status', status.append, 10)
    pub = ros_node.create_publisher(RotorThrust, 'rotor_thrusts', 10)
    assert spin_until(ros_node, lambda: status, timeout=20.0), sim.output()
    spin_until(ros_node, lambda: False, timeout=1.0)
    assert status[-1].step == 0        # waits for the first command: deterministic start
    pub.publish(RotorThrust(thrust=[2.0, 2.0, 2.0, 2.0]))
    assert spin_until(ros_node, lambda: status[-1].lockstep_timeouts >= 3, timeout=10.0), \
        sim.output()
    assert status[-1].step >= 4
    assert status[-1].applied_thrust == pytest.approx([2.0] * 4)
    assert 'holding the last command' in sim.output()


def test_sim_flies_a_moving_ai_voxel_map(ros_node, procs, warframe_dir):
    from nav_msgs.msg import Odometry
    from ros_processes import spin_until
    from sensor_msgs.msg import PointCloud2
    from sim_pkg.ros_io.point_cloud import cloud_to_xyz

    sim = procs('sim_pkg', 'quadrotor_sim', params={
        'world': str(warframe_dir / 'Simple.3dmap'), 'world_resolution': 0.5,
        'start_from_world': False, 'initial_position': [22.0, 26.0, 24.0],
        'obstacles_rate': 5.0})
    clouds, odom = [], []
    ros_node.create_subscription(PointCloud2, 'obstacles', clouds.append, 10)
    ros_node.create_subscription(Odometry, 'odom', odom.append, 10)
    assert spin_until(ros_node, lambda: clouds and odom, timeout=20.0), sim.output()
    pts = cloud_to_xyz(clouds[-1])
    assert len(pts) > 0
    # Simple.3dmap's blocked voxels sit at indices 50..; at 0.5 m they are near (25, 25, 25) m.
    assert np.all(np.linalg.norm(pts - [22.0, 26.0, 24.0], axis=1) <= 10.05)
