"""rosbag2 bag metadata and the MCAP conventions of rosbag2's MCAP storage plugin; no rclpy.

- Channel metadata (``rosbag2_storage_mcap/src/mcap_storage.cpp``, ``create_topic``):
  ``offered_qos_profiles`` (``sim_pkg.bag.qos``) and ``topic_type_hash``.
- A Metadata record named ``rosbag2`` holding only ``serialized_metadata`` (``YAML::Dump`` of the
  BagMetadata, ``ros_distro`` inside it), written when the file is opened and again before it is
  closed (``sequential_writer.cpp`` calls ``update_metadata`` in ``open()`` and ``close()``).
- ``metadata.yaml`` = ``{rosbag2_bagfile_information: BagMetadata}``, version 9, key order of
  ``rosbag2_storage/include/rosbag2_storage/yaml.hpp``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import yaml

from sim_pkg.bag.qos import QosProfile, parse_qos_profiles
from sim_pkg.bag.yaml_emit import emit_yaml

PROFILE = 'ros2'
STORAGE_IDENTIFIER = 'mcap'
MESSAGE_ENCODING = 'cdr'
METADATA_RECORD_NAME = 'rosbag2'
METADATA_KEY = 'serialized_metadata'
METADATA_VERSION = 9
METADATA_FILENAME = 'metadata.yaml'
CHANNEL_QOS_KEY = 'offered_qos_profiles'
CHANNEL_TYPE_HASH_KEY = 'topic_type_hash'
NS_MAX = 2 ** 63 - 1          # std::chrono::nanoseconds::max(): "no message yet" start time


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
        node = yaml.safe_load(text)
        if wrapped:
            if not isinstance(node, dict) or 'rosbag2_bagfile_information' not in node:
                raise ValueError('no rosbag2_bagfile_information in metadata')
            node = node['rosbag2_bagfile_information']
        return cls.from_node(node)
