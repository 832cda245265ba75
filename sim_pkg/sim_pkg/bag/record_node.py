"""ROS 2 node `bag_record`: records topics into a rosbag2-compatible MCAP bag (as
``ros2 bag record -s mcap`` does in Jazzy, which this machine does not have).

Usage::

    ros2 run sim_pkg bag_record [OUTPUT] [TOPIC ...] [--ros-args ...]
    ros2 run sim_pkg bag_record run1                        # all topics -> run1/run1_0.mcap
    ros2 run sim_pkg bag_record run1 odom map_cloud --ros-args -r __ns:=/drone1
    ros2 run sim_pkg bag_record run1.mcap /odom             # a single .mcap file, no folder

OUTPUT is a bag folder to create (``<OUTPUT>/<name>_0.mcap`` + ``metadata.yaml``) or, when it
ends in ``.mcap``, a single file; default ``rosbag2_YYYY_MM_DD-HH_MM_SS``. TOPICs (none = all)
are resolved like any topic of the node: relative names get the node's namespace and remaps
apply, and the absolute names they resolve to are recorded.

Parameters (positional arguments win over `output` and `topics`):

=========================  ==========  ====================================================
``output``                 ``''``      bag folder or ``.mcap`` file
``topics``                 ``[]``      topics to record; empty = every topic with a publisher
``exclude_topics``         ``[]``      topics not to record when recording all
``include_hidden_topics``  ``false``   record hidden topics (a name token starting with _)
``topic_polling_interval`` ``0.1``     s between graph rescans for new topics
``chunk_size``             ``262144``  bytes of an MCAP chunk before it is written out
``flush_period``           ``1.0``     s; the chunk in progress is also written out this often
                                       (bounds what a SIGKILL loses); 0 = only by size
``compression``            ``none``    chunk compression: none (rosbag2's default), zstd, lz4
``use_sim_time``           ``false``   log time from /clock instead of the receive stamp
=========================  ==========  ====================================================

Each topic is subscribed (raw CDR) with the QoS rosbag2 requests: reliable unless a publisher
is best effort, transient local when every publisher is (so latched topics like map_cloud are
recorded). Log time = receive time, publish time = source time of the MessageInfo. SIGINT or
SIGTERM closes the bag (summary, metadata record, metadata.yaml) and exits 0.
"""
from __future__ import annotations

import argparse
import sys
import time
from typing import Optional

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args

from sim_pkg.bag.qos import adapt_request_to_offers
from sim_pkg.bag.ros import (import_message_type, install_stop_handlers, is_hidden_topic,
                             qos_from_rclpy, qos_to_rclpy)
from sim_pkg.bag.writer import COMPRESSIONS, BagWriter, BagWriterError

WARN_QOS_PERIOD = 1.0   # s between checks of new publishers on subscribed topics


def default_bag_name() -> str:
    return time.strftime('rosbag2_%Y_%m_%d-%H_%M_%S')


class BagRecorder(Node):

    def __init__(self, output: Optional[str] = None, topics: Optional[list[str]] = None) -> None:
        super().__init__('bag_record')
        p = self._declare_parameters()
        output = output or p['output'] or default_bag_name()
        requested = topics if topics else list(p['topics'])
        self.requested = ({self.resolve_topic_name(t) for t in requested} if requested
                          else None)
        self.excluded = {self.resolve_topic_name(t) for t in p['exclude_topics']}
        self.include_hidden = p['include_hidden_topics']
        self.use_sim_time = self.get_parameter('use_sim_time').value
        if p['compression'] not in COMPRESSIONS:
            raise ValueError(f"compression must be none, zstd or lz4, got '{p['compression']}'")

        self.writer = BagWriter(output, chunk_size=p['chunk_size'], compression=p['compression'])
        self.writer.open()
        self.output = output
        self._bag_subs: dict[str, object] = {}
        self._used_qos: dict[str, object] = {}
        self._warned: set[str] = set()
        self._write_errors = 0
        self._last_qos_check = 0.0

        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._discovery_timer = self.create_timer(max(0.01, p['topic_polling_interval']),
                                                  self._discover, clock=steady)
        if p['flush_period'] > 0.0:
            self.create_timer(p['flush_period'], self.writer.flush, clock=steady)
        what = ', '.join(sorted(self.requested)) if self.requested else 'all topics'
        self.get_logger().info(f"recording {what} to '{self.writer.mcap_path}'")
        try:
            self._discover()
        except Exception:
            self.writer.close()
            raise

    def _declare_parameters(self) -> dict:
        defaults = {
            'output': ('', 'bag folder (<output>/<name>_0.mcap + metadata.yaml) or a .mcap '
                           'file; default rosbag2_<date>-<time>'),
            'topics': (Parameter.Type.STRING_ARRAY,
                       'topics to record; empty = all topics with a publisher'),
            'exclude_topics': (Parameter.Type.STRING_ARRAY,
                               'topics not to record when recording all'),
            'include_hidden_topics': (False, 'also record hidden topics (a name token starting '
                                             'with _)'),
            'topic_polling_interval': (0.1, 'period of the graph rescan for new topics [s]'),
            'chunk_size': (262144, 'MCAP chunk size before a chunk is written [bytes]'),
            'flush_period': (1.0, 'also write the chunk in progress this often [s]; 0 = off'),
            'compression': ('none', 'chunk compression: none, zstd or lz4'),
        }
        out = {}
        for name, (value, doc) in defaults.items():
            out[name] = self.declare_parameter(
                name, value, ParameterDescriptor(description=doc)).value
        for name in ('topics', 'exclude_topics'):
            out[name] = [t for t in (out[name] or []) if t]
        return out

    # --------------------------------------------------------------------------------- discovery
    def _warn_once(self, key: str, text: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self.get_logger().warning(text)

    def _wanted(self, name: str) -> bool:
        if self.requested is not None:
            return name in self.requested
        if name in self.excluded:
            return False
        return self.include_hidden or not is_hidden_topic(name)

    def _discover(self) -> None:
        if self.use_sim_time and self.get_clock().now().nanoseconds == 0:
            self._warn_once('sim_time', 'use_sim_time set: waiting for /clock before recording')
            return
        if self.requested is not None and self.requested <= set(self._bag_subs):
            self.get_logger().info('all requested topics are subscribed; stopping discovery')
            self._discovery_timer.cancel()
            return
        for name, types in self.get_topic_names_and_types():
            if name in self._bag_subs or not self._wanted(name):
                continue
            if len(types) != 1:
                self._warn_once(f'types:{name}', f"topic '{name}' has several types {types}; "
                                'not recording it')
                continue
            infos = self.get_publishers_info_by_topic(name)
            if infos:
                self._subscribe(name, types[0], infos)
        now = time.monotonic()
        if now - self._last_qos_check >= WARN_QOS_PERIOD:
            self._last_qos_check = now
            self._warn_about_new_publishers()

    def _subscribe(self, name: str, type_name: str, infos) -> None:
        try:
            msg_class = import_message_type(type_name)
        except (ImportError, AttributeError, ValueError) as exc:
            self._warn_once(f'import:{name}', f"topic '{name}': message type '{type_name}' is not "
                            f'available here ({exc}); not recording it')
            return
        offers = [qos_from_rclpy(i.qos_profile) for i in infos]
        hashes = {str(i.topic_type_hash) for i in infos} - {'INVALID', ''}
        if len(hashes) > 1:
            self.get_logger().warning(f"type description hashes for topic '{name}' conflict: "
                                      f'{sorted(hashes)}')
        type_hash = hashes.pop() if len(hashes) == 1 else ''
        request, warnings = adapt_request_to_offers(offers)
        for w in warnings:
            self.get_logger().warning(f"topic '{name}': {w}")
        self.writer.create_topic(name, type_name, offers, type_hash)
        qos = qos_to_rclpy(request)
        self._bag_subs[name] = self.create_subscription(
            msg_class, name, self._make_callback(name), qos, raw=True)
        self._used_qos[name] = request
        self.get_logger().info(f"subscribed to topic '{name}' [{type_name}] "
                               f'({request.reliability}, {request.durability})')

    def _make_callback(self, name: str):
        writer, clock = self.writer, self.get_clock()
        use_sim_time = self.use_sim_time

        def on_message(data: bytes, info) -> None:
            recv = int(info.get('received_timestamp') or 0) if info else 0
            send = int(info.get('source_timestamp') or 0) if info else 0
            if use_sim_time:
                recv = clock.now().nanoseconds
            elif recv <= 0:
                recv = time.time_ns()
            try:
                writer.write(name, data, log_time=recv, publish_time=send)
            except (BagWriterError, OSError) as exc:
                self._write_errors += 1
                self._warn_once(f'write:{name}', f"failed to write a message of '{name}': {exc}")
        return on_message

    def _warn_about_new_publishers(self) -> None:
        for name, used in self._used_qos.items():
            if f'newqos:{name}' in self._warned:
                continue
            for info in self.get_publishers_info_by_topic(name):
                offer = qos_from_rclpy(info.qos_profile)
                if offer.reliability == 'best_effort' and used.reliability != 'best_effort':
                    self._warn_once(f'newqos:{name}', f"a new publisher on '{name}' offers best "
                                    'effort but the recorder subscribed reliable: its messages '
                                    'will not be recorded')
                elif offer.durability == 'volatile' and used.durability == 'transient_local':
                    self._warn_once(f'newqos:{name}', f"a new publisher on '{name}' offers "
                                    'volatile but the recorder subscribed transient local: its '
                                    'messages will not be recorded')

    # --------------------------------------------------------------------------------- closing
    def close(self) -> None:
        for sub in list(self._bag_subs.values()):
            self.destroy_subscription(sub)
        self._bag_subs.clear()
        meta = self.writer.close()
        counts = ', '.join(f'{t.topic_metadata.name}: {t.message_count}'
                           for t in meta.topics_with_message_count)
        self.get_logger().info(f"recording stopped: {meta.message_count} messages in "
                               f"'{self.output}' ({counts or 'no topics'})")


def parse_args(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog='bag_record', description='Record topics into a rosbag2 MCAP bag. ROS arguments '
        '(parameters, remaps) go after --ros-args.')
    parser.add_argument('output', nargs='?', default=None,
                        help='bag folder to create, or a file ending in .mcap')
    parser.add_argument('topics', nargs='*', help='topics to record (default: all)')
    return parser.parse_args(argv)


def main(args=None) -> int:
    argv = list(sys.argv if args is None else args)
    ns = parse_args(remove_ros_args(argv)[1:])
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = install_stop_handlers()
    logger = rclpy.logging.get_logger('bag_record')
    node = None
    code = 0
    try:
        node = BagRecorder(ns.output, ns.topics)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (BagWriterError, ValueError, OSError) as exc:
        logger.error(str(exc))
        code = 1
    except KeyboardInterrupt:
        pass
    finally:
        if node is not None:
            try:
                node.close()
            except (BagWriterError, OSError) as exc:
                logger.error(f'closing the bag failed: {exc}')
                code = 1
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
