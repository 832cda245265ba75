"""ROS 2 node `bag_play`: plays a rosbag2 MCAP bag back (as ``ros2 bag play`` does in Jazzy,
which this machine does not have).

Usage::

    ros2 run sim_pkg bag_play BAG [options] [--ros-args ...]
    ros2 run sim_pkg bag_play run1 --rate 2.0 --topics /odom /map_cloud --clock
    ros2 run sim_pkg bag_play run1/run1_0.mcap --ros-args -p loop:=true -r /odom:=/replay/odom

BAG is a bag folder (with or without metadata.yaml) or a ``.mcap`` file. Parameters: the table
of ``sim_pkg.bag.params.PlayParameters`` (README, "Bags"); each option has a parameter of the same
meaning, and an option given on the command line wins (checked against the same ranges).

Messages are republished as the recorded bytes, at their recorded receive times (scaled by
`rate`), with the recorded QoS (rosbag2's adapt_offer_to_recorded_offers: the recorded profile
with keep-last-10 history), so transient-local topics stay latched.

Exit status: 0 = played (to the end, or stopped by SIGINT/SIGTERM), also a truncated bag (played
up to its last complete chunk, with a warning); 1 = bad parameters or options (one ``[FATAL]``
line) or a bag that cannot be opened (missing, not MCAP, not ROS 2: one ``[ERROR]`` line);
3 = played, but damaged chunks were skipped (one ``[ERROR]`` line per chunk, naming its offset).
"""
from __future__ import annotations

import argparse
import sys
import threading
import time
from typing import Optional

import rclpy
from builtin_interfaces.msg import Time
from rclpy.executors import SingleThreadedExecutor
from rclpy.expand_topic_name import expand_topic_name
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args
from rosgraph_msgs.msg import Clock as ClockMsg

from sim_pkg.bag.params import PlayParameters
from sim_pkg.bag.qos import adapt_offer_to_recorded_offers
from sim_pkg.bag.reader import BagError, BagReader
from core_pkg.ros_io.stop import StopFlag, install_stop_handlers
from sim_pkg.bag.ros import import_message_type, qos_to_rclpy
from core_pkg.ros_io.node_main import CONFIGURATION_ERRORS, SPIN_TIMEOUT
from core_pkg.ros_io.parameters import NodeParameters
from core_pkg.schema import build

DEFAULT_CLOCK_HZ = 40.0


EXIT_DAMAGED = 3


class BagPlayer(Node):

    def __init__(self, cli: argparse.Namespace) -> None:
        super().__init__('bag_play')
        self.params = NodeParameters(self, PlayParameters)
        given = {'bag': cli.bag, 'rate': cli.rate, 'start_offset': cli.start_offset,
                 'delay': cli.delay, 'clock': cli.clock, 'topics': cli.topics or None,
                 'loop': cli.loop or None, 'keep_alive': cli.keep_alive or None}
        p = build(PlayParameters, {k: v for k, v in given.items() if v is not None},
                  base=self.params.values)                 # ValueError: a bad option
        if not p.bag:
            raise ValueError('no bag given (bag_play BAG, or -p bag:=PATH)')
        self.bag, self.rate, self.loop = p.bag, p.rate, p.loop
        self.start_offset, self.delay, self.clock_hz = p.start_offset, p.delay, p.clock
        self.keep_alive = p.keep_alive
        self.topics = ({expand_topic_name(t, self.get_name(), self.get_namespace())
                        for t in p.topics if t} if any(p.topics) else None)
        self._bag_pubs: dict[str, object] = {}
        self._clock_pub = None

    def play(self, reader: BagReader, stop: StopFlag) -> int:
        """Play the opened `reader` (closed at the end) until its end or `stop`."""
        try:
            return self._play(reader, stop, self.get_logger())
        finally:
            reader.close()

    def _play(self, reader: BagReader, stop: StopFlag, log) -> int:
        for warning in reader.warnings:
            log.warning(warning)
        for chunk in reader.damaged_chunks:          # found while opening (no summary)
            log.error(f"'{reader.mcap_path}': {chunk}")
        infos = {t.name: t for t in reader.topics()}
        if self.topics is not None:
            for missing in sorted(self.topics - set(infos)):
                log.warning(f"topic '{missing}' is not in the bag")
        for name, info in infos.items():
            if self.topics is not None and name not in self.topics:
                continue
            try:
                msg_class = import_message_type(info.type)
            except (ImportError, AttributeError, ValueError) as exc:
                log.warning(f"ignoring topic '{name}': message type '{info.type}' is not "
                            f'available ({exc})')
                continue
            qos, warnings = adapt_offer_to_recorded_offers(info.offered_qos_profiles)
            for w in warnings:
                log.warning(f"topic '{name}': {w}")
            self._bag_pubs[name] = self.create_publisher(msg_class, name, qos_to_rclpy(qos))
        if not self._bag_pubs:
            log.warning('no topics to play')
            return 0
        if self.clock_hz > 0.0:
            self._clock_pub = self.create_publisher(
                ClockMsg, '/clock', QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))
        log.info(f"playing '{reader.mcap_path}': {reader.message_count} messages on "
                 f'{len(infos)} topics, rate {self.rate}'
                 + (' (truncated bag)' if reader.truncated else ''))
        if self.delay > 0.0 and stop.wait(self.delay):
            return 0

        start = reader.start_time + int(round(self.start_offset * 1e9))
        played = 0
        names = sorted(self._bag_pubs)
        while not stop.is_set():
            t0 = time.monotonic()
            self._next_clock = t0
            for msg in reader.messages(topics=names, start_time=start, on_damaged=lambda c: (
                    log.error(f"'{reader.mcap_path}': {c}"))):
                due = t0 + (msg.log_time - start) * 1e-9 / self.rate
                if not self._wait_until(due, t0, start, stop):
                    break
                self._bag_pubs[msg.topic].publish(msg.data)
                played += 1
            if not self.loop:
                break
        log.info(f'played {played} messages')
        if reader.damaged_chunks:
            log.error(f'{len(reader.damaged_chunks)} damaged chunks were skipped')
        if self.keep_alive and not stop.is_set():
            log.info('keeping the publishers up until SIGINT (keep_alive)')
            stop.wait()
        return EXIT_DAMAGED if reader.damaged_chunks else 0

    def _bag_time(self, now: float, t0: float, start: int) -> int:
        return start + int((now - t0) * self.rate * 1e9)

    def _wait_until(self, due: float, t0: float, start: int, stop: StopFlag) -> bool:
        while True:
            now = time.monotonic()
            if self._clock_pub is not None and now >= self._next_clock:
                t = self._bag_time(now, t0, start)
                self._clock_pub.publish(ClockMsg(clock=Time(sec=t // 1_000_000_000,
                                                            nanosec=t % 1_000_000_000)))
                self._next_clock = max(self._next_clock + 1.0 / self.clock_hz, now)
            if now >= due:
                return not stop.is_set()
            wake = due if self._clock_pub is None else min(due, self._next_clock)
            if stop.wait(max(0.0, wake - now)):
                return False


def parse_args(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog='bag_play', description='Play a rosbag2 MCAP bag. ROS arguments (parameters, '
        'remaps) go after --ros-args.')
    parser.add_argument('bag', nargs='?', default=None, help='bag folder or .mcap file')
    parser.add_argument('--rate', type=float, default=None, help='speed factor (default 1)')
    parser.add_argument('--topics', nargs='+', default=None, help='topics to play (default all)')
    parser.add_argument('--loop', action='store_true', help='play again when done')
    parser.add_argument('--start-offset', type=float, default=None, metavar='S',
                        help='skip the first S seconds of the bag')
    parser.add_argument('--delay', type=float, default=None, metavar='S',
                        help='wait S seconds before playing')
    parser.add_argument('--clock', type=float, nargs='?', const=DEFAULT_CLOCK_HZ, default=None,
                        metavar='HZ', help=f'publish /clock at HZ (default {DEFAULT_CLOCK_HZ})')
    parser.add_argument('--keep-alive', action='store_true',
                        help='keep the publishers up after the end, until SIGINT')
    return parser.parse_args(argv)


def main(args=None) -> int:
    argv = list(sys.argv if args is None else args)
    cli = parse_args(remove_ros_args(argv)[1:])
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = install_stop_handlers()
    logger = rclpy.logging.get_logger('bag_play')
    node: Optional[BagPlayer] = None
    executor = None
    spinner = None
    spinning = threading.Event()
    code = 0
    try:
        try:
            node = BagPlayer(cli)
        except CONFIGURATION_ERRORS as exc:       # bad parameters or options
            print(f'[FATAL] cannot start: {exc}', file=sys.stderr)
            return 1
        reader = BagReader(node.bag)      # a bag that cannot be opened: before any thread runs
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        spinning.set()
        spinner = threading.Thread(target=spin, args=(executor, spinning), daemon=True)
        spinner.start()
        code = node.play(reader, stop)
    except BagError as exc:
        logger.error(str(exc))
        code = 1
    except KeyboardInterrupt:
        pass
    finally:
        # the spinner ends (within one bounded wait) before the executor, the node and the
        # context go: rclpy's Executor.shutdown() from another thread races its wait-set build
        # (a traceback, or a wait that nothing wakes; ros2/rclpy#968)
        spinning.clear()
        if spinner is not None:
            spinner.join(timeout=10.0)
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def spin(executor: SingleThreadedExecutor, spinning: threading.Event) -> None:
    """The node's services (parameters) while the main thread plays, until `spinning` clears."""
    while spinning.is_set():
        executor.spin_once(timeout_sec=SPIN_TIMEOUT)


if __name__ == '__main__':
    sys.exit(main())
