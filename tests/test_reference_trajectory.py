"""reference_trajectory (trajectory_msgs/MultiDOFJointTrajectory) of nmpc_controller as a real
process: when it takes up a planned path, the samples lie on the Bézier-smoothed path (straight
pieces and the quadratic corner of Eq. (1), written out here independently of mpc_pkg.bezier),
the velocities are along the curve's derivative at at most v_cruise, and positions, velocities
and times agree with each other."""
import numpy as np
import pytest

pytestmark = pytest.mark.ros

CORNER = 1.5          # corner_distance (the NMPC's default)
V_CRUISE = 2.0
DT = 0.05


def quadratic(a, w, b, t):
    """Eq. (1) for n = 2 and its derivative, from the Bernstein polynomials."""
    t = t[:, None]
    return ((1 - t) ** 2 * a + 2 * t * (1 - t) * w + t ** 2 * b,
            2 * (1 - t) * (w - a) + 2 * t * (b - w))


def expected_curve(p0, w1, w2):
    """Dense samples (points, unit tangents) of the smoothed path p0 -> w1 -> w2."""
    u_in = (w1 - p0) / np.linalg.norm(w1 - p0)
    u_out = (w2 - w1) / np.linalg.norm(w2 - w1)
    d = min(CORNER, 0.5 * np.linalg.norm(w1 - p0), 0.5 * np.linalg.norm(w2 - w1))
    a, b = w1 - d * u_in, w1 + d * u_out
    t = np.linspace(0.0, 1.0, 4000)
    corner, slope = quadratic(a, w1, b, t)
    points = np.vstack([p0 + t[:, None] * (a - p0), corner, b + t[:, None] * (w2 - b)])
    tangents = np.vstack([np.tile(u_in, (len(t), 1)), slope, np.tile(u_out, (len(t), 1))])
    return points, tangents / np.linalg.norm(tangents, axis=1, keepdims=True)


def test_reference_trajectory_is_the_bezier_path_and_its_derivative(ros_node, procs):
    from geometry_msgs.msg import PoseStamped
    from msgs_pkg.msg import RotorThrust
    from nav_msgs.msg import Path
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from ros_processes import spin_until
    from trajectory_msgs.msg import MultiDOFJointTrajectory
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    thrusts, trajectories = [], []
    ros_node.create_subscription(RotorThrust, 'rotor_thrusts', thrusts.append, 50)
    ros_node.create_subscription(MultiDOFJointTrajectory, 'reference_trajectory',
                                 trajectories.append, latched)
    path_pub = ros_node.create_publisher(Path, 'planned_path', latched)
    procs('sim_pkg', 'quadrotor_sim', params={
        'world': 'empty', 'clock_mode': 'real_time', 'start_from_world': False,
        'initial_position': [0.0, 0.0, 1.0], 'obstacles_rate': 0.0})
    nmpc = procs('mpc_pkg', 'nmpc_controller')
    assert spin_until(ros_node, lambda: len(thrusts) > 20, timeout=60.0), nmpc.output()
    assert not trajectories                          # nothing before a path is taken up
    waypoints = np.array([[0.0, 0.0, 1.0], [6.0, 0.0, 1.0], [6.0, 6.0, 2.0]])
    msg = Path()
    msg.header.frame_id = 'map'
    for p in waypoints:
        pose = PoseStamped()
        pose.header.frame_id = 'map'
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = (float(v) for v in p)
        pose.pose.orientation.w = 1.0
        msg.poses.append(pose)
    path_pub.publish(msg)
    assert spin_until(ros_node, lambda: trajectories, timeout=30.0), nmpc.output()
    traj = trajectories[-1]
    assert traj.header.frame_id == 'map' and list(traj.joint_names) == ['base_link']
    t = np.array([q.time_from_start.sec + 1e-9 * q.time_from_start.nanosec for q in traj.points])
    pos = np.array([[q.transforms[0].translation.x, q.transforms[0].translation.y,
                     q.transforms[0].translation.z] for q in traj.points])
    vel = np.array([[q.velocities[0].linear.x, q.velocities[0].linear.y,
                     q.velocities[0].linear.z] for q in traj.points])
    acc = np.array([[q.accelerations[0].linear.x, q.accelerations[0].linear.y,
                     q.accelerations[0].linear.z] for q in traj.points])
    rot = np.array([[q.transforms[0].rotation.x, q.transforms[0].rotation.y,
                     q.transforms[0].rotation.z, q.transforms[0].rotation.w] for q in traj.points])

    # starts at the vehicle (joined there), ends at the path's end, at rest; every dt
    assert np.linalg.norm(pos[0] - waypoints[0]) < 0.2
    assert np.allclose(pos[-1], waypoints[-1], atol=1e-9) and np.allclose(vel[-1], 0.0)
    assert t[0] == 0.0 and np.allclose(np.diff(t)[:-1], DT, atol=1e-9) and np.diff(t)[-1] > 0
    # positions on the independent Bézier path, velocities along its derivative
    curve, tangent = expected_curve(pos[0], waypoints[1], waypoints[2])
    nearest = np.argmin(np.linalg.norm(pos[:, None, :] - curve[None], axis=2), axis=1)
    assert np.max(np.linalg.norm(pos - curve[nearest], axis=1)) < 0.01
    speed = np.linalg.norm(vel, axis=1)
    assert np.max(speed) <= V_CRUISE + 1e-9 and np.max(speed) > 0.9 * V_CRUISE
    moving = speed > 0.05
    along = np.einsum('ij,ij->i', vel[moving], tangent[nearest][moving]) / speed[moving]
    assert np.min(along) > np.cos(0.03)                 # within 0.03 rad of the tangent
    # the corner is really rounded: the path passes the corner waypoint at a distance
    assert np.min(np.linalg.norm(pos - waypoints[1], axis=1)) > 0.3
    # positions, velocities and times are one motion (trapezoidal integration)
    step = pos[1:] - pos[:-1]
    integrated = 0.5 * (vel[1:] + vel[:-1]) * np.diff(t)[:, None]
    assert np.max(np.linalg.norm(step - integrated, axis=1)) < 0.01
    # accelerations: the derivative of the velocities, within the speed profile's limits
    # (a_max 1 m/s^2 along, a_lat_max 1.5 m/s^2 across; the chords of the sampled curve add a
    # little)
    finite = (vel[2:-1] - vel[:-3]) / (t[2:-1] - t[:-3])[:, None]
    assert np.max(np.linalg.norm(acc[1:-2] - finite, axis=1)) < 1e-9
    assert np.max(np.linalg.norm(acc, axis=1)) < 1.5 * np.hypot(1.0, 1.5)
    # level attitude, one heading for the whole flight
    assert np.allclose(rot[:, :2], 0.0) and np.allclose(rot, rot[0])
