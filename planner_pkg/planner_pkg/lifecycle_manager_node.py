"""ROS 2 node `lifecycle_manager`: brings managed nodes up in order, as Nav2's lifecycle manager
does (configure every node of ``node_names``, then activate every one), through their
lifecycle_msgs/ChangeState services; for launch files (the demo does the same from
tools/ros_processes.bring_up). Event driven: a steady timer sends the next transition once the
node's service is there and the previous transition has answered; a failed or timed-out
transition is logged as an error and the bring-up stops there (the node keeps running)."""
from __future__ import annotations

import time
from typing import Optional

from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from planner_pkg.lifecycle_params import LifecycleManagerParameters, bring_up_order
from core_pkg.ros_io.node_main import run_node
from core_pkg.ros_io.parameters import NodeParameters

TRANSITIONS = {'configure': Transition.TRANSITION_CONFIGURE,
               'activate': Transition.TRANSITION_ACTIVATE}


class LifecycleManagerNode(Node):
    """Parameters: lifecycle_params.LifecycleManagerParameters (planner_pkg/README.md)."""

    def __init__(self) -> None:
        super().__init__('lifecycle_manager')
        self.params = NodeParameters(self, LifecycleManagerParameters)
        p = self.params.values
        group = ReentrantCallbackGroup()
        self.change_clients = {n: self.create_client(ChangeState, f'{n}/change_state',
                                              callback_group=group) for n in p.node_names}
        self.plan = bring_up_order(p.node_names) if p.autostart else []
        self.pending = None                      # (node, transition, future, since)
        self.since = time.monotonic()
        self.timer = self.create_timer(0.1, self._tick, callback_group=group,
                                       clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _tick(self) -> None:
        p = self.params.values
        if self.pending is not None:
            name, transition, future = self.pending
            if future.done():
                self.pending = None
                if not future.result().success:
                    return self._stop(f'{name}: {transition} failed')
                self.get_logger().info(f'{name}: {transition} done')
                self.since = time.monotonic()
            elif time.monotonic() - self.since > p.transition_timeout:
                return self._stop(f'{name}: {transition} did not answer within '
                                  f'{p.transition_timeout} s')
            return
        if not self.plan:
            self.timer.cancel()
            self.get_logger().info(f"managed nodes up: {', '.join(p.node_names)}")
            return
        name, transition = self.plan[0]
        if not self.change_clients[name].service_is_ready():
            if time.monotonic() - self.since > p.transition_timeout:
                self._stop(f'{name}: no {name}/change_state within {p.transition_timeout} s')
            return
        self.plan.pop(0)
        request = ChangeState.Request(transition=Transition(id=TRANSITIONS[transition]))
        self.pending = (name, transition, self.change_clients[name].call_async(request))
        self.since = time.monotonic()

    def _stop(self, reason: Optional[str]) -> None:
        self.get_logger().error(f'bring-up stopped: {reason}')
        self.plan = []
        self.timer.cancel()


def main(args: Optional[list] = None) -> None:
    run_node(LifecycleManagerNode, args, events=False)     # waits on service futures


if __name__ == '__main__':
    main()
