"""ROS 2 node `bag_play`: plays a rosbag2 MCAP bag back (as ``ros2 bag play`` does in Jazzy,
which this machine does not have).

Usage::

    ros2 run sim_pkg bag_play BAG [options] [--ros-args ...]
    ros2 run sim_pkg bag_play run1 --rate 2.0 --topics /odom /map_cloud --clock
    ros2 run sim_pkg bag_play run1/run1_0.mcap --ros-args -p loop:=true -r /odom:=/replay/odom

BAG is a bag folder (with or without metadata.yaml) or a ``.mcap`` file. Each option has a
parameter of the same meaning; an option given on the command line wins.

==================  ===================  ======  ==========================================
parameter           option               default meaning
==================  ===================  ======  ==========================================
``bag``             BAG                  ``''``  bag folder or .mcap file
``rate``            ``--rate R``         1.0     playback speed factor (> 0)
``topics``          ``--topics T ...``   []      topics to play (empty = all)
``loop``            ``--loop``           false   play again from the start when done
``start_offset``    ``--start-offset S`` 0.0     skip the first S seconds of the bag
``delay``           ``--delay S``        0.0     wait S wall seconds (publishers up) first
``clock``           ``--clock [HZ]``     0.0     publish /clock (bag time) at HZ; 0 = off
                                                 (``--clock`` alone = 40 Hz, as rosbag2)
``keep_alive``      ``--keep-alive``     false   keep the publishers (latched topics) after
                                                 the end, until SIGINT
==================  ===================  ======  ==========================================

Messages are republished as the recorded bytes, at their recorded receive times (scaled by
`rate`), with the recorded QoS (rosbag2's adapt_offer_to_recorded_offers: the recorded profile
with keep-last-10 history), so transient-local topics stay latched. A truncated bag plays up to
its last complete chunk with a warning. A missing, unreadable or non-ROS file is reported and
the exit code is 1.
"""
from __future__ import annotations

import argparse
import sys
import threading
import time
from typing import Optional

import rclpy
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import SingleThreadedExecutor
from rclpy.expand_topic_name import expand_topic_name
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args
from rosgraph_msgs.msg import Clock as ClockMsg

from sim_pkg.bag.qos import adapt_offer_to_recorded_offers
from sim_pkg.bag.reader import BagError, BagReader
from sim_pkg.bag.ros import StopFlag, import_message_type, install_stop_handlers, qos_to_rclpy

DEFAULT_CLOCK_HZ = 40.0


class UsageError(ValueError):
    pass


class BagPlayer(Node):

    def __init__(self, cli: argparse.Namespace) -> None:
        super().__init__('bag_play')
        p = self._declare_parameters()

        def pick(cli_value, param):
            return param if cli_value is None else cli_value

        self.bag = pick(cli.bag, p['bag'])
        self.rate = float(pick(cli.rate, p['rate']))
        self.loop = bool(cli.loop or p['loop'])
        self.start_offset = float(pick(cli.start_offset, p['start_offset']))
        self.delay = float(pick(cli.delay, p['delay']))
        self.clock_hz = float(pick(cli.clock, p['clock']))
        self.keep_alive = bool(cli.keep_alive or p['keep_alive'])
        topics = cli.topics if cli.topics else p['topics']
        self.topics = ({expand_topic_name(t, self.get_name(), self.get_namespace())
                        for t in topics} if topics else None)
        if not self.bag:
            raise UsageError('no bag given (bag_play BAG, or -p bag:=PATH)')
        if not self.rate > 0.0:
            raise UsageError(f'rate must be > 0, got {self.rate}')
        if self.start_offset < 0.0 or self.delay < 0.0 or self.clock_hz < 0.0:
            raise UsageError('start_offset, delay and clock must be >= 0')
        self._bag_pubs: dict[str, object] = {}
        self._clock_pub = None

    def _declare_parameters(self) -> dict:
        defaults = {
            'bag': ('', 'bag folder or .mcap file'),
            'rate': (1.0, 'playback speed factor (> 0)'),
            'topics': (Parameter.Type.STRING_ARRAY, 'topics to play; empty = all'),
            'loop': (False, 'play again from the start when done'),
            'start_offset': (0.0, 'skip the first seconds of the bag [s]'),
            'delay': (0.0, 'wall time to wait before playing, publishers up [s]'),
            'clock': (0.0, 'publish /clock (bag time) at this rate [Hz]; 0 = off'),
            'keep_alive': (False, 'keep publishing nodes up (latched topics) after the end'),
        }
        return {name: self.declare_parameter(name, value,
                                             ParameterDescriptor(description=doc)).value
                for name, (value, doc) in defaults.items()}

    def play(self, stop: StopFlag) -> int:
        log = self.get_logger()
        reader = BagReader(self.bag)
        try:
            return self._play(reader, stop, log)
        finally:
            reader.close()

    def _play(self, reader: BagReader, stop: StopFlag, log) -> int:
        for warning in reader.warnings:
            log.warning(warning)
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
            for msg in reader.messages(topics=names, start_time=start):
                due = t0 + (msg.log_time - start) * 1e-9 / self.rate
                if not self._wait_until(due, t0, start, stop):
                    break
                self._bag_pubs[msg.topic].publish(msg.data)
                played += 1
            if not self.loop:
                break
        log.info(f'played {played} messages')
        if self.keep_alive and not stop.is_set():
            log.info('keeping the publishers up until SIGINT (keep_alive)')
            stop.wait()
        return 0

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
    code = 0
    try:
        node = BagPlayer(cli)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        spinner = threading.Thread(target=executor.spin, daemon=True)
        spinner.start()
        code = node.play(stop)
    except UsageError as exc:
        logger.error(str(exc))
        code = 2
    except BagError as exc:
        logger.error(str(exc))
        code = 1
    except KeyboardInterrupt:
        pass
    finally:
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        if spinner is not None:
            spinner.join(timeout=1.0)
    return code


if __name__ == '__main__':
    sys.exit(main())
