"""The rosbag2 (ROS 2 Jazzy) MCAP conventions, without rclpy: message definitions, QoS YAML,
bag metadata and the small YAML emitter that writes them the way yaml-cpp does.

What rosbag2 Jazzy (0.26.x) writes, and where it comes from:

- Schema records (``rosbag2_cpp/message_definitions/local_message_definition_source.cpp``):
  encoding ``ros2msg``; data = the type's ``.msg`` text verbatim, then for every dependency, depth
  first in sorted order and each only once, ``"\\n"`` + a line of 80 ``=`` + ``"MSG: "`` + the
  dependency's name as written in the field (``std_msgs/Header``, ``pkg/Type`` for types of the
  same package) + ``"\\n"`` + its text. When a ``.msg`` is missing it falls back to ``ros2idl``
  (every definition, the root too, preceded by the delimiter with ``IDL: pkg/msg/Type``); when
  nothing is found the schema gets encoding ``unknown`` and no data.
- Channel metadata (``rosbag2_storage_mcap/src/mcap_storage.cpp``, ``create_topic``):
  ``offered_qos_profiles`` = ``YAML::Dump`` of the publishers' QoS list, policies as strings since
  metadata version 9 (``rosbag2_storage/src/rosbag2_storage/qos.cpp``), and ``topic_type_hash``.
- A Metadata record named ``rosbag2`` holding only ``serialized_metadata`` (``YAML::Dump`` of the
  BagMetadata, ``ros_distro`` inside it), written when the file is opened and again before it is
  closed (``sequential_writer.cpp`` calls ``update_metadata`` in ``open()`` and ``close()``).
- ``metadata.yaml`` = ``{rosbag2_bagfile_information: BagMetadata}``, version 9, key order of
  ``rosbag2_storage/include/rosbag2_storage/yaml.hpp``.
"""
from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from typing import Callable, Iterable, Optional

PROFILE = 'ros2'
STORAGE_IDENTIFIER = 'mcap'
MESSAGE_ENCODING = 'cdr'
SCHEMA_ENCODING_MSG = 'ros2msg'
SCHEMA_ENCODING_IDL = 'ros2idl'
SCHEMA_ENCODING_UNKNOWN = 'unknown'
METADATA_RECORD_NAME = 'rosbag2'
METADATA_KEY = 'serialized_metadata'
METADATA_VERSION = 9
METADATA_FILENAME = 'metadata.yaml'
CHANNEL_QOS_KEY = 'offered_qos_profiles'
CHANNEL_TYPE_HASH_KEY = 'topic_type_hash'
DEFINITION_DELIMITER = '=' * 80 + '\n'
NS_MAX = 2 ** 63 - 1          # std::chrono::nanoseconds::max(): "no message yet" start time
MAX_RECURSION_DEPTH = 50      # ROSBAG2_CPP_LOCAL_MESSAGE_DEFINITION_SOURCE_MAX_RECURSION_DEPTH


# ============================================================================ message definitions

class DefinitionNotFoundError(LookupError):
    """No .msg (or .idl) file for a type."""


# Field types of .msg definitions ("foo_msgs/Bar" in "foo_msgs/Bar[] bar"); rosbag2's regex.
_MSG_FIELD_TYPE_RE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+', re.ASCII)
# Includes of .idl definitions ("foo_msgs/msg/Bar" in #include <foo_msgs/msg/Bar.idl>).
_IDL_INCLUDE_RE = re.compile(r'(?:^|\n)#include\s+(?:"|<)([a-zA-Z0-9_/]+)\.idl(?:"|>)', re.ASCII)
_PRIMITIVE_TYPES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32',
    'uint32', 'int64', 'uint64', 'string'})
_ROS_NAME = '[a-zA-Z][a-zA-Z0-9_]*'
_TYPE_NO_NAMESPACE_RE = re.compile(f'^({_ROS_NAME})/({_ROS_NAME})$')
_TYPE_WITH_NAMESPACE_RE = re.compile(f'^({_ROS_NAME})/({_ROS_NAME})/({_ROS_NAME})$')


def parse_msg_dependencies(text: str, package: str) -> list[str]:
    """Non-primitive field types of a .msg text, qualified with `package` when unqualified,
    sorted and unique (rosbag2 keeps them in a std::set)."""
    deps = set()
    for match in _MSG_FIELD_TYPE_RE.finditer(text):
        name = match.group(1)
        if name in _PRIMITIVE_TYPES:
            continue
        deps.add(name if '/' in name else f'{package}/{name}')
    return sorted(deps)


def parse_idl_dependencies(text: str) -> list[str]:
    return sorted({m.group(1) for m in _IDL_INCLUDE_RE.finditer(text)})


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """'pkg/Type' or 'pkg/msg/Type' -> (pkg, namespace, Type)."""
    match = _TYPE_NO_NAMESPACE_RE.match(type_name)
    if match:
        return match.group(1), 'msg', match.group(2)
    match = _TYPE_WITH_NAMESPACE_RE.match(type_name)
    if match:
        return match.group(1), match.group(2), match.group(3)
    raise ValueError(f'invalid message type name: {type_name!r}')


def _ament_share_directory(package: str) -> str:
    from ament_index_python.packages import (PackageNotFoundError,
                                             get_package_share_directory)
    try:
        return get_package_share_directory(package)
    except (PackageNotFoundError, ValueError, LookupError) as exc:
        raise DefinitionNotFoundError(package) from exc


@dataclass(frozen=True)
class MessageDefinition:
    type_name: str
    encoding: str          # ros2msg, ros2idl or unknown
    data: str              # the full concatenated definition ('' when unknown)


class MessageDefinitionSource:
    """Builds rosbag2's complete message definitions from installed .msg/.idl files.

    `share_directory(package)` returns a package's share directory (default: the ament index)
    and raises DefinitionNotFoundError (or LookupError) when there is none.
    """

    def __init__(self, share_directory: Optional[Callable[[str], str]] = None) -> None:
        self._share_directory = share_directory or _ament_share_directory
        self._texts: dict[tuple[str, str], tuple[str, list[str]]] = {}
        self._cache: dict[str, MessageDefinition] = {}

    def _load(self, type_name: str, fmt: str) -> tuple[str, list[str]]:
        key = (type_name, fmt)
        if key not in self._texts:
            package, namespace, name = split_type_name(type_name)
            try:
                share = self._share_directory(package)
            except LookupError as exc:
                raise DefinitionNotFoundError(type_name) from exc
            path = os.path.join(share, namespace, f'{name}.{fmt}')
            try:
                with open(path, encoding='utf-8', newline='') as f:
                    text = f.read()
            except OSError as exc:
                raise DefinitionNotFoundError(type_name) from exc
            deps = (parse_msg_dependencies(text, package) if fmt == 'msg'
                    else parse_idl_dependencies(text))
            self._texts[key] = (text, deps)
        return self._texts[key]

    @staticmethod
    def delimiter(type_name: str, fmt: str) -> str:
        return DEFINITION_DELIMITER + ('MSG: ' if fmt == 'msg' else 'IDL: ') + type_name + '\n'

    def _full_text(self, root: str, fmt: str) -> str:
        seen: set[str] = set()

        def append(type_name: str, depth: int) -> str:
            if depth <= 0:
                raise RecursionError(f'reached max recursion depth resolving definition of {root}')
            text, deps = self._load(type_name, fmt)
            out = [text]
            for dep in deps:
                if dep not in seen:
                    seen.add(dep)
                    out.append('\n' + self.delimiter(dep, fmt) + append(dep, depth - 1))
            return ''.join(out)

        result = append(root, MAX_RECURSION_DEPTH)
        return result if fmt == 'msg' else self.delimiter(root, fmt) + result

    def get(self, type_name: str) -> MessageDefinition:
        """The definition of `type_name` ('pkg/msg/Type') as rosbag2 stores it in a Schema."""
        if type_name not in self._cache:
            try:
                try:
                    definition = MessageDefinition(type_name, SCHEMA_ENCODING_MSG,
                                                   self._full_text(type_name, 'msg'))
                except DefinitionNotFoundError:
                    definition = MessageDefinition(type_name, SCHEMA_ENCODING_IDL,
                                                   self._full_text(type_name, 'idl'))
            except (DefinitionNotFoundError, ValueError, RecursionError):
                definition = MessageDefinition(type_name, SCHEMA_ENCODING_UNKNOWN, '')
            self._cache[type_name] = definition
        return self._cache[type_name]


# ============================================================================ QoS profiles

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
        import yaml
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
        request = _replace(request, reliability='best_effort')
    if latched == len(offers):
        request = _replace(request, durability='transient_local')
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
        return _replace(ref, history='keep_last', depth=10), []
    return QosProfile(), ['not all original publishers offered the same QoS profile: falling '
                          'back to the default publisher profile']


def _replace(profile: QosProfile, **changes) -> QosProfile:
    from dataclasses import replace
    return replace(profile, **changes)


# ============================================================================ bag metadata

@dataclass
class TopicMetadata:
    name: str
    type: str
    serialization_format: str = MESSAGE_ENCODING
    offered_qos_profiles: list[QosProfile] = field(default_factory=list)
    type_description_hash: str = ''


@dataclass
class TopicInformation:
    topic_metadata: TopicMetadata
    message_count: int = 0


@dataclass
class FileInformation:
    path: str
    starting_time: int = NS_MAX
    duration: int = 0
    message_count: int = 0


@dataclass
class BagMetadata:
    """rosbag2_storage::BagMetadata (without bag_size, which is never serialized)."""

    version: int = METADATA_VERSION
    storage_identifier: str = STORAGE_IDENTIFIER
    duration: int = 0
    starting_time: int = NS_MAX
    message_count: int = 0
    topics_with_message_count: list[TopicInformation] = field(default_factory=list)
    compression_format: str = ''
    compression_mode: str = ''
    relative_file_paths: list[str] = field(default_factory=list)
    files: list[FileInformation] = field(default_factory=list)
    custom_data: dict[str, str] = field(default_factory=dict)
    ros_distro: str = ''

    def to_node(self) -> dict:
        """The mapping of rosbag2's convert<BagMetadata>::encode, in its key order."""
        return {
            'version': self.version,
            'storage_identifier': self.storage_identifier,
            'duration': {'nanoseconds': self.duration},
            'starting_time': {'nanoseconds_since_epoch': self.starting_time},
            'message_count': self.message_count,
            'topics_with_message_count': [{
                'topic_metadata': {
                    'name': t.topic_metadata.name,
                    'type': t.topic_metadata.type,
                    'serialization_format': t.topic_metadata.serialization_format,
                    'offered_qos_profiles': [
                        p.to_node() for p in t.topic_metadata.offered_qos_profiles],
                    'type_description_hash': t.topic_metadata.type_description_hash,
                },
                'message_count': t.message_count,
            } for t in self.topics_with_message_count],
            'compression_format': self.compression_format,
            'compression_mode': self.compression_mode,
            'relative_file_paths': list(self.relative_file_paths),
            'files': [{
                'path': f.path,
                'starting_time': {'nanoseconds_since_epoch': f.starting_time},
                'duration': {'nanoseconds': f.duration},
                'message_count': f.message_count,
            } for f in self.files],
            'custom_data': dict(self.custom_data) or None,   # an empty map is a null node
            'ros_distro': self.ros_distro,
        }

    def serialized(self) -> str:
        """The `serialized_metadata` value of the MCAP `rosbag2` Metadata record."""
        return emit_yaml(self.to_node())

    def metadata_yaml(self) -> str:
        """The text of metadata.yaml."""
        return emit_yaml({'rosbag2_bagfile_information': self.to_node()})

    @classmethod
    def from_node(cls, node: dict) -> 'BagMetadata':
        """From a parsed BagMetadata mapping (versions 4..9)."""
        if not isinstance(node, dict):
            raise ValueError('bag metadata is not a mapping')
        version = int(node.get('version', 0))

        def ns(value, key):
            return int((value or {}).get(key, 0))

        topics = []
        for item in node.get('topics_with_message_count') or []:
            tm = item.get('topic_metadata') or {}
            topics.append(TopicInformation(TopicMetadata(
                name=str(tm.get('name', '')), type=str(tm.get('type', '')),
                serialization_format=str(tm.get('serialization_format', '')),
                offered_qos_profiles=parse_qos_profiles(tm.get('offered_qos_profiles')),
                type_description_hash=str(tm.get('type_description_hash') or '')),
                int(item.get('message_count', 0))))
        files = [FileInformation(str(f.get('path', '')),
                                 ns(f.get('starting_time'), 'nanoseconds_since_epoch'),
                                 ns(f.get('duration'), 'nanoseconds'),
                                 int(f.get('message_count', 0)))
                 for f in node.get('files') or []]
        return cls(version=version,
                   storage_identifier=str(node.get('storage_identifier', '')),
                   duration=ns(node.get('duration'), 'nanoseconds'),
                   starting_time=ns(node.get('starting_time'), 'nanoseconds_since_epoch'),
                   message_count=int(node.get('message_count', 0)),
                   topics_with_message_count=topics,
                   compression_format=str(node.get('compression_format') or ''),
                   compression_mode=str(node.get('compression_mode') or ''),
                   relative_file_paths=[str(p) for p in node.get('relative_file_paths') or []],
                   files=files,
                   custom_data={str(k): str(v)
                                for k, v in (node.get('custom_data') or {}).items()},
                   ros_distro=str(node.get('ros_distro') or ''))

    @classmethod
    def from_yaml(cls, text: str, wrapped: bool) -> 'BagMetadata':
        import yaml
        node = yaml.safe_load(text)
        if wrapped:
            if not isinstance(node, dict) or 'rosbag2_bagfile_information' not in node:
                raise ValueError('no rosbag2_bagfile_information in metadata')
            node = node['rosbag2_bagfile_information']
        return cls.from_node(node)


# =========================================================================== YAML, yaml-cpp style

_PLAIN_UNSAFE_START = set('-?:,[]{}#&*!|>\'"%@`')
_RESOLVES_TO_OTHER = re.compile(
    r'^(?:~|null|Null|NULL|true|True|TRUE|false|False|FALSE|yes|Yes|YES|no|No|NO|on|On|ON|off|'
    r'Off|OFF|y|Y|n|N|[-+]?(?:\d[\d_]*)?\.?\d[\d_]*(?:[eE][-+]?\d+)?|[-+]?\.(?:inf|Inf|INF)|'
    r'\.(?:nan|NaN|NAN)|0x[0-9a-fA-F]+|0o[0-7]+)$')


def _scalar(value) -> str:
    if value is None:
        return '~'
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    text = str(value)
    if (text == '' or text[0] in _PLAIN_UNSAFE_START or text != text.strip()
            or ': ' in text or ' #' in text or text.endswith(':') or '\n' in text
            or '\t' in text or _RESOLVES_TO_OTHER.match(text) or not text.isprintable()):
        escaped = (text.replace('\\', '\\\\').replace('"', '\\"').replace('\n', '\\n')
                   .replace('\t', '\\t'))
        return f'"{escaped}"'
    return text


def _emit(value, indent: int, lines: list[str], prefix: str) -> None:
    """Append `value` as block YAML; `prefix` is what precedes it on its first line."""
    pad = ' ' * indent
    if isinstance(value, dict) and value:
        first = True
        for key, item in value.items():
            head = (prefix if first else pad) + f'{_scalar(key)}:'
            first = False
            if isinstance(item, dict) and item:
                lines.append(head)
                _emit(item, indent + 2, lines, ' ' * (indent + 2))
            elif isinstance(item, list) and item:
                lines.append(head)
                _emit(item, indent + 2, lines, ' ' * (indent + 2))
            else:
                lines.append(head + ' ' + _inline(item))
    elif isinstance(value, list) and value:
        for i, item in enumerate(value):
            head = (prefix if i == 0 else pad) + '- '
            if isinstance(item, (dict, list)) and item:
                _emit(item, indent + 2, lines, head)
            else:
                lines.append(head + _inline(item))
    else:
        lines.append(prefix + _inline(value))


def _inline(value) -> str:
    if isinstance(value, dict):
        return '{}'
    if isinstance(value, list):
        return '[]'
    return _scalar(value)


def emit_yaml(value) -> str:
    """Block-style YAML as yaml-cpp's emitter writes it (2-space indent, sequences indented under
    their key, `~` for null, `""` for empty strings, no trailing newline)."""
    lines: list[str] = []
    _emit(value, 0, lines, '')
    return '\n'.join(lines)
