"""The NMPC node's reading of sensor_msgs/Imu (orientation of base_link in map ENU, rates and
specific force in base_link FLU) into the model frames the estimator uses."""
import math

import numpy as np
import pytest
from sensor_msgs.msg import Imu

from core_pkg.model import frames
from mpc_pkg.nmpc_messages import imu_sample


def imu(euler=(0.1, -0.2, 0.3), rates_flu=(0.01, 0.02, 0.03), accel_flu=(0.0, 0.0, 9.81)):
    msg = Imu()
    q = frames.euler_ned_frd_to_quaternion_enu_flu(*euler)
    msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w = (
        float(c) for c in q)
    msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = rates_flu
    (msg.linear_acceleration.x, msg.linear_acceleration.y,
     msg.linear_acceleration.z) = accel_flu
    return msg


def test_hover_reads_as_the_model_expects():
    """Level hover: the accelerometer reads +g up in FLU, which is -(F1+..+F4)/m = -g along
    FRD z; rates and angles map FLU -> FRD by negating y and z."""
    s = imu_sample(imu())
    np.testing.assert_allclose(s.euler, (0.1, -0.2, 0.3), atol=1e-12)
    np.testing.assert_allclose(s.rates, (0.01, -0.02, -0.03), atol=1e-15)
    np.testing.assert_allclose(s.specific_force, (0.0, 0.0, -9.81), atol=1e-15)


@pytest.mark.parametrize('change', ['no orientation', 'nan rate', 'zero quaternion'])
def test_unusable_messages_are_refused(change):
    msg = imu()
    if change == 'no orientation':
        msg.orientation_covariance[0] = -1.0
    elif change == 'nan rate':
        msg.angular_velocity.x = math.nan
    else:
        msg.orientation.x = msg.orientation.y = msg.orientation.z = msg.orientation.w = 0.0
    assert imu_sample(msg) is None


def test_a_missing_specific_force_is_left_out():
    msg = imu()
    msg.linear_acceleration_covariance[0] = -1.0
    s = imu_sample(msg)
    assert s is not None and s.specific_force is None
