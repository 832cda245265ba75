"""Odometry lost for 3 s at 2 m/s, end to end (issue 18 part 3): quadrotor_sim's odometry
outage fault, nmpc_controller on its odometry-loss failsafe (the model and the IMU), real time
and lockstep; judged from the ground truth (`true_odom`). The test is the planner: it publishes
a straight planned_path and, in lockstep, acknowledges every step."""
import math

import numpy as np
import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

START, GOAL = (0.0, 0.0, 2.0), (24.0, 0.0, 4.0)
LOST_AT, LOST_FOR, DT = 6.0, 3.0, 0.05


def stamp_s(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


@pytest.mark.parametrize('clock', ['lockstep', 'real_time'])
def test_odometry_loss_keeps_level_altitude_stops_and_reaches_the_goal(ros_node, procs, clock):
    from geometry_msgs.msg import PoseStamped
    from msgs_pkg.msg import MpcStatus, PlannerStatus, SimStatus
    from nav_msgs.msg import Odometry, Path
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from ros_processes import spin_until

    lockstep = clock == 'lockstep'
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    path_pub = ros_node.create_publisher(Path, 'planned_path', latched)
    ack_pub = ros_node.create_publisher(PlannerStatus, 'planner_status', 50)
    truth, status, steps = [], [], {}
    ros_node.create_subscription(Odometry, 'true_odom', truth.append, 100)
    ros_node.create_subscription(MpcStatus, 'mpc_status', status.append, 100)

    def on_sim_status(msg):
        steps[msg.step] = msg
        if lockstep:      # the planner's ack of every step, the path counted from the start
            ack_pub.publish(PlannerStatus(header=msg.header, step_ack=True, path_count=1))
    ros_node.create_subscription(SimStatus, 'sim_status', on_sim_status, 50)

    msg = Path()
    msg.header.frame_id = 'map'
    for p in (START, GOAL):
        pose = PoseStamped()
        pose.header.frame_id = 'map'
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = p
        msg.poses.append(pose)
    path_pub.publish(msg)
    procs('sim_pkg', 'quadrotor_sim', params={
        'world': 'empty', 'clock_mode': clock, 'start_from_world': False,
        'initial_position': list(START), 'obstacles_rate': 0.0,
        'odom_outage_start': LOST_AT, 'odom_outage_duration': LOST_FOR,
        'lockstep_timeout': 5.0})
    nmpc = procs('mpc_pkg', 'nmpc_controller', params={'use_sim_time': lockstep})

    def done():
        return status and status[-1].status == MpcStatus.GOAL_REACHED \
            and len(truth) > (LOST_AT + LOST_FOR) / DT
    assert spin_until(ros_node, done, timeout=240.0), nmpc.output()

    # the outage is in the simulator's steps (from step LOST_AT / DT for LOST_FOR / DT steps):
    # each true_odom has the stamp of its step's sim_status (real time: wall time, not k dt)
    step_of = {stamp_s(m): k for k, m in steps.items()}
    truth = [m for m in truth if stamp_s(m) in step_of]
    k = np.array([step_of[stamp_s(m)] for m in truth])
    p = np.array([[m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.position.z]
                  for m in truth])
    q = np.array([[m.pose.pose.orientation.x, m.pose.pose.orientation.y,
                   m.pose.pose.orientation.z, m.pose.pose.orientation.w] for m in truth])
    tilt = np.degrees(np.arccos(np.clip(1.0 - 2.0 * (q[:, 0] ** 2 + q[:, 1] ** 2), -1, 1)))
    lost = (k >= round(LOST_AT / DT) - 1) & (k <= round((LOST_AT + LOST_FOR) / DT))
    i0 = int(np.flatnonzero(lost)[0])            # the state of the last odometry
    v0 = truth[i0].twist.twist.linear
    speed = math.sqrt(v0.x ** 2 + v0.y ** 2 + v0.z ** 2)
    print(f'{clock}: {speed:.2f} m/s at the loss; during it tilt <= {tilt[lost].max():.1f} deg, '
          f'altitude within {np.abs(p[lost, 2] - p[i0, 2]).max():.2f} m, travel '
          f'{np.linalg.norm(p[lost] - p[i0], axis=1).max():.2f} m; goal error '
          f'{np.linalg.norm(p[-1] - GOAL):.3f} m')
    # lockstep: at 2 m/s; real time on a loaded machine the simulator may fall behind the
    # NMPC's wall-clock reference and the vehicle be slower at 6 s of simulated steps
    assert speed == pytest.approx(2.0, abs=0.2) if lockstep else speed > 1.0
    assert tilt[lost].max() < 30.0
    assert np.abs(p[lost, 2] - p[i0, 2]).max() <= 0.5
    assert np.linalg.norm(p[lost] - p[i0], axis=1).max() < 3.0
    assert tilt.max() < 30.0 and p[:, 2].min() > 1.0      # never near the ground either
    assert any(s.status == MpcStatus.STALE_INPUT and 'odometry lost' in s.message
               for s in status)
    assert np.linalg.norm(p[-1] - GOAL) <= 0.3
    assert 'odometry lost' in nmpc.output() and 'Traceback' not in nmpc.output()
