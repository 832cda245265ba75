"""What ``quadrotor_sim`` publishes of one vehicle each step besides clouds and status: the
odometry as an estimator gives it (``odometry_noise``), the IMU (``imu``) and the ground truth a
disturbance estimator is judged by (``true_odom``, ``wind``, ``true_disturbance``; a controller
must never read these). Frames: map ENU, base_link FLU (REP-103).
"""
from __future__ import annotations

from geometry_msgs.msg import Vector3, Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu
from std_msgs.msg import Header

from core_pkg.ros_io.odometry import odometry_msg, stamp_ns
from sim_pkg.sim.disturbance_params import imu_noise, imu_sensor, odometry_sensor
from sim_pkg.sim.imu import ImuReading

TOPICS = ('odom', 'imu', 'true_odom', 'wind', 'true_disturbance')
TRUTH = TOPICS[2:]          # the ground truth: published only while subscribed


def _vector(v) -> Vector3:
    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def imu_msg(reading: ImuReading, noise, header: Header) -> Imu:
    """sensor_msgs/Imu of a reading, with the diagonal covariances of the white noise."""
    msg = Imu(header=header)
    q = reading.orientation
    msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w = (
        float(c) for c in q)
    msg.angular_velocity = _vector(reading.angular_velocity)
    msg.linear_acceleration = _vector(reading.linear_acceleration)
    for covariance, sigma in ((msg.orientation_covariance, noise.attitude_noise),
                              (msg.angular_velocity_covariance, noise.gyro_noise),
                              (msg.linear_acceleration_covariance, noise.accel_noise)):
        for i in (0, 4, 8):
            covariance[i] = float(sigma ** 2)
    return msg


class VehicleOutputs:
    """The odom, imu and ground-truth publishers and sensors of one vehicle (topics under
    `prefix`); remembers the newest odom and imu published for sim_status."""

    def __init__(self, node, prefix: str, p, index: int) -> None:
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.pubs = {t: node.create_publisher(kind, prefix + t, reliable) for t, kind in (
            ('odom', Odometry), ('imu', Imu), ('true_odom', Odometry),
            ('wind', Vector3Stamped), ('true_disturbance', WrenchStamped))}
        self.frame_id, self.child_frame_id = p.frame_id, p.child_frame_id
        self.imu_noise = imu_noise(p)
        self.odometry = odometry_sensor(p, index)
        self.imu = imu_sensor(p, index)
        self.odom_stamp, self.odom_count = None, 0
        self.imu_stamp, self.imu_count = None, 0

    def publish(self, sim, stamp) -> bool:
        """This step's odom (when one is due) and imu, the inputs sim_status names; True when
        odom went out."""
        k, x = sim.counters.steps, sim.state
        measured = self.odometry.measure(k, x, stamp)
        if measured is not None:
            z, z_stamp = measured
            self.pubs['odom'].publish(odometry_msg(z, z_stamp, self.frame_id,
                                                   self.child_frame_id))
            if not self.odom_count or stamp_ns(z_stamp) != stamp_ns(self.odom_stamp):
                self.odom_count += 1             # not again for a re-announced step
            self.odom_stamp = z_stamp
        reading = self.imu.measure(k, x, sim.specific_force)
        self.pubs['imu'].publish(imu_msg(reading, self.imu_noise,
                                         Header(stamp=stamp, frame_id=self.child_frame_id)))
        if not self.imu_count or stamp_ns(stamp) != stamp_ns(self.imu_stamp):
            self.imu_count += 1
        self.imu_stamp = stamp
        return measured is not None

    def publish_truth(self, sim, stamp) -> None:
        """This step's ground truth: no one's input in the loop, so it goes out after sim_status
        (off the step's critical path), each topic only while someone subscribes to it (a
        recorder, an analysis): a message no reader is matched to is dropped by DDS anyway, and
        building it costs the simulator more than publishing it (a fleet's loop)."""
        header = Header(stamp=stamp, frame_id=self.frame_id)
        wanted = {t: self.pubs[t].get_subscription_count() > 0 for t in TRUTH}
        if wanted['true_odom']:
            self.pubs['true_odom'].publish(odometry_msg(sim.state, stamp, self.frame_id,
                                                        self.child_frame_id))
        if wanted['wind']:
            self.pubs['wind'].publish(Vector3Stamped(header=header,
                                                     vector=_vector(sim.wind_enu)))
        if wanted['true_disturbance']:
            force, torque = sim.true_disturbance()
            wrench = WrenchStamped(header=header)
            wrench.wrench.force, wrench.wrench.torque = _vector(force), _vector(torque)
            self.pubs['true_disturbance'].publish(wrench)
