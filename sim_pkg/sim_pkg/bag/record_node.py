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

Parameters: the table of ``sim_pkg.bag.params.RecordParameters`` (README, "Bags"); positional
arguments win over `output` and `topics`. ``use_sim_time``: log time from /clock instead of the
receive stamp (sim time 0 is a valid log time: recording starts at once, whatever the clock).

Each topic is subscribed (raw CDR, keep last `queue_depth`) with the QoS rosbag2 requests:
reliable unless a publisher is best effort, transient local when every publisher is (so latched
topics like map_cloud are recorded). Log time = receive time, publish time = source time of the
MessageInfo. The recorded topics are taken by `sim_pkg.bag.raw_takes` (one wait set, every
message there taken at once), the node's timers and services by an executor spun between.

Readiness: every subscription is logged (``subscribed to topic '/odom' ...``), and so is the
first message of each topic (``receiving '/odom'``); the latched status ``~/recording``
(diagnostic_msgs/DiagnosticStatus) lists, per subscribed topic, the number of messages received
so far (key = topic, value = count), republished when a topic is added or gets its first message
(at most every STATUS_PERIOD). A topic with a count >= 1 is matched and recording.

Stop (SIGINT or SIGTERM): discovery stops, what had arrived before is drained (spin until each
topic gives a message received after the stop or nothing for STOP_QUIET_PERIOD, at most
STOP_DRAIN_MAX), then the bag is closed (summary, metadata record, metadata.yaml) and the
process exits 0. The received and missing steps of every topic (sim_pkg.bag.steps) are logged,
a warning names the topics with gaps, and the counts go into the bag metadata's
``custom_data`` (``sim_pkg.bag.record_report``).
"""
from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from typing import Optional

import rclpy
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args

from sim_pkg.bag import record_report
from sim_pkg.bag.params import RecordParameters
from sim_pkg.bag.qos import adapt_request_to_offers
from sim_pkg.bag.raw_takes import RawTakes
from core_pkg.ros_io.stop import install_stop_handlers
from sim_pkg.bag.ros import import_message_type, is_hidden_topic, qos_from_rclpy, qos_to_rclpy
from sim_pkg.bag.steps import STAMPED_FIRST_FIELDS, TopicSteps, report
from sim_pkg.bag.writer import BagWriter, BagWriterError
from core_pkg.ros_io import diagnostics_msg
from core_pkg.health import CountRates, Report
from core_pkg.ros_io.node_main import CONFIGURATION_ERRORS
from core_pkg.ros_io.parameters import NodeParameters

WARN_QOS_PERIOD = 1.0     # s (wall) between checks of new publishers on subscribed topics
STATUS_PERIOD = 0.5       # s (wall): ~/recording is republished at most this often
STOP_QUIET_PERIOD = 0.3   # s (wall) without a message that ends the drain at stop
STOP_DRAIN_MAX = 3.0      # s (wall): the drain at stop never takes longer
SPIN_TIMEOUT = 0.01       # s (wall): longest wait for a recorded message


def default_bag_name() -> str:
    return time.strftime('rosbag2_%Y_%m_%d-%H_%M_%S')


def _is_stamped(msg_class) -> bool:
    """True when the type's first field is a Header or a Time (its CDR starts with a stamp)."""
    types = list(msg_class.get_fields_and_field_types().values())
    return bool(types) and types[0] in STAMPED_FIRST_FIELDS


class BagRecorder(Node):

    def __init__(self, output: Optional[str] = None, topics: Optional[list[str]] = None) -> None:
        super().__init__('bag_record')
        self.params = NodeParameters(self, RecordParameters)
        p = self.params.values
        output = output or p.output or default_bag_name()
        requested = [t for t in (topics if topics else p.topics) if t]
        self.requested = ({self.resolve_topic_name(t) for t in requested} if requested
                          else None)
        self.status_pub = self.create_publisher(DiagnosticStatus, '~/recording', QoSProfile(
            depth=1, reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL))
        # our own status is not recorded unless asked for
        self.excluded = ({self.resolve_topic_name(t) for t in p.exclude_topics if t}
                         | {self.status_pub.topic_name})
        self.include_hidden = p.include_hidden_topics
        self.use_sim_time = self.get_parameter('use_sim_time').value

        self.writer = BagWriter(output, chunk_size=p.chunk_size, compression=p.compression)
        self.writer.open()
        self.output = output
        self.takes = RawTakes(self)        # the recorded topics' subscriptions
        self._used_qos: dict[str, object] = {}
        self._steps: dict[str, TopicSteps] = {}
        self._warned: set[str] = set()
        self._write_errors = 0
        self._last_qos_check = 0.0
        self._taken: dict[str, tuple[float, bool]] = {}
        self._stop_ns: Optional[int] = None
        self._status_due = True
        self._status_sent = 0.0

        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._discovery_timer = self.create_timer(p.topic_polling_interval, self._discover,
                                                  clock=steady)
        if p.flush_period > 0.0:
            self.create_timer(p.flush_period, self.writer.flush, clock=steady)
        self.create_timer(STATUS_PERIOD / 2.0, self._publish_status_if_due, clock=steady)
        self._rates = CountRates()
        diagnostics_msg.publish_periodically(self, lambda: [self._health_report()])
        what = ', '.join(sorted(self.requested)) if self.requested else 'all topics'
        self.get_logger().info(f"recording {what} to '{self.writer.mcap_path}'")
        try:
            self._discover()
        except Exception:
            self.writer.close()
            raise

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
        if self.requested is not None and self.requested <= set(self.takes):
            self.get_logger().info('all requested topics are subscribed; stopping discovery')
            self._discovery_timer.cancel()
            return
        for name, types in self.get_topic_names_and_types():
            if name in self.takes or not self._wanted(name):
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
        request = replace(request, history='keep_last', depth=self.params.values.queue_depth)
        self.writer.create_topic(name, type_name, offers, type_hash)
        self._steps[name] = TopicSteps(stamped=_is_stamped(msg_class))
        # no QoS event handlers: _warn_about_new_publishers reports the publishers whose QoS
        # the subscription cannot receive
        self.takes.subscribe(name, msg_class, qos_to_rclpy(request), self._make_callback(name))
        self._used_qos[name] = request
        self._status_due = True
        self.get_logger().info(f"subscribed to topic '{name}' [{type_name}] "
                               f'({request.reliability}, {request.durability})')

    def _make_callback(self, name: str):
        writer, clock = self.writer, self.get_clock()
        use_sim_time = self.use_sim_time
        steps = self._steps[name]

        def on_message(data: bytes, info) -> None:
            steps.add(data)
            if steps.received == 1:
                self._status_due = True
                self.get_logger().info(f"receiving '{name}'")
            recv = int(info.get('received_timestamp') or 0) if info else 0
            send = int(info.get('source_timestamp') or 0) if info else 0
            # for the drain at stop: when this topic was last taken, and whether what it takes
            # now arrived after the stop (then its backlog is empty)
            self._taken[name] = (time.monotonic(),
                                 self._stop_ns is not None and recv > self._stop_ns)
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

    # --------------------------------------------------------------------------------- status
    def _status(self, message: str, level=DiagnosticStatus.OK) -> DiagnosticStatus:
        values = [KeyValue(key=name, value=str(steps.received))
                  for name, steps in sorted(self._steps.items())]
        return DiagnosticStatus(level=level, name=self.get_fully_qualified_name(),
                                message=message, hardware_id=str(self.writer.mcap_path),
                                values=values)

    def _publish_status_if_due(self) -> None:
        now = time.monotonic()
        if self._status_due and now - self._status_sent >= STATUS_PERIOD:
            self._status_due, self._status_sent = False, now
            self.status_pub.publish(self._status('recording'))

    # ------------------------------------------------------------------- /diagnostics (C)
    def _health_report(self) -> Report:
        counts = {name: steps.received for name, steps in sorted(self._steps.items())}
        return record_report.diagnostics(
            self.get_fully_qualified_name(), self.get_namespace(), counts,
            self._rates.update(time.monotonic_ns(), counts), self._write_errors,
            str(self.writer.mcap_path))

    # --------------------------------------------------------------------------------- closing
    def drain(self, executor) -> None:
        """Stop discovery and take what had arrived before the stop: spin until every topic has
        given a message received after the stop, or nothing for STOP_QUIET_PERIOD (wall); at
        most STOP_DRAIN_MAX."""
        self._discovery_timer.cancel()
        self._stop_ns = time.time_ns()        # the clock of MessageInfo received_timestamp
        t0 = time.monotonic()

        def drained(name: str, now: float) -> bool:
            last, after_stop = self._taken.get(name, (0.0, False))
            return after_stop or now - max(last, t0) >= STOP_QUIET_PERIOD
        while time.monotonic() - t0 < STOP_DRAIN_MAX:
            self.takes.spin_once(timeout_sec=0.02, executor=executor)
            now = time.monotonic()
            if all(drained(name, now) for name in self.takes):
                break

    def close(self) -> None:
        self.takes.destroy()
        period = self.params.values.step_period
        reports = [report(name, steps, period) for name, steps in sorted(self._steps.items())]
        self.writer.metadata.custom_data.update(record_report.custom_data(reports))
        meta = self.writer.close()
        log = self.get_logger()
        log.info(f"recording stopped: {meta.message_count} messages in '{self.output}'"
                 + ('' if reports else ' (no topics)'))
        for r in reports:
            log.info('  ' + r.text())
        warnings = record_report.warnings(reports, self._write_errors)
        for text in warnings:
            log.warning(text)
        level = DiagnosticStatus.WARN if warnings else DiagnosticStatus.OK
        self.status_pub.publish(self._status('stopped', level))

    def destroy_node(self) -> None:
        self.takes.destroy()        # rcl subscriptions of the node: before the node goes
        super().destroy_node()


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
        try:
            node = BagRecorder(ns.output, ns.topics)
        except (BagWriterError, *CONFIGURATION_ERRORS) as exc:   # bad parameters or output
            print(f'[FATAL] cannot start: {exc}', file=sys.stderr)
            return 1
        # the node's own timers and services (the recorded topics: BagRecorder.takes)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not stop.is_set() and rclpy.ok():
            node.takes.spin_once(SPIN_TIMEOUT, executor)
        if rclpy.ok():
            node.drain(executor)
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
