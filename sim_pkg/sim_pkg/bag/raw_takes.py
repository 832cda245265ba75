"""The recorder's subscriptions, taken outside rclpy's executor: raw CDR with its MessageInfo.

A recorder takes every topic of the stack, about twenty messages per lockstep step. rclpy's
SingleThreadedExecutor rebuilds its wait set from every entity of the node in Python at each
wake-up and wraps each message in a Task (the largest share of the recorder's CPU,
tools/benchmark_closed_loop.py), and rclpy 7.1's EventsExecutor cannot hand a callback the
MessageInfo (SystemError), whose source timestamp is the bag's publish time. Here one rcl wait
set holds only these subscriptions (and the node's own, the /clock of its time source, taken
first so that a log time from it is as current as the messages), and a ready one is taken until
it is empty. The node's timers and services stay with an executor the recorder spins beside it.

The subscriptions are rcl subscriptions of the node (the graph lists them as the node's), made
with rclpy's C extension as ``Node.create_subscription`` makes them, without its Python wrapper
and without QoS event handlers (the recorder checks offered QoS itself).
"""
from __future__ import annotations

import time
from typing import Callable

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.qos import QoSProfile
from rclpy.type_support import check_is_valid_msg_type

TAKE_MAX = 100            # messages taken from one topic per wake-up
NODE_SPIN_PERIOD = 0.01   # s (wall): the node's timers and services are served this often
# on_message(data: bytes, info: dict with 'source_timestamp' and 'received_timestamp' [ns])
OnMessage = Callable[[bytes, dict], None]


class RawTakes:
    """Raw subscriptions of `node` by topic; `spin_once` waits for any and takes what is there."""

    def __init__(self, node) -> None:
        self.node = node
        self._subs: dict[str, tuple[object, type, OnMessage]] = {}
        self._next_node_spin = 0.0

    def __contains__(self, name: str) -> bool:
        return name in self._subs

    def __iter__(self):
        return iter(self._subs)

    def __len__(self) -> int:
        return len(self._subs)

    def subscribe(self, name: str, msg_class, qos: QoSProfile, on_message: OnMessage) -> None:
        check_is_valid_msg_type(msg_class)      # also loads the type support
        with self.node.handle:
            handle = _rclpy.Subscription(self.node.handle, msg_class, name,
                                         qos.get_c_qos_profile())
        self._subs[name] = (handle, msg_class, on_message)

    def spin_once(self, timeout_sec: float, executor=None) -> int:
        """Wait up to `timeout_sec` (wall) for a message on any topic, then take every message
        that is there, topic by topic in subscription order; the number taken. Then, when
        NODE_SPIN_PERIOD has passed, let `executor` serve one of the node's timers or services
        (they wait at most that long)."""
        taken = self._take(timeout_sec)
        now = time.monotonic()
        if executor is not None and now >= self._next_node_spin:
            self._next_node_spin = now + NODE_SPIN_PERIOD
            executor.spin_once(timeout_sec=0.0)
        return taken

    def _take(self, timeout_sec: float) -> int:
        own = [(s.handle, s.msg_type, s.raw, s.callback) for s in self.node.subscriptions]
        subs = own + [(handle, cls, True, cb) for handle, cls, cb in self._subs.values()]
        if not subs:
            return 0
        context = self.node.context.handle
        with context:
            wait_set = _rclpy.WaitSet(len(subs), 0, 0, 0, 0, 0, context)
            wait_set.clear_entities()
            for handle, *_rest in subs:
                wait_set.add_subscription(handle)
            wait_set.wait(int(timeout_sec * 1e9))
            ready = set(wait_set.get_ready_entities('subscription'))
        taken = 0
        for i, (handle, msg_class, raw, callback) in enumerate(subs):
            if handle.pointer in ready:
                taken += self._take_all(handle, msg_class, raw, callback, i < len(own))
        return taken

    @staticmethod
    def _take_all(handle, msg_class, raw: bool, callback, message_only: bool) -> int:
        """Take until the queue is empty (at most TAKE_MAX: a topic that never pauses must not
        hold the loop)."""
        for taken in range(TAKE_MAX):
            with handle:
                got = handle.take_message(msg_class, raw)
            if got is None:
                return taken
            if message_only:
                callback(got[0])
            else:
                callback(got[0], got[1])
        return TAKE_MAX

    def destroy(self) -> None:
        for handle, _cls, _cb in self._subs.values():
            handle.destroy_when_not_in_use()
        self._subs.clear()
