"""The simulator's ground truth (true_odom, wind, true_disturbance) is built only while someone
subscribes to it, and then it is the vehicle's truth (in-process: one test node publishes and
subscribes; a stand-in vehicle counts what is asked of it)."""
import numpy as np
import pytest


class Vehicle:
    """What VehicleOutputs.publish_truth reads of a QuadrotorSimulator, counting the
    true_disturbance evaluations (the costly part: Eq. (5) inverted at the state)."""

    def __init__(self) -> None:
        self.state = np.zeros(12)          # NED/FRD, at the origin, level, at rest
        self.wind_enu = np.array([1.0, -2.0, 0.5])
        self.asked = 0

    def true_disturbance(self):
        self.asked += 1
        return np.array([0.1, 0.2, 0.3]), np.array([0.0, 0.0, -0.01])


@pytest.mark.ros
def test_ground_truth_is_built_only_while_subscribed(ros_node):
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import Vector3Stamped, WrenchStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from ros_processes import spin_until
    from sim_pkg.sim.sim_outputs import VehicleOutputs
    from sim_pkg.sim.sim_params import SimParameters

    outputs = VehicleOutputs(ros_node, 'truth_test/', SimParameters(), 0)
    vehicle = Vehicle()
    outputs.publish_truth(vehicle, Time(sec=1))
    assert vehicle.asked == 0                       # no reader: nothing built

    wind, wrench = [], []
    reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    ros_node.create_subscription(Vector3Stamped, 'truth_test/wind', wind.append, reliable)
    ros_node.create_subscription(WrenchStamped, 'truth_test/true_disturbance', wrench.append,
                                 reliable)
    assert spin_until(ros_node, lambda: outputs.pubs['wind'].get_subscription_count() == 1
                      and outputs.pubs['true_disturbance'].get_subscription_count() == 1, 10.0)
    outputs.publish_truth(vehicle, Time(sec=2))
    assert vehicle.asked == 1
    assert spin_until(ros_node, lambda: wind and wrench, 10.0)
    assert (wind[0].header.stamp.sec, wrench[0].header.stamp.sec) == (2, 2)
    v, f = wind[0].vector, wrench[0].wrench.force
    assert (v.x, v.y, v.z) == (1.0, -2.0, 0.5) and (f.x, f.y, f.z) == (0.1, 0.2, 0.3)
    assert outputs.pubs['true_odom'].get_subscription_count() == 0   # still not built
