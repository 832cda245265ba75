"""quadrotor_sim in lockstep as a real process over DDS, started paused: one simulator that the
module's tests share, in this order, each checking one behaviour: paused it re-announces step
0; SetParameters refuses read-only and bad values with a reason; the command answering step 0
is held until unpaused and drives step 1; sim_status names the newest cloud at every step; a
live obstacles_rate of 0 stops the sensor. (Interfaces 1 and 2.)"""
import pytest

from test_sim_process import G, M, set_parameters, stamp_of

pytestmark = pytest.mark.ros

STEP_NS = 50_000_000       # dt 0.05 s
CLOUD_EVERY = 4            # steps between clouds at obstacles_rate 5 Hz
HELD = [2.1, 2.0, 2.1, 2.0]   # [N] the command answering step 0


@pytest.fixture(scope='module')
def sim(module_ros_node, module_procs):
    """(process, sim_status list, obstacles list, rotor_thrusts publisher) of a paused
    lockstep simulator in paper_obstacles; the lists grow as the tests spin the node."""
    from msgs_pkg.msg import RotorThrust, SimStatus
    from ros_processes import spin_until
    from sensor_msgs.msg import PointCloud2
    node = module_ros_node
    proc = module_procs('sim_pkg', 'quadrotor_sim', params={
        'world': 'paper_obstacles', 'clock_mode': 'lockstep', 'paused': True,
        'lockstep_timeout': 0.2, 'obstacles_rate': 5.0, 'obstacles_spacing': 1.0})
    status, clouds = [], []
    node.create_subscription(SimStatus, 'sim_status', status.append, 10)
    node.create_subscription(PointCloud2, 'obstacles', clouds.append, 10)
    pub = node.create_publisher(RotorThrust, 'rotor_thrusts', 10)
    assert spin_until(node, lambda: len(status) >= 3, timeout=20.0), proc.output()
    assert spin_until(node, lambda: pub.get_subscription_count() > 0, timeout=10.0)
    return proc, status, clouds, pub


@pytest.fixture(scope='module')
def controller(sim, module_ros_node):
    """A controller answering every step with hover, stamped with the odometry's step."""
    from msgs_pkg.msg import RotorThrust
    from nav_msgs.msg import Odometry
    from std_msgs.msg import Header
    pub = sim[3]
    return module_ros_node.create_subscription(Odometry, 'odom', lambda msg: pub.publish(
        RotorThrust(header=Header(stamp=msg.header.stamp, frame_id='base_link'),
                    thrust=[M * G / 4] * 4)), 10)


def test_paused_it_re_announces_step_0_with_the_same_stamp(sim):
    _proc, status, _clouds, _pub = sim
    assert {s.step for s in status} == {0} and {stamp_of(s) for s in status} == {0}


def test_set_parameters_refuses_read_only_and_bad_values_with_a_reason(sim, module_ros_node):
    mass, dt, rate = set_parameters(module_ros_node, {'mass': -1.0, 'dt': -0.05,
                                                      'obstacles_rate': -1.0})
    assert not mass.successful and 'read-only' in mass.reason
    assert not dt.successful and 'dt' in dt.reason
    assert not rate.successful and 'obstacles_rate' in rate.reason


def test_the_command_answering_step_0_is_held_until_unpaused(sim, module_ros_node):
    from msgs_pkg.msg import RotorThrust
    from ros_processes import spin_until
    from std_msgs.msg import Header
    proc, status, _clouds, pub = sim
    pub.publish(RotorThrust(header=Header(frame_id='base_link'), thrust=HELD))  # answers step 0
    spin_until(module_ros_node, lambda: False, timeout=1.0)
    assert status[-1].step == 0                                   # paused: not stepped
    assert set_parameters(module_ros_node, {'paused': False})[0].successful
    assert spin_until(module_ros_node, lambda: status[-1].step >= 1, timeout=10.0), proc.output()
    first = next(s for s in status if s.step == 1)
    assert first.applied_thrust == pytest.approx(HELD)           # the held command drove step 1


def test_sim_status_names_the_newest_cloud_at_every_step(sim, controller, module_ros_node):
    """A cloud every CLOUD_EVERY steps; each step's status names the newest one."""
    from ros_processes import spin_until
    proc, status, _clouds, _pub = sim
    assert set_parameters(module_ros_node, {'paused': False})[0].successful
    until = status[-1].step + 20
    assert spin_until(module_ros_node, lambda: status[-1].step >= until, timeout=20.0), \
        proc.output()
    for s in status:
        assert stamp_of(s) == s.step * STEP_NS
        newest = (s.step // CLOUD_EVERY) * CLOUD_EVERY * STEP_NS
        assert s.obstacles_stamp.sec * 1_000_000_000 + s.obstacles_stamp.nanosec == newest, \
            s.step


def test_a_live_obstacles_rate_of_0_stops_the_sensor(sim, controller, module_ros_node):
    from ros_processes import spin_until
    proc, status, clouds, _pub = sim
    assert set_parameters(module_ros_node, {'paused': False})[0].successful
    assert set_parameters(module_ros_node, {'obstacles_rate': 0.0})[0].successful
    off_at = status[-1].step
    assert spin_until(module_ros_node, lambda: status[-1].step >= off_at + 16, timeout=20.0), \
        proc.output()
    frozen = {(s.obstacles_stamp.sec, s.obstacles_stamp.nanosec) for s in status
              if s.step > off_at + 8}
    assert len(frozen) == 1                                      # the sensor really stopped
    assert max(stamp_of(c) for c in clouds) <= (off_at + 8) * STEP_NS
