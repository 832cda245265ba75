"""rclpy glue shared by the bag_record and bag_play nodes: QoS conversions between rclpy and
sim_pkg.bag.qos.QosProfile, message classes by type name, and the reading of the recorder's
``~/recording`` status by the tools that wait for it (SIGINT/SIGTERM: ``core_pkg.ros_io.stop``)."""
from __future__ import annotations

import importlib
from typing import Iterable

from rclpy.duration import Duration
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                       ReliabilityPolicy)

from sim_pkg.bag.definitions import split_type_name
from sim_pkg.bag.qos import (
    DURABILITY_NAMES, DURATION_INFINITE, DURATION_UNSPECIFIED, HISTORY_NAMES, LIVELINESS_NAMES,
    RELIABILITY_NAMES, QosProfile, duration_from_ns, duration_to_ns)


def _duration_ns(value) -> int:
    if isinstance(value, Duration):
        return value.nanoseconds
    if hasattr(value, 'nanoseconds'):
        return int(value.nanoseconds)
    return int(value)


def qos_from_rclpy(q: QoSProfile) -> QosProfile:
    """A discovered endpoint's QoS (get_publishers_info_by_topic) as rosbag2 records it."""
    return QosProfile(
        history=HISTORY_NAMES.get(int(q.history), 'unknown'),
        depth=int(q.depth),
        reliability=RELIABILITY_NAMES.get(int(q.reliability), 'unknown'),
        durability=DURABILITY_NAMES.get(int(q.durability), 'unknown'),
        deadline=duration_from_ns(_duration_ns(q.deadline)),
        lifespan=duration_from_ns(_duration_ns(q.lifespan)),
        liveliness=LIVELINESS_NAMES.get(int(q.liveliness), 'unknown'),
        liveliness_lease_duration=duration_from_ns(_duration_ns(q.liveliness_lease_duration)),
        avoid_ros_namespace_conventions=bool(q.avoid_ros_namespace_conventions))


def _policy(enum_type, names: dict[int, str], name: str):
    for value, text in names.items():
        if text == name and text != 'unknown':
            return enum_type(value)
    return enum_type.SYSTEM_DEFAULT


def _duration(d: tuple[int, int]):
    if d in (DURATION_UNSPECIFIED, DURATION_INFINITE):
        return None            # keep rclpy's default (unspecified = infinite)
    return Duration(nanoseconds=duration_to_ns(d))


def qos_to_rclpy(p: QosProfile) -> QoSProfile:
    """An rclpy profile for a subscription or publisher; 'unknown' policies become the
    system default, infinite durations stay unspecified."""
    if p.history == 'keep_all':
        profile = QoSProfile(history=HistoryPolicy.KEEP_ALL)
    else:
        profile = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=max(1, int(p.depth)))
    profile.reliability = _policy(ReliabilityPolicy, RELIABILITY_NAMES, p.reliability)
    profile.durability = _policy(DurabilityPolicy, DURABILITY_NAMES, p.durability)
    profile.liveliness = _policy(LivelinessPolicy, LIVELINESS_NAMES, p.liveliness)
    for name, value in (('deadline', p.deadline), ('lifespan', p.lifespan),
                        ('liveliness_lease_duration', p.liveliness_lease_duration)):
        d = _duration(value)
        if d is not None:
            setattr(profile, name, d)
    profile.avoid_ros_namespace_conventions = p.avoid_ros_namespace_conventions
    return profile


def import_message_type(type_name: str):
    """The Python class of 'pkg/msg/Type' (ImportError/AttributeError/ValueError if none)."""
    package, namespace, name = split_type_name(type_name)
    return getattr(importlib.import_module(f'{package}.{namespace}'), name)


def is_hidden_topic(name: str) -> bool:
    return any(token.startswith('_') for token in name.split('/'))


def recording_counts(status) -> dict[str, int]:
    """Topic -> messages received so far, from bag_record's ``~/recording`` status
    (diagnostic_msgs/DiagnosticStatus: one KeyValue per subscribed topic)."""
    out = {}
    for kv in status.values:
        try:
            out[kv.key] = int(kv.value)
        except ValueError:
            continue
    return out


def recorder_ready(status, receiving: Iterable[str], subscribed: Iterable[str] = ()) -> bool:
    """True when the recorder (its latest ``~/recording`` status, or None) has received at least
    one message on each topic of `receiving` (so its subscription is matched) and subscribes to
    each topic of `subscribed`. What the demo waits for before it unpauses a lockstep run:
    receiving /clock, <ns>/odom, <ns>/sim_status; subscribed <ns>/rotor_thrusts, ..."""
    if status is None:
        return False
    counts = recording_counts(status)
    return (all(counts.get(t, 0) >= 1 for t in receiving)
            and all(t in counts for t in subscribed))
