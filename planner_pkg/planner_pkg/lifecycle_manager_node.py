"""ROS 2 node `lifecycle_manager`: brings managed nodes up in order and, on SIGINT / SIGTERM,
takes them down in reverse order, as Nav2's lifecycle manager does (core_pkg.lifecycle: configure
every node of ``node_names``, then activate every one; deactivate, clean up and shut down in
reverse order), through their lifecycle_msgs/ChangeState services. Event driven: a steady timer
sends the next transition once the node's service is there and the previous transition has
answered. A failed or timed-out bring-up transition is logged as an error and the bring-up stops
there (the manager keeps running); a take-down goes on past a node that fails or is gone, and
the process exits once every node is finalized (a second signal exits at once)."""
from __future__ import annotations

import signal
import sys
import time
from typing import Optional

import rclpy
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from core_pkg.lifecycle import TRANSITIONS, bring_up_order, take_down_order
from core_pkg.ros_io.node_main import CONFIGURATION_ERRORS, SPIN_TIMEOUT
from core_pkg.ros_io.parameters import NodeParameters
from planner_pkg.lifecycle_params import LifecycleManagerParameters

# the take-down shuts nodes down from unconfigured only (core_pkg.lifecycle.take_down_order)
TRANSITION_IDS = {'configure': Transition.TRANSITION_CONFIGURE,
                  'activate': Transition.TRANSITION_ACTIVATE,
                  'deactivate': Transition.TRANSITION_DEACTIVATE,
                  'cleanup': Transition.TRANSITION_CLEANUP,
                  'shutdown': Transition.TRANSITION_UNCONFIGURED_SHUTDOWN}


class LifecycleManagerNode(Node):
    """Parameters: lifecycle_params.LifecycleManagerParameters (planner_pkg/README.md)."""

    def __init__(self) -> None:
        super().__init__('lifecycle_manager')
        self.params = NodeParameters(self, LifecycleManagerParameters)
        p = self.params.values
        group = ReentrantCallbackGroup()
        self.change_clients = {n: self.create_client(ChangeState, f'{n}/change_state',
                                                     callback_group=group)
                               for n in p.node_names}
        # what the manager knows of each node's state: only what it did (unknown = active, so
        # a take-down without a bring-up tries every transition)
        self.states = {n: 'unconfigured' for n in p.node_names} if p.autostart else {}
        self.plan = bring_up_order(p.node_names) if p.autostart else []
        self.taking_down = False
        self.done = False                        # the take-down is over: main() exits
        self.pending = None                      # (node, transition, future)
        self.since = time.monotonic()
        self.timer = self.create_timer(0.1, self._tick, callback_group=group,
                                       clock=Clock(clock_type=ClockType.STEADY_TIME))

    def take_down(self) -> None:
        """The signal handler: start the take-down once the pending transition has answered; a
        second call gives up waiting."""
        if self.taking_down:
            self.done = True
            return
        self.taking_down = True
        self.plan = None                         # computed from the states once nothing waits
        self.timer.reset()

    def _tick(self) -> None:
        p = self.params.values
        timeout = p.take_down_timeout if self.taking_down else p.transition_timeout
        if self.pending is not None:
            name, transition, future = self.pending
            if future.done():
                self.pending = None
                self.since = time.monotonic()
                if not future.result().success:
                    return self._failed(f'{name}: {transition} failed')
                self.states[name] = TRANSITIONS[transition][1]
                self.get_logger().info(f'{name}: {transition} done')
            elif time.monotonic() - self.since > timeout:
                self.pending = None
                return self._failed(f'{name}: {transition} did not answer within {timeout} s')
            elif self.taking_down and not self.change_clients[name].service_is_ready():
                self.pending = None
                return self._failed(f'{name}: gone during {transition}')
            return
        if self.plan is None:
            self.plan = take_down_order(p.node_names, self.states)
        if not self.plan:
            self.timer.cancel()
            if self.taking_down:
                self.get_logger().info(f"managed nodes down: {', '.join(p.node_names)}")
                self.done = True
            else:
                self.get_logger().info(f"managed nodes up: {', '.join(p.node_names)}")
            return
        name, transition = self.plan[0]
        if not self.change_clients[name].service_is_ready():
            if self.taking_down:
                self.plan.pop(0)
                self.get_logger().warning(f'{name}: no {name}/change_state, not {transition}d')
            elif time.monotonic() - self.since > timeout:
                self._failed(f'{name}: no {name}/change_state within {timeout} s')
            return
        self.plan.pop(0)
        request = ChangeState.Request(transition=Transition(id=TRANSITION_IDS[transition]))
        self.pending = (name, transition, self.change_clients[name].call_async(request))
        self.since = time.monotonic()

    def _failed(self, reason: str) -> None:
        """A bring-up stops at the first failure; a take-down goes on (Nav2's hard change)."""
        if self.taking_down:
            self.get_logger().warning(f'take-down: {reason}')
            return
        self.get_logger().error(f'bring-up stopped: {reason}')
        self.plan = []
        self.timer.cancel()


def main(args: Optional[list] = None) -> None:
    """Spin until the take-down that SIGINT / SIGTERM start is over (rclpy's own signal
    handlers would shut the context down before the nodes are taken down). The
    SingleThreadedExecutor: the manager waits on service futures."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = LifecycleManagerNode()
    except CONFIGURATION_ERRORS as exc:
        print(f'[FATAL] cannot start: {exc}', file=sys.stderr)
        rclpy.try_shutdown()
        sys.exit(1)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: node.take_down())
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while rclpy.ok() and not node.done:
            executor.spin_once(timeout_sec=SPIN_TIMEOUT)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
