"""planner_pkg's lifecycle_manager through the lifecycle services it calls: two managed nodes
in this process (rclpy.lifecycle, recording every transition they are asked for) are brought
up in Nav2's order, and SIGINT to the manager takes them down in the reverse order before it
exits. No simulator: the manager's plumbing only (its order is core_pkg.lifecycle's, tested
in-process)."""
import signal

import pytest

pytestmark = pytest.mark.ros

NAMES = ['first', 'second']


@pytest.fixture
def managed(ros_node):
    """The managed nodes and their log of (node, transition), spun with the test node."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
    log = []

    class Managed(LifecycleNode):
        def _record(self, transition):
            log.append((self.get_name(), transition))
            return TransitionCallbackReturn.SUCCESS

        def on_configure(self, _state):
            return self._record('configure')

        def on_activate(self, _state):
            return self._record('activate')

        def on_deactivate(self, _state):
            return self._record('deactivate')

        def on_cleanup(self, _state):
            return self._record('cleanup')

        def on_shutdown(self, _state):
            return self._record('shutdown')

    nodes = [Managed(n) for n in NAMES]
    executor = SingleThreadedExecutor()
    for n in [ros_node, *nodes]:
        executor.add_node(n)

    def spin_until(condition, timeout):
        import time
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not condition():
            executor.spin_once(timeout_sec=0.02)
        return condition()
    yield log, spin_until
    executor.shutdown()
    for n in nodes:
        n.destroy_node()


def test_manager_brings_nodes_up_in_order_and_down_in_reverse_on_sigint(managed, procs):
    log, spin_until = managed
    manager = procs('planner_pkg', 'lifecycle_manager', params={'node_names': NAMES})
    up = [('first', 'configure'), ('second', 'configure'), ('first', 'activate'),
          ('second', 'activate')]
    assert spin_until(lambda: len(log) >= 4, 30.0), manager.output()
    assert log == up
    spin_until(lambda: False, 0.5)
    assert log == up and manager.proc.poll() is None        # up, and nothing more
    manager.proc.send_signal(signal.SIGINT)
    assert spin_until(lambda: manager.proc.poll() is not None, 30.0), manager.output()
    assert log[4:] == [('second', 'deactivate'), ('first', 'deactivate'),
                       ('second', 'cleanup'), ('first', 'cleanup'),
                       ('second', 'shutdown'), ('first', 'shutdown')], manager.output()
    assert manager.proc.returncode == 0 and 'Traceback' not in manager.output()


def test_manager_takes_down_only_what_it_brought_up(managed, procs):
    """A bring-up that stopped (the second node is not there): SIGINT cleans up and shuts down
    the configured first node only, skipping the one that is gone."""
    log, spin_until = managed
    manager = procs('planner_pkg', 'lifecycle_manager',
                    params={'node_names': ['first', 'absent'], 'transition_timeout': 1.0})
    assert spin_until(lambda: 'bring-up stopped' in manager.output(), 30.0), manager.output()
    assert log == [('first', 'configure')]
    manager.proc.send_signal(signal.SIGINT)
    assert spin_until(lambda: manager.proc.poll() is not None, 30.0), manager.output()
    assert log == [('first', 'configure'), ('first', 'cleanup'), ('first', 'shutdown')]
    assert manager.proc.returncode == 0
