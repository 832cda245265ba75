"""Unit tests for sim_pkg.bag.definitions, .qos, .metadata and .yaml_emit (no rclpy): rosbag2's
message definition concatenation, QoS YAML, bag metadata and the yaml-cpp style emitter.

Expected texts are written out by hand from rosbag2 Jazzy's sources and tests
(local_message_definition_source.cpp and its test, qos.cpp, yaml.hpp), not produced by the
module under test.
"""
from pathlib import Path

import pytest
import yaml

from sim_pkg.bag.definitions import (MessageDefinitionSource, parse_msg_dependencies,
                                     split_type_name)
from sim_pkg.bag.metadata import BagMetadata, FileInformation, TopicInformation, TopicMetadata
from sim_pkg.bag.qos import (DURATION_INFINITE, QosProfile, adapt_offer_to_recorded_offers,
                             adapt_request_to_offers, dump_qos_profiles, parse_qos_profiles)
from sim_pkg.bag.yaml_emit import emit_yaml

DELIM = '=' * 80 + '\n'


def make_share(tmp_path: Path, files: dict[str, str]):
    """files: {'pkg/msg/Name.msg': text} -> a share_directory(pkg) function over tmp_path."""
    for rel, text in files.items():
        path = tmp_path / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)

    def share(package: str) -> str:
        if not (tmp_path / package).is_dir():
            raise LookupError(package)
        return str(tmp_path / package)
    return share


# ----------------------------------------------------------------------------- definitions

def test_dependency_regex_matches_rosbag2_cases():
    text = ('# pkg_b/NotAType in a comment\n'
            'pkg_b/Inner inner\n'
            'Local[] locals\n'
            'Local[3] fixed\n'
            'pkg_b/Inner[<=2] bounded\n'
            'uint8 CONST=1\n'
            'string<=5 name\n'
            '  float64   x  # indented\n'
            'std_msgs/Header header\n')
    assert parse_msg_dependencies(text, 'pkg_a') == ['pkg_a/Local', 'pkg_b/Inner',
                                                     'std_msgs/Header']


def test_split_type_name():
    assert split_type_name('std_msgs/Header') == ('std_msgs', 'msg', 'Header')
    assert split_type_name('nav_msgs/msg/Odometry') == ('nav_msgs', 'msg', 'Odometry')
    with pytest.raises(ValueError):
        split_type_name('bad name')


def test_rosbag2_test_case_can_find_msg_deps(tmp_path):
    # rosbag2_cpp/test/rosbag2_cpp/test_local_message_definition_source.cpp, can_find_msg_deps
    share = make_share(tmp_path, {
        'rosbag2_test_msgdefs/msg/ComplexMsg.msg': 'rosbag2_test_msgdefs/BasicMsg b\n',
        'rosbag2_test_msgdefs/msg/BasicMsg.msg': 'float32 c\n'})
    d = MessageDefinitionSource(share).get('rosbag2_test_msgdefs/ComplexMsg')
    assert d.encoding == 'ros2msg'
    assert d.data == ('rosbag2_test_msgdefs/BasicMsg b\n'
                      '\n'
                      + DELIM +
                      'MSG: rosbag2_test_msgdefs/BasicMsg\n'
                      'float32 c\n')


def test_depth_first_sorted_each_dependency_once(tmp_path):
    share = make_share(tmp_path, {
        'pkg_a/msg/Outer.msg': ('# outer\nstd_msgs/Header header\npkg_b/Inner inner\n'
                                'Local[] locals\n'),
        'pkg_a/msg/Local.msg': 'int32 x\npkg_b/Inner again\n',
        'pkg_b/msg/Inner.msg': 'float64 v',            # no final newline: kept verbatim
        'std_msgs/msg/Header.msg': 'builtin_interfaces/Time stamp\nstring frame_id\n',
        'builtin_interfaces/msg/Time.msg': 'int32 sec\nuint32 nanosec\n'})
    d = MessageDefinitionSource(share).get('pkg_a/msg/Outer')
    assert d.encoding == 'ros2msg'
    assert d.data == (
        '# outer\nstd_msgs/Header header\npkg_b/Inner inner\nLocal[] locals\n'
        '\n' + DELIM + 'MSG: pkg_a/Local\n' + 'int32 x\npkg_b/Inner again\n'
        '\n' + DELIM + 'MSG: pkg_b/Inner\n' + 'float64 v'
        '\n' + DELIM + 'MSG: std_msgs/Header\n'
        + 'builtin_interfaces/Time stamp\nstring frame_id\n'
        '\n' + DELIM + 'MSG: builtin_interfaces/Time\n' + 'int32 sec\nuint32 nanosec\n')


def test_idl_fallback_and_unknown(tmp_path):
    share = make_share(tmp_path, {
        'p/msg/ComplexIdl.idl': '#include "p/msg/BasicIdl.idl"\n\nmodule p {};\n',
        'p/msg/BasicIdl.idl': 'module p { struct BasicIdl { float x; }; };\n',
        'p/msg/MsgOnIdl.msg': 'p/BasicIdl a\n',
        'p/msg/MsgOnIdl.idl': '#include "p/msg/BasicIdl.idl"\nmodule q {};\n'})
    source = MessageDefinitionSource(share)
    d = source.get('p/msg/ComplexIdl')
    assert d.encoding == 'ros2idl'
    assert d.data == (DELIM + 'IDL: p/msg/ComplexIdl\n' + '#include "p/msg/BasicIdl.idl"\n\n'
                      'module p {};\n' + '\n' + DELIM + 'IDL: p/msg/BasicIdl\n'
                      'module p { struct BasicIdl { float x; }; };\n')
    # a .msg whose dependency only exists as .idl: the whole definition falls back to IDL
    d = source.get('p/msg/MsgOnIdl')
    assert d.encoding == 'ros2idl'
    assert d.data.startswith(DELIM + 'IDL: p/msg/MsgOnIdl\n#include')
    assert source.get('p/msg/Missing').encoding == 'unknown'
    assert source.get('nopkg/msg/X').data == ''
    assert source.get('not a type').encoding == 'unknown'


def test_real_odometry_definition_matches_installed_files():
    from ament_index_python.packages import get_package_share_directory
    d = MessageDefinitionSource().get('nav_msgs/msg/Odometry')
    assert d.encoding == 'ros2msg'
    sections = d.data.split('\n' + DELIM)
    heads = [s.split('\n', 1)[0] for s in sections[1:]]
    # Odometry: {geometry_msgs/PoseWithCovariance, geometry_msgs/TwistWithCovariance,
    # std_msgs/Header}, each expanded depth first before the next (worked out by hand).
    assert heads == ['MSG: geometry_msgs/PoseWithCovariance', 'MSG: geometry_msgs/Pose',
                     'MSG: geometry_msgs/Point', 'MSG: geometry_msgs/Quaternion',
                     'MSG: geometry_msgs/TwistWithCovariance', 'MSG: geometry_msgs/Twist',
                     'MSG: geometry_msgs/Vector3', 'MSG: std_msgs/Header',
                     'MSG: builtin_interfaces/Time']

    def text(pkg, name):
        return (Path(get_package_share_directory(pkg)) / 'msg' / f'{name}.msg').read_text()
    assert sections[0] == text('nav_msgs', 'Odometry')
    for section, head in zip(sections[1:], heads):
        pkg, name = head[5:].split('/')
        assert section == head + '\n' + text(pkg, name)


# ----------------------------------------------------------------------------- QoS

JAZZY_QOS_TEXT = """- history: unknown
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
  avoid_ros_namespace_conventions: false"""

LATCHED = QosProfile(history='unknown', depth=0, reliability='reliable',
                     durability='transient_local', deadline=DURATION_INFINITE,
                     lifespan=DURATION_INFINITE, liveliness='automatic',
                     liveliness_lease_duration=DURATION_INFINITE)


def test_qos_yaml_is_what_jazzy_writes_and_reads_back():
    assert dump_qos_profiles([LATCHED]) == JAZZY_QOS_TEXT
    assert parse_qos_profiles(JAZZY_QOS_TEXT) == [LATCHED]
    two = dump_qos_profiles([LATCHED, QosProfile()])
    assert two.count('- history:') == 2
    assert parse_qos_profiles(two) == [LATCHED, QosProfile()]
    assert parse_qos_profiles('') == []


def test_qos_reads_pre_jazzy_integer_policies_and_foxy_infinity():
    # Humble (metadata version <= 8) wrote enum values; Foxy Fast DDS wrote 2147483647/4294967295
    humble = ('- history: 3\n  depth: 0\n  reliability: 2\n  durability: 2\n'
              '  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n'
              '  lifespan:\n    sec: 0\n    nsec: 0\n  liveliness: 1\n'
              '  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n'
              '  avoid_ros_namespace_conventions: false')
    (q,) = parse_qos_profiles(humble)
    assert (q.history, q.reliability, q.durability, q.liveliness) == (
        'unknown', 'best_effort', 'volatile', 'automatic')
    assert q.deadline == DURATION_INFINITE and q.lifespan == (0, 0)


def test_request_adapts_to_publishers():
    best_effort = QosProfile(reliability='best_effort')
    assert adapt_request_to_offers([]) == (QosProfile(), [])
    req, warn = adapt_request_to_offers([QosProfile(), QosProfile()])
    assert (req.reliability, req.durability, req.depth, warn) == ('reliable', 'volatile', 10, [])
    req, warn = adapt_request_to_offers([QosProfile(), best_effort])
    assert req.reliability == 'best_effort' and len(warn) == 1
    req, warn = adapt_request_to_offers([best_effort])
    assert req.reliability == 'best_effort' and warn == []
    req, warn = adapt_request_to_offers([LATCHED])
    assert (req.reliability, req.durability) == ('reliable', 'transient_local')
    req, warn = adapt_request_to_offers([LATCHED, QosProfile()])
    assert req.durability == 'volatile' and len(warn) == 1


def test_offer_adapts_to_recorded_publishers():
    offer, warn = adapt_offer_to_recorded_offers([LATCHED, LATCHED])
    assert offer.durability == 'transient_local' and offer.reliability == 'reliable'
    assert (offer.history, offer.depth, warn) == ('keep_last', 10, [])
    offer, warn = adapt_offer_to_recorded_offers([LATCHED, QosProfile()])
    assert offer == QosProfile() and len(warn) == 1
    assert adapt_offer_to_recorded_offers([]) == (QosProfile(), [])


# ----------------------------------------------------------------------------- metadata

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
