"""quadrotor_sim's inputs and outputs as a real process over DDS, one real-time simulator in
paper_obstacles that the module's tests share (each checks one behaviour): the latched map for
a late subscriber, the obstacle cloud within r_det, bad commands counted and never applied,
and what sim_status names (cloud, odometry, sensor origin, imu). Expectations from the world's
exact geometry and Table 1."""
import numpy as np
import pytest

from test_sim_process import G, M, publish_until, stamp_of

pytestmark = pytest.mark.ros

R_DET = 10.0          # [m] the simulator's sensing radius here
HOVER = [M * G / 4] * 4   # [N] per rotor: what the simulator applies without a valid command


@pytest.fixture(scope='module')
def sim(module_ros_node, module_procs):
    """The simulator and what it publishes: (process, odom, clouds, sim_status, command
    publisher) lists growing as the tests spin the module's node."""
    from msgs_pkg.msg import RotorThrust, SimStatus
    from nav_msgs.msg import Odometry
    from ros_processes import spin_until
    from sensor_msgs.msg import PointCloud2
    node = module_ros_node
    proc = module_procs('sim_pkg', 'quadrotor_sim', params={
        'world': 'paper_obstacles', 'clock_mode': 'real_time', 'r_det': R_DET,
        'obstacles_rate': 5.0, 'obstacles_spacing': 0.5})
    odom, clouds, status = [], [], []
    node.create_subscription(Odometry, 'odom', odom.append, 10)
    node.create_subscription(PointCloud2, 'obstacles', clouds.append, 10)
    node.create_subscription(SimStatus, 'sim_status', status.append, 10)
    assert spin_until(node, lambda: len(clouds) >= 2 and odom, timeout=20.0), proc.output()
    pub = node.create_publisher(RotorThrust, 'rotor_thrusts', 10)
    # a message published before discovery matched the simulator's subscription is lost
    assert spin_until(node, lambda: pub.get_subscription_count() > 0, timeout=10.0)
    return proc, odom, clouds, status, pub


def test_map_cloud_reaches_a_late_subscriber_on_the_surfaces(sim, module_ros_node):
    """A subscriber created well after the single publication still gets the whole map."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from ros_processes import spin_until
    from sensor_msgs.msg import PointCloud2
    from core_pkg.ros_io.point_cloud import cloud_to_xyz
    from sim_pkg.sim.worlds import load_world
    maps = []
    module_ros_node.create_subscription(PointCloud2, 'map_cloud', maps.append, QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL))
    assert spin_until(module_ros_node, lambda: maps, timeout=10.0)
    assert maps[0].header.frame_id == 'map'
    world = load_world('paper_obstacles')
    assert np.max(np.abs(world.signed_distance(cloud_to_xyz(maps[0])))) < 1e-4   # float32


def test_the_obstacle_cloud_holds_every_obstacle_within_r_det_and_nothing_beyond(sim):
    from core_pkg.ros_io.point_cloud import cloud_to_xyz
    from sim_pkg.sim.worlds import load_world
    _proc, odom, clouds, _status, _pub = sim
    p = odom[-1].pose.pose.position
    centre = np.array([p.x, p.y, p.z])     # hovering-ish near the start; a cloud from ~now
    pts = cloud_to_xyz(clouds[-1])
    assert len(pts) > 0
    assert np.all(np.linalg.norm(pts - centre, axis=1) <= R_DET + 0.05)
    for ob in load_world('paper_obstacles').obstacles:
        if float(ob.signed_distance(centre[None, :])[0]) <= R_DET - 0.5:   # motion margin
            assert np.min(np.abs(ob.signed_distance(pts))) < 1e-4, f'{ob} missing from the cloud'


def test_non_finite_commands_are_counted_and_never_applied(sim, module_ros_node):
    from msgs_pkg.msg import RotorThrust
    proc, odom, _clouds, status, pub = sim
    before = status[-1].rejected_commands
    # (the first ones may still be lost while the simulator's side matches us: keep sending)
    assert publish_until(module_ros_node, pub, RotorThrust(thrust=[float('nan'), 1.0, 1.0, 1.0]),
                         lambda: status[-1].rejected_commands >= before + 3), proc.output()
    last = odom[-1].pose.pose
    assert all(np.isfinite([last.position.x, last.position.y, last.position.z,
                            last.orientation.w]))
    assert status[-1].applied_thrust == pytest.approx(HOVER)
    assert 'rejected non-finite rotor_thrusts' in proc.output()


def test_a_command_in_another_frame_than_base_link_is_rejected(sim, module_ros_node):
    from msgs_pkg.msg import RotorThrust
    from std_msgs.msg import Header
    proc, _odom, _clouds, status, pub = sim
    before = status[-1].rejected_commands
    assert publish_until(module_ros_node, pub, RotorThrust(header=Header(frame_id='map'),
                                                           thrust=[1.0, 1.0, 1.0, 1.0]),
                         lambda: status[-1].rejected_commands >= before + 3), proc.output()
    assert status[-1].applied_thrust == pytest.approx(HOVER)
    assert "rejected rotor_thrusts in frame 'map'" in proc.output()


def test_sim_status_names_the_newest_cloud(sim):
    """No later than its own stamp, and the clouds that were published."""
    _proc, _odom, clouds, status, _pub = sim
    named = [s.obstacles_stamp.sec * 1_000_000_000 + s.obstacles_stamp.nanosec for s in status]
    assert all(0 < n <= stamp_of(s) for n, s in zip(named, status) if n)
    assert len({stamp_of(c) for c in clouds} & set(named)) >= 2


def test_sim_status_names_the_newest_odometry_and_the_sensor_origin(sim):
    """Without latency the odometry of its own stamp, one per step; the cloud's origin is the
    vehicle's centre when it was taken (near the start, hovering)."""
    _proc, odom, _clouds, status, _pub = sim
    odom_named = [s.odom_stamp.sec * 1_000_000_000 + s.odom_stamp.nanosec for s in status]
    assert odom_named == [stamp_of(s) for s in status]
    assert all(b.odom_count - a.odom_count == b.step - a.step for a, b in zip(status, status[1:]))
    p = odom[-1].pose.pose.position
    origin = status[-1].sensor_origin
    assert np.linalg.norm(np.array([origin.x - p.x, origin.y - p.y, origin.z - p.z])) < 0.5


def test_sim_status_names_the_imu_of_each_step(sim):
    """One imu message per step, stamped with the step (published before sim_status)."""
    status = sim[3]
    assert [s.imu_stamp.sec * 1_000_000_000 + s.imu_stamp.nanosec for s in status] == [
        stamp_of(s) for s in status]
    assert all(b.imu_count - a.imu_count == b.step - a.step for a, b in zip(status, status[1:]))
    assert status[-1].imu_count > 0
