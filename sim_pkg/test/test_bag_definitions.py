"""Unit tests for sim_pkg.bag.definitions (no rclpy): rosbag2's message definition
concatenation. Expected texts are written out by hand from rosbag2 Jazzy's
local_message_definition_source.cpp and its test, not produced by the module under test.
"""
from pathlib import Path

import pytest

from sim_pkg.bag.definitions import (MessageDefinitionSource, parse_msg_dependencies,
                                     split_type_name)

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
