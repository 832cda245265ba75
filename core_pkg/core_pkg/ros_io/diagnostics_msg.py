"""diagnostic_msgs/DiagnosticArray from `health.Report`s: the only conversion the nodes do for
`/diagnostics` (interface C: absolute topic, 1 Hz wall, plain reliable publisher)."""
from __future__ import annotations

import time
from typing import Callable, Iterable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from core_pkg.health import PERIOD, Report

TOPIC = '/diagnostics'
QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.VOLATILE)


def diagnostic_array(reports: Iterable[Report]) -> DiagnosticArray:
    """One DiagnosticStatus per report. header.stamp is wall time (the reports are taken on a
    wall timer; sim time would put them on the lockstep grid, where the recorder's step check
    would take the 1 Hz samples for gaps)."""
    msg = DiagnosticArray()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(time.time_ns(), 1_000_000_000)
    msg.status = [DiagnosticStatus(level=bytes([r.level]), name=r.name, message=r.message,
                                   hardware_id=r.hardware_id,
                                   values=[KeyValue(key=k, value=v) for k, v in r.values])
                  for r in reports]
    return msg


def publish_periodically(node, reports: Callable[[], Iterable[Report]]) -> None:
    """/diagnostics of `node`: `reports()` every health.PERIOD of wall time (a steady timer, so
    in every lifecycle state and whatever the node clock)."""
    pub = node.create_publisher(DiagnosticArray, TOPIC, QOS)
    node.create_timer(PERIOD, lambda: pub.publish(diagnostic_array(reports())),
                      clock=Clock(clock_type=ClockType.STEADY_TIME))
