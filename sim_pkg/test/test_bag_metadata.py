"""Unit tests for sim_pkg.bag.metadata and sim_pkg.bag.yaml_emit (no rclpy): metadata.yaml
and the rosbag2 record as rosbag2 Jazzy writes them (yaml.hpp, written out by hand), and the
yaml-cpp style emitter."""
import pytest
import yaml

from sim_pkg.bag.metadata import BagMetadata, FileInformation, TopicInformation, TopicMetadata
from sim_pkg.bag.qos import DURATION_INFINITE, QosProfile
from sim_pkg.bag.yaml_emit import emit_yaml

LATCHED = QosProfile(history='unknown', depth=0, reliability='reliable',
                     durability='transient_local', deadline=DURATION_INFINITE,
                     lifespan=DURATION_INFINITE, liveliness='automatic',
                     liveliness_lease_duration=DURATION_INFINITE)


METADATA_YAML = """rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 500
  starting_time:
    nanoseconds_since_epoch: 1000
  message_count: 3
  topics_with_message_count:
    - topic_metadata:
        name: /map_cloud
        type: sensor_msgs/msg/PointCloud2
        serialization_format: cdr
        offered_qos_profiles:
          - history: unknown
            depth: 0
            reliability: reliable
            durability: transient_local
            deadline:
              sec: 9223372036
              nsec: 854775807
            lifespan:
              sec: 9223372036
              nsec: 854775807
            liveliness: automatic
            liveliness_lease_duration:
              sec: 9223372036
              nsec: 854775807
            avoid_ros_namespace_conventions: false
        type_description_hash: RIHS01_abc
      message_count: 3
    - topic_metadata:
        name: /none
        type: std_msgs/msg/Empty
        serialization_format: cdr
        offered_qos_profiles: []
        type_description_hash: ""
      message_count: 0
  compression_format: ""
  compression_mode: ""
  relative_file_paths:
    - run_0.mcap
  files:
    - path: run_0.mcap
      starting_time:
        nanoseconds_since_epoch: 1000
      duration:
        nanoseconds: 500
      message_count: 3
  custom_data: ~
  ros_distro: jazzy"""


def sample_metadata(**changes) -> BagMetadata:
    meta = BagMetadata(
        duration=500, starting_time=1000, message_count=3,
        topics_with_message_count=[
            TopicInformation(TopicMetadata('/map_cloud', 'sensor_msgs/msg/PointCloud2', 'cdr',
                                           [LATCHED], 'RIHS01_abc'), 3),
            TopicInformation(TopicMetadata('/none', 'std_msgs/msg/Empty'), 0)],
        relative_file_paths=['run_0.mcap'],
        files=[FileInformation('run_0.mcap', 1000, 500, 3)], ros_distro='jazzy')
    for key, value in changes.items():
        setattr(meta, key, value)
    return meta


def test_metadata_yaml_is_rosbag2_jazzy_layout():
    meta = sample_metadata()
    assert meta.metadata_yaml() == METADATA_YAML
    # serialized_metadata is the same mapping without the rosbag2_bagfile_information key
    expected_inner = '\n'.join(line[2:] for line in METADATA_YAML.splitlines()[1:])
    assert meta.serialized() == expected_inner
    assert BagMetadata.from_yaml(METADATA_YAML, wrapped=True) == meta
    assert BagMetadata.from_yaml(meta.serialized(), wrapped=False) == meta


def test_metadata_custom_data_and_empty_bag():
    meta = sample_metadata(custom_data={'robot': 'x1', 'run': '7'})
    parsed = yaml.safe_load(meta.metadata_yaml())['rosbag2_bagfile_information']
    assert parsed['custom_data'] == {'robot': 'x1', 'run': '7'}    # '7' stays a string
    empty = BagMetadata(relative_file_paths=['a_0.mcap'], files=[FileInformation('a_0.mcap')])
    node = yaml.safe_load(empty.serialized())
    assert node['starting_time'] == {'nanoseconds_since_epoch': 2 ** 63 - 1}
    assert node['topics_with_message_count'] == [] and node['custom_data'] is None


@pytest.mark.parametrize('value', ['', 'true', 'no', '123', '1.5e3', '~', 'null', 'a: b', '#x',
                                   '- item', ' lead', 'x #y', 'plain/name_0.mcap', 'RIHS01_ab',
                                   "it's", 'say "hi"', '0x1F', ':colon'])
def test_emitted_strings_parse_back_as_strings(value):
    assert yaml.safe_load(emit_yaml({'k': value})) == {'k': value}
    assert yaml.safe_load(emit_yaml([value, {'n': [value]}])) == [value, {'n': [value]}]


def test_emitter_block_layout():
    assert emit_yaml({'a': {'b': [1, {'c': True, 'd': None}], 'e': []}, 'f': {}}) == (
        'a:\n  b:\n    - 1\n    - c: true\n      d: ~\n  e: []\nf: {}')
