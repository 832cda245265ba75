"""ManagedNode's entities made by configure (owned_*) are destroyed by release_owned, each the
way it was made, newest first; what the node made itself stays."""
import pytest

rclpy = pytest.importorskip('rclpy')


def test_release_owned_destroys_exactly_what_was_owned():
    from std_msgs.msg import String
    from rcl_interfaces.srv import ListParameters

    from core_pkg.ros_io.managed import ManagedNode
    rclpy.init()
    try:
        node = ManagedNode('test_managed')
        kept = node.create_publisher(String, 'kept', 1)
        pub = node.owned_publisher(String, 'owned', 1)
        sub = node.owned_subscription(String, 'owned', lambda _m: None, 1)
        timer = node.owned_timer(10.0, lambda: None)
        service = node.owned_service(ListParameters, 'owned_srv', lambda _q, r: r)
        client = node.owned_client(ListParameters, 'owned_srv')
        order = []
        node.own('marker', lambda: order.append('own'))
        assert {pub, kept} <= set(node.publishers) and sub in node.subscriptions
        node.release_owned()
        assert order == ['own']                          # newest first, each once
        assert pub not in node.publishers and kept in node.publishers
        assert sub not in node.subscriptions and timer not in node.timers
        assert service not in node.services and client not in node.clients
        node.release_owned()                             # nothing left to destroy
        node.destroy_node()
    finally:
        rclpy.try_shutdown()


def test_a_failed_configure_leaves_nothing_it_made():
    from lifecycle_msgs.msg import State
    from std_msgs.msg import String

    from core_pkg.ros_io.managed import ManagedNode

    class Broken(ManagedNode):
        def _configure(self):
            self.made = self.owned_publisher(String, 'half_made', 1)
            raise OSError('no such file')

    rclpy.init()
    try:
        node = Broken('test_broken')
        node.trigger_configure()
        assert node._state_machine.current_state[0] == State.PRIMARY_STATE_UNCONFIGURED
        assert node.configure_error == 'no such file'
        assert node.made not in node.publishers
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
