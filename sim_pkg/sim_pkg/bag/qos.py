"""QoS profiles as rosbag2 stores them (channel metadata ``offered_qos_profiles``, metadata.yaml)
and rosbag2's adaptation of the recorder's request and the player's offer to them; no rclpy.

Sources: ``rosbag2_storage/src/rosbag2_storage/qos.cpp`` (YAML, policies as strings since
metadata version 9; integer policies and pre-Jazzy "infinite" durations are read too) and
``Rosbag2QoS::adapt_request_to_offers`` / ``adapt_offer_to_recorded_offers``.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Iterable

import yaml

from sim_pkg.bag.yaml_emit import emit_yaml

HISTORY_NAMES = {0: 'system_default', 1: 'keep_last', 2: 'keep_all', 3: 'unknown'}
RELIABILITY_NAMES = {0: 'system_default', 1: 'reliable', 2: 'best_effort', 3: 'unknown',
                     4: 'best_available'}
DURABILITY_NAMES = {0: 'system_default', 1: 'transient_local', 2: 'volatile', 3: 'unknown',
                    4: 'best_available'}
LIVELINESS_NAMES = {0: 'system_default', 1: 'automatic', 3: 'manual_by_topic', 4: 'unknown',
                    5: 'best_available'}
DURATION_INFINITE = (9223372036, 854775807)   # RMW_DURATION_INFINITE as {sec, nsec}
DURATION_UNSPECIFIED = (0, 0)                 # RMW_DURATION_UNSPEC
# Pre-Jazzy "infinite" values found in old bags (qos.cpp translates them on reading).
_FOXY_INFINITES = {(9223372036, 854775807), (0x7FFFFFFF, 0xFFFFFFFF), (0x7FFFFFFF, 0x7FFFFFFF)}


def duration_from_ns(ns: int) -> tuple[int, int]:
    return (ns // 1_000_000_000, ns % 1_000_000_000)


def duration_to_ns(d: tuple[int, int]) -> int:
    return d[0] * 1_000_000_000 + d[1]


@dataclass(frozen=True)
class QosProfile:
    """An rmw_qos_profile_t with policies by their rmw string names (metadata version 9)."""

    history: str = 'keep_last'
    depth: int = 10
    reliability: str = 'reliable'
    durability: str = 'volatile'
    deadline: tuple[int, int] = DURATION_UNSPECIFIED
    lifespan: tuple[int, int] = DURATION_UNSPECIFIED
    liveliness: str = 'system_default'
    liveliness_lease_duration: tuple[int, int] = DURATION_UNSPECIFIED
    avoid_ros_namespace_conventions: bool = False

    def to_node(self) -> dict:
        """The YAML mapping rosbag2 writes (qos.cpp, convert<Rosbag2QoS>::encode)."""
        return {
            'history': self.history,
            'depth': self.depth,
            'reliability': self.reliability,
            'durability': self.durability,
            'deadline': {'sec': self.deadline[0], 'nsec': self.deadline[1]},
            'lifespan': {'sec': self.lifespan[0], 'nsec': self.lifespan[1]},
            'liveliness': self.liveliness,
            'liveliness_lease_duration': {'sec': self.liveliness_lease_duration[0],
                                          'nsec': self.liveliness_lease_duration[1]},
            'avoid_ros_namespace_conventions': self.avoid_ros_namespace_conventions,
        }

    @classmethod
    def from_node(cls, node: dict) -> 'QosProfile':
        """Reads version 9 (string policies) and version <= 8 (integer policies) mappings."""
        def policy(key: str, names: dict[int, str], default: str) -> str:
            value = node.get(key, default)
            if isinstance(value, bool):
                raise ValueError(f'QoS {key}: {value!r}')
            if isinstance(value, int):
                return names.get(value, 'unknown')
            value = str(value).lower()
            return value if value in names.values() else 'unknown'

        def duration(key: str) -> tuple[int, int]:
            value = node.get(key) or {}
            d = (int(value.get('sec', 0)), int(value.get('nsec', 0)))
            return DURATION_INFINITE if d in _FOXY_INFINITES else d

        return cls(history=policy('history', HISTORY_NAMES, 'keep_last'),
                   depth=int(node.get('depth', 0)),
                   reliability=policy('reliability', RELIABILITY_NAMES, 'reliable'),
                   durability=policy('durability', DURABILITY_NAMES, 'volatile'),
                   deadline=duration('deadline'), lifespan=duration('lifespan'),
                   liveliness=policy('liveliness', LIVELINESS_NAMES, 'system_default'),
                   liveliness_lease_duration=duration('liveliness_lease_duration'),
                   avoid_ros_namespace_conventions=bool(
                       node.get('avoid_ros_namespace_conventions', False)))


def dump_qos_profiles(profiles: Iterable[QosProfile]) -> str:
    """The channel metadata value `offered_qos_profiles` (YAML::Dump of the sequence)."""
    return emit_yaml([p.to_node() for p in profiles])


def parse_qos_profiles(value) -> list[QosProfile]:
    """From a YAML string (channel metadata, metadata.yaml <= v8) or a parsed list (v9)."""
    if value is None or value == '':
        return []
    if isinstance(value, str):
        value = yaml.safe_load(value)
        if value is None:
            return []
    if not isinstance(value, list):
        raise ValueError(f'offered_qos_profiles is not a sequence: {value!r}')
    return [QosProfile.from_node(item) for item in value]


def adapt_request_to_offers(offers: list[QosProfile]) -> tuple[QosProfile, list[str]]:
    """The subscription QoS the recorder requests (Rosbag2QoS::adapt_request_to_offers):
    reliable only if every publisher is, transient local only if every publisher is.
    Returns (profile, warnings)."""
    request = QosProfile()
    warnings = []
    if not offers:
        return request, warnings
    reliable = sum(1 for p in offers if p.reliability == 'reliable')
    latched = sum(1 for p in offers if p.durability == 'transient_local')
    if reliable != len(offers):
        if reliable:
            warnings.append('some, but not all, publishers offer reliable: falling back to best '
                            'effort; some messages from reliable publishers could be dropped')
        request = replace(request, reliability='best_effort')
    if latched == len(offers):
        request = replace(request, durability='transient_local')
    elif latched:
        warnings.append('some, but not all, publishers offer transient local: falling back to '
                        'volatile; previously published latched messages will not be retrieved')
    return request, warnings


def adapt_offer_to_recorded_offers(recorded: list[QosProfile]) -> tuple[QosProfile, list[str]]:
    """The publisher QoS the player offers (Rosbag2QoS::adapt_offer_to_recorded_offers): the
    recorded profile with the default history (keep last 10) when all recorded publishers agree
    on the compatibility policies, else the default profile."""
    if not recorded:
        return QosProfile(), []
    ref = recorded[0]
    same = all((p.reliability, p.durability, p.deadline, p.liveliness,
                p.liveliness_lease_duration) ==
               (ref.reliability, ref.durability, ref.deadline, ref.liveliness,
                ref.liveliness_lease_duration) for p in recorded[1:])
    if same:
        return replace(ref, history='keep_last', depth=10), []
    return QosProfile(), ['not all original publishers offered the same QoS profile: falling '
                          'back to the default publisher profile']

