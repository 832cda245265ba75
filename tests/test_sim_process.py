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
        [s(th) * c(psi) * s(phi) - s(psi) * c(phi), s(th) * s(psi) * s(phi) + c(psi) * c(phi),
         c(th) * s(phi)],
        [s(th) * c(psi) * c(phi) + s(psi) * s(phi), s(th) * s(psi) * c(phi) - c(psi) * s(phi),
         c(th) * c(phi)]])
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
    from std_msgs.msg import Header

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
        pub.publish(RotorThrust(header=Header(stamp=msg.header.stamp, frame_id='base_link'),
                                thrust=thrust_schedule(k).tolist()))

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


def publish_until(node, pub, msg, condition, timeout: float = 10.0) -> bool:
    """Publish `msg` every 0.1 s until `condition` holds (or `timeout` s pass)."""
    import time
    from ros_processes import spin_until
    deadline = time.monotonic() + timeout
    while not condition() and time.monotonic() < deadline:
        pub.publish(msg)
        spin_until(node, condition, 0.1)
    return condition()


def test_lockstep_holds_the_last_command_after_a_timeout(ros_node, procs):
    from msgs_pkg.msg import RotorThrust, SimStatus
    from ros_processes import spin_until

    sim = procs('sim_pkg', 'quadrotor_sim', params={
        'world': 'empty', 'clock_mode': 'lockstep', 'lockstep_timeout': 0.2,
        'lockstep_give_up': 0.4, 'obstacles_rate': 0.0})
    status = []
    ros_node.create_subscription(SimStatus, 'sim_status', status.append, 10)
    pub = ros_node.create_publisher(RotorThrust, 'rotor_thrusts', 10)
    assert spin_until(ros_node, lambda: status, timeout=20.0), sim.output()
    spin_until(ros_node, lambda: False, timeout=1.0)
    assert status[-1].step == 0        # waits for the first command: deterministic start
    pub.publish(RotorThrust(thrust=[2.0, 2.0, 2.0, 2.0]))
    assert spin_until(ros_node, lambda: status[-1].lockstep_holds >= 3, timeout=10.0), \
        sim.output()
    assert status[-1].step >= 4 and status[-1].lockstep_timeouts >= status[-1].lockstep_holds
    assert status[-1].applied_thrust == pytest.approx([2.0] * 4)
    assert 'holding the last command' in sim.output()


def test_sim_flies_a_moving_ai_voxel_map(ros_node, procs, warframe_dir):
    from nav_msgs.msg import Odometry
    from ros_processes import spin_until
    from sensor_msgs.msg import PointCloud2
    from core_pkg.ros_io.point_cloud import cloud_to_xyz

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


# --- parameters, pause, failure behaviour ---------------------------------------------------

def set_parameters(node, values: dict, node_name: str = '/quadrotor_sim'):
    """Call NODE/set_parameters (what `ros2 param set` does); returns the results in order."""
    import rclpy
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    client = node.create_client(SetParameters, f'{node_name}/set_parameters')
    assert client.wait_for_service(timeout_sec=10.0)
    request = SetParameters.Request(parameters=[Parameter(k, value=v).to_parameter_msg()
                                                for k, v in values.items()])
    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=10.0)
    node.destroy_client(client)
    return future.result().results


def stamp_of(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


@pytest.mark.parametrize('name, value, reason', [
    ('lockstep_timeout', -1.0, 'lockstep_timeout must be > 0'),   # was an RCLError traceback
    ('obstacles_rate', -1.0, 'obstacles_rate'),                  # silently turned the sensor off
    ('clock_mode', 'warp', 'clock_mode must be one of real_time, lockstep'),
    ('mass', -1.0, 'mass must be > 0'),
    ('world_events', [1.0, 0.0, 0.0, 0.0, 1.0], "obstacle 0 does not exist (world 'empty'"),
    ('sensor_model', 'radar', 'sensor_model must be one of surface, lidar, depth_camera'),
])
def test_bad_start_parameter_gives_one_fatal_line_and_exit_1(procs, name, value, reason):
    sim = procs('sim_pkg', 'quadrotor_sim', params={'world': 'empty', name: value})
    assert sim.wait(timeout=20.0) == 1, sim.output()
    out = sim.output()
    assert [line for line in out.splitlines() if line.strip()] == \
        [line for line in out.splitlines() if '[FATAL]' in line], out
    assert out.count('[FATAL]') == 1 and reason in out and 'Traceback' not in out


def test_lockstep_second_publisher_cannot_drive_the_clock(ros_node, procs):
    """Fault 12: a second node floods 0 N commands (unstamped and stale), >1000 in a few s.
    Old code: they were applied and stepped the clock. Now exactly one command per step, the
    one stamped with that step, drives it; the rest are ignored and counted."""
    import rclpy
    from msgs_pkg.msg import RotorThrust, SimStatus
    from nav_msgs.msg import Odometry
    from ros_processes import spin_until
    from std_msgs.msg import Header

    sim = procs('sim_pkg', 'quadrotor_sim', params={
        'world': 'empty', 'clock_mode': 'lockstep', 'lockstep_timeout': 5.0,
        'obstacles_rate': 0.0, 'start_from_world': False, 'initial_position': [0.0, 0.0, 5.0]})
    rogue = rclpy.create_node('rogue_commander')
    try:
        rogue_pub = rogue.create_publisher(RotorThrust, 'rotor_thrusts', 10)
        pub = ros_node.create_publisher(RotorThrust, 'rotor_thrusts', 10)
        status, last_stamp = [], [None]
        command = [2.0, 2.0, 2.0, 2.0]
        ros_node.create_subscription(SimStatus, 'sim_status', status.append, 10)

        def answer(msg):
            last_stamp[0] = msg.header.stamp
            if round(stamp_of(msg) / 50_000_000) < 30:
                pub.publish(RotorThrust(header=Header(stamp=msg.header.stamp,
                                                      frame_id='base_link'), thrust=command))
        ros_node.create_subscription(Odometry, 'odom', answer, 10)

        sent = [0]

        def flood():
            for _ in range(10):
                stale = Header(frame_id='base_link')            # unstamped, or one step old
                if last_stamp[0] is not None and sent[0] % 2:
                    old = last_stamp[0].sec * 1_000_000_000 + last_stamp[0].nanosec - 50_000_000
                    if old >= 0:
                        stale.stamp.sec, stale.stamp.nanosec = divmod(old, 1_000_000_000)
                rogue_pub.publish(RotorThrust(header=stale, thrust=[0.0] * 4))
                sent[0] += 1
            return False

        def spin_flooding(condition, timeout):
            return spin_until(ros_node, lambda: flood() or condition(), timeout)

        # (a zero stamp is step 0's stamp: the flood starts once step 0 is answered)
        assert spin_until(ros_node, lambda: status and status[-1].command_publishers == 2 and
                          status[-1].step >= 1, timeout=20.0), sim.output()
        assert spin_flooding(lambda: status[-1].step >= 30, timeout=30.0), sim.output()
        spin_flooding(lambda: False, timeout=1.5)
    finally:
        rogue.destroy_node()
    print(f'flood: {sent[0]} rogue commands; step {status[-1].step}, '
          f'{status[-1].ignored_commands} ignored, {status[-1].lockstep_timeouts} timeouts')
    assert sent[0] > 1000
    assert status[-1].step == 30                # only the 30 answers stepped the clock
    assert all(s.applied_thrust == pytest.approx(command) for s in status if s.step > 0)
    # (a flood can still push an answer out of the subscription queue: that step is then a
    # counted lockstep timeout holding the controller's command, never a rogue one)
    assert status[-1].ignored_commands > 200
    assert '2 publishers on rotor_thrusts' in sim.output()


def test_command_source_refuses_other_nodes(ros_node, procs):
    """Fault 12 with command_source: while another node publishes on rotor_thrusts nothing is
    applied (counted, logged; the failsafe holds the vehicle); when it leaves, the source's
    commands drive again."""
    import rclpy
    from msgs_pkg.msg import RotorThrust, SimStatus
    from nav_msgs.msg import Odometry
    from ros_processes import spin_until
    from std_msgs.msg import Header

    sim = procs('sim_pkg', 'quadrotor_sim', params={
        'world': 'empty', 'clock_mode': 'real_time', 'command_source': 'cmd_ok',
        'start_from_world': False, 'initial_position': [0.0, 0.0, 5.0], 'obstacles_rate': 0.0})
    good = rclpy.create_node('cmd_ok')
    good_pub = good.create_publisher(RotorThrust, 'rotor_thrusts', 10)
    status, odom = [], []
    ros_node.create_subscription(SimStatus, 'sim_status', status.append, 10)
    ros_node.create_subscription(
        Odometry, 'odom', lambda m: (odom.append(m), good_pub.publish(RotorThrust(
            header=Header(stamp=m.header.stamp, frame_id='base_link'),
            thrust=[M * G / 4 + 0.01] * 4))), 10)
    applied_ok = [M * G / 4 + 0.01] * 4
    try:
        assert spin_until(ros_node, lambda: status and status[-1].applied_thrust ==
                          pytest.approx(applied_ok), timeout=20.0), sim.output()
        # (until discovery names the publisher's node, its commands are refused too)
        before = status[-1].foreign_commands
        rogue = rclpy.create_node('rogue')
        rogue_pub = rogue.create_publisher(RotorThrust, 'rotor_thrusts', 10)

        def flood():
            rogue_pub.publish(RotorThrust(header=Header(frame_id='base_link'), thrust=[0.0] * 4))
            return False
        assert spin_until(ros_node, lambda: flood() or status[-1].command_lost, timeout=20.0), \
            sim.output()
        assert status[-1].foreign_commands > before and status[-1].command_publishers == 2
        assert not any(s.applied_thrust == pytest.approx([0.0] * 4) for s in status)
        rogue.destroy_node()
        assert spin_until(ros_node, lambda: not status[-1].command_lost and
                          status[-1].applied_thrust == pytest.approx(applied_ok), timeout=20.0)
    finally:
        good.destroy_node()
    print(f'command_source: {status[-1].foreign_commands} foreign commands refused; lowest '
          f'z {min(o.pose.pose.position.z for o in odom):.3f} m from 5 m')
    assert min(o.pose.pose.position.z for o in odom) > 4.5      # never fell
    assert "not from command_source 'cmd_ok'" in sim.output() and '/rogue' in sim.output()


def test_real_time_command_loss_engages_the_failsafe(ros_node, procs):
    """Fault 13: commands stop after a pitch command. Old code held it forever (the vehicle
    flipped and fell away). Now after command_timeout the failsafe levels, brakes and holds the
    altitude; commands coming back take over again."""
    from msgs_pkg.msg import RotorThrust, SimStatus
    from nav_msgs.msg import Odometry
    from ros_processes import spin_until
    from std_msgs.msg import Header

    sim = procs('sim_pkg', 'quadrotor_sim', params={
        'world': 'empty', 'clock_mode': 'real_time', 'command_timeout': 0.5,
        'start_from_world': False, 'initial_position': [0.0, 0.0, 10.0], 'obstacles_rate': 0.0})
    status, odom = [], []
    ros_node.create_subscription(SimStatus, 'sim_status', status.append, 10)
    ros_node.create_subscription(Odometry, 'odom', odom.append, 10)
    pub = ros_node.create_publisher(RotorThrust, 'rotor_thrusts', 10)
    assert spin_until(ros_node, lambda: status and pub.get_subscription_count() > 0,
                      timeout=20.0), sim.output()
    hover = M * G / 4
    pitch = [hover + 0.15, hover, hover - 0.15, hover]
    for _ in range(6):
        pub.publish(RotorThrust(header=Header(frame_id='base_link'), thrust=pitch))
        spin_until(ros_node, lambda: False, timeout=0.05)
    assert spin_until(ros_node, lambda: status[-1].command_lost, timeout=10.0), sim.output()
    lost_at = len(odom)

    def level_and_still():
        o = odom[-1]
        q = o.pose.pose.orientation
        tilt = 2.0 * math.asin(min(1.0, math.hypot(q.x, q.y)))
        v = o.twist.twist.linear
        return tilt < 0.01 and math.sqrt(v.x ** 2 + v.y ** 2 + v.z ** 2) < 0.02
    assert spin_until(ros_node, level_and_still, timeout=30.0), sim.output()
    tilt_at_loss = max(2.0 * math.asin(min(1.0, math.hypot(o.pose.pose.orientation.x,
                                                           o.pose.pose.orientation.y)))
                       for o in odom[:lost_at])
    p = odom[-1].pose.pose.position
    print(f'failsafe: largest tilt before loss {tilt_at_loss:.3f} rad; level and still at '
          f'({p.x:.2f}, {p.y:.2f}, {p.z:.2f}) m')
    assert tilt_at_loss > 0.05                 # the pitch command really tilted the vehicle
    # from where the loss was seen (speed v0, tilt t0), the failsafe's design bounds the travel:
    # its attitude loop settles in 4 / (zeta omega) s, while the tilt still accelerates the
    # vehicle (up to g tan t0), then the braking law a = -BRAKE_GAIN v stops it within v / gain
    from sim_pkg.sim.failsafe import ATTITUDE_OMEGA, ATTITUDE_ZETA, BRAKE_GAIN
    o = odom[lost_at - 1]
    v = o.twist.twist.linear
    v0 = math.sqrt(v.x ** 2 + v.y ** 2 + v.z ** 2)
    t0 = 2.0 * math.asin(min(1.0, math.hypot(o.pose.pose.orientation.x,
                                             o.pose.pose.orientation.y)))
    settle = 4.0 / (ATTITUDE_ZETA * ATTITUDE_OMEGA)
    v_peak = v0 + G * math.tan(t0) * settle / 2.0
    q = o.pose.pose.position
    travelled = math.hypot(p.x - q.x, p.y - q.y)
    assert abs(p.z - 10.0) < 1.0 and travelled <= v_peak / BRAKE_GAIN + v0 * settle, \
        (travelled, v0, t0)
    assert status[-1].command_losses == 1
    assert 'failsafe (level, brake, hold altitude' in sim.output()
    for _ in range(3):
        pub.publish(RotorThrust(header=Header(frame_id='base_link'), thrust=[hover] * 4))
        spin_until(ros_node, lambda: False, timeout=0.05)
    assert spin_until(ros_node, lambda: not status[-1].command_lost, timeout=10.0)
    assert 'rotor_thrusts back' in sim.output()


def test_start_in_collision_logs_one_error(ros_node, procs):
    from msgs_pkg.msg import SimStatus
    from ros_processes import spin_until

    sim = procs('sim_pkg', 'quadrotor_sim', params={
        'world': 'paper_obstacles', 'clock_mode': 'real_time', 'start_from_world': False,
        'initial_position': [5.0, 3.75, 3.0], 'obstacles_rate': 0.0})    # the sphere's centre
    status = []
    ros_node.create_subscription(SimStatus, 'sim_status', status.append, 10)
    assert spin_until(ros_node, lambda: len(status) >= 10, timeout=20.0), sim.output()
    assert status[-1].in_collision and status[-1].clearance < 0.0
    assert sim.output().count('is in collision') == 1, sim.output()
