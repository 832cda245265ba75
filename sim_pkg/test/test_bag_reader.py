"""Unit tests for sim_pkg.bag.reader (no rclpy): complete, truncated and foreign files, bag
folders, and a bag written by an independent writer (rosbags)."""
import struct
from pathlib import Path

import pytest
from mcap.writer import Writer

from sim_pkg.bag.qos import DURATION_INFINITE, QosProfile
from sim_pkg.bag.reader import BagError, BagReader
from sim_pkg.bag.writer import BagWriter

POINT = 'geometry_msgs/msg/Point'
LATCHED = QosProfile(history='unknown', depth=0, durability='transient_local',
                     deadline=DURATION_INFINITE)
BEST_EFFORT = QosProfile(history='unknown', depth=0, reliability='best_effort')


def cdr_point(x) -> bytes:
    return b'\x00\x01\x00\x00' + struct.pack('<3d', x, 0.0, 0.0)


def x_of(data: bytes) -> float:
    return struct.unpack_from('<d', data, 4)[0]


def make_bag(path, times, chunk_size=256, topic='/p', close=True, qos=(LATCHED,)):
    w = BagWriter(path, chunk_size=chunk_size)
    w.open()
    w.create_topic(topic, POINT, list(qos))
    w.create_topic('/q', POINT, [BEST_EFFORT])
    for i, t in enumerate(times):
        w.write(topic if i % 3 else '/q', cdr_point(i), log_time=t, publish_time=t - 1)
    if close:
        w.close()
    return w


def test_complete_folder_topics_order_and_filters(tmp_path):
    # written out of log time order across chunks: the reader returns log time order
    times = [100 + 10 * i for i in range(30)] + [105, 95]
    make_bag(tmp_path / 'b', times)
    r = BagReader(tmp_path / 'b')
    assert not r.truncated and r.warnings == []
    assert r.metadata_path.name == 'metadata.yaml'
    topics = {t.name: t for t in r.topics()}
    assert topics['/p'].offered_qos_profiles == [LATCHED]
    assert topics['/q'].offered_qos_profiles == [BEST_EFFORT]
    assert topics['/p'].type == POINT and topics['/p'].schema_encoding == 'ros2msg'
    assert (topics['/p'].message_count, topics['/q'].message_count) == (21, 11)
    assert (r.start_time, r.end_time, r.message_count) == (95, 390, 32)
    msgs = list(r.messages())
    assert [m.log_time for m in msgs] == sorted(times)
    assert all(m.publish_time == m.log_time - 1 for m in msgs)
    assert {m.topic for m in r.messages(topics=['/q'])} == {'/q'}
    assert min(m.log_time for m in r.messages(start_time=200)) == 200
    assert list(r.messages(topics=[])) == []
    assert r.bag_metadata.message_count == 32 and r.bag_metadata.version == 9
    r.close()


def test_bare_file_and_folder_without_metadata_yaml(tmp_path):
    make_bag(tmp_path / 'one.mcap', [1, 2, 3])
    with BagReader(tmp_path / 'one.mcap') as r:
        assert r.metadata_path is None and r.message_count == 3
        assert r.bag_metadata.message_count == 3            # from the rosbag2 metadata record
    make_bag(tmp_path / 'f', [1, 2, 3])
    (tmp_path / 'f' / 'metadata.yaml').unlink()
    with BagReader(tmp_path / 'f') as r:
        assert r.mcap_path.name == 'f_0.mcap' and r.message_count == 3


@pytest.mark.parametrize('keep', [0.97, 0.6, 0.3])
def test_truncated_file_reads_up_to_its_last_complete_chunk(tmp_path, keep):
    times = list(range(1000, 1200))
    make_bag(tmp_path / 'full.mcap', times)
    data = (tmp_path / 'full.mcap').read_bytes()
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(data[:int(len(data) * keep)])
    with BagReader(cut) as r:
        assert r.truncated
        assert any('truncated' in w for w in r.warnings)
        got = [m.log_time for m in r.messages()]
    assert 0 < len(got) <= len(times)
    if keep < 0.9:
        assert len(got) < len(times)
    assert got == times[:len(got)]                   # a prefix: nothing invented, nothing skipped
    assert len(got) > keep * len(times) * 0.7        # small chunks: little is lost


def test_unclosed_writer_file(tmp_path):
    w = make_bag(tmp_path / 'open.mcap', list(range(1, 101)), close=False)
    w.flush()
    with BagReader(tmp_path / 'open.mcap') as r:
        assert r.truncated and r.message_count == 100
        assert {t.name for t in r.topics()} == {'/p', '/q'}
        assert r.bag_metadata.message_count == 0    # only the record written at open exists
    w.close()
    with BagReader(tmp_path / 'open.mcap') as r:
        assert not r.truncated and r.message_count == 100


def test_errors_are_clear(tmp_path):
    with pytest.raises(BagError, match='does not exist'):
        BagReader(tmp_path / 'missing')
    (tmp_path / 'text.mcap').write_text('hello, not an mcap file\n')
    with pytest.raises(BagError, match='not an MCAP file'):
        BagReader(tmp_path / 'text.mcap')
    (tmp_path / 'empty.mcap').write_bytes(b'')
    with pytest.raises(BagError, match='not an MCAP file'):
        BagReader(tmp_path / 'empty.mcap')
    (tmp_path / 'header_cut.mcap').write_bytes(b'\x89MCAP0\r\n\x01\x20')
    with pytest.raises(BagError, match='cut short'):
        BagReader(tmp_path / 'header_cut.mcap')

    with open(tmp_path / 'plain.mcap', 'wb') as f:         # an MCAP file, but not ROS 2
        w = Writer(f)
        w.start(profile='', library='test')
        sid = w.register_schema('S', 'jsonschema', b'{}')
        cid = w.register_channel('/j', 'json', sid)
        w.add_message(cid, 1, b'{}', 1)
        w.finish()
    with pytest.raises(BagError, match="not a ROS 2 bag: MCAP profile ''"):
        BagReader(tmp_path / 'plain.mcap')

    with open(tmp_path / 'json.mcap', 'wb') as f:          # ros2 profile, non-CDR channel
        w = Writer(f)
        w.start(profile='ros2', library='test')
        cid = w.register_channel('/j', 'json', 0)
        w.add_message(cid, 1, b'{}', 1)
        w.finish()
    with pytest.raises(BagError, match="message encoding 'json'"):
        BagReader(tmp_path / 'json.mcap')

    (tmp_path / 'two').mkdir()
    for name in ('a.mcap', 'b.mcap'):
        make_bag(tmp_path / 'two' / name, [1])
    with pytest.raises(BagError, match='exactly one'):
        BagReader(tmp_path / 'two')
    make_bag(tmp_path / 'broken', [1])
    (tmp_path / 'broken' / 'metadata.yaml').write_text('rosbag2_bagfile_information: [')
    with pytest.raises(BagError, match='metadata'):
        BagReader(tmp_path / 'broken')


def test_reads_a_bag_written_by_rosbags(tmp_path):
    """An independent rosbag2 writer (rosbags, metadata version 9) read by our reader."""
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)
    from rosbags.rosbag2 import StoragePlugin, Writer as RosbagsWriter
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    Point = store.types['geometry_msgs/msg/Point']
    inf = QosTime(9223372036, 854775807)
    qos = Qos(QosHistory.UNKNOWN, 0, QosReliability.BEST_EFFORT, QosDurability.TRANSIENT_LOCAL,
              inf, inf, QosLiveliness.AUTOMATIC, inf, False)
    with RosbagsWriter(tmp_path / 'rb', version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection('/pt', 'geometry_msgs/msg/Point', typestore=store,
                                offered_qos_profiles=[qos])
        for i in range(5):
            w.write(conn, 1000 + i, store.serialize_cdr(Point(x=float(i), y=0.0, z=0.0),
                                                        'geometry_msgs/msg/Point'))
    with BagReader(tmp_path / 'rb') as r:
        (topic,) = r.topics()
        assert topic.name == '/pt' and topic.type == 'geometry_msgs/msg/Point'
        (q,) = topic.offered_qos_profiles
        assert (q.reliability, q.durability, q.deadline) == (
            'best_effort', 'transient_local', DURATION_INFINITE)
        assert [x_of(m.data) for m in r.messages()] == [0.0, 1.0, 2.0, 3.0, 4.0]


@pytest.mark.parametrize('options', [{'use_statistics': False},
                                     {'use_chunking': False, 'use_statistics': False}])
def test_files_without_statistics_or_chunks(tmp_path, options):
    """Valid MCAP variants rosbag2 can also produce (storage presets/config): still readable."""
    path = tmp_path / 'v.mcap'
    with open(path, 'wb') as f:
        w = Writer(f, **options)
        w.start(profile='ros2', library='test')
        sid = w.register_schema(POINT, 'ros2msg', b'float64 x\nfloat64 y\nfloat64 z\n')
        cid = w.register_channel('/p', 'cdr', sid, {'offered_qos_profiles': ''})
        for t in (30, 10, 20):
            w.add_message(cid, t, cdr_point(t), t)
        w.finish()
    with BagReader(path) as r:
        assert not r.truncated
        assert (r.start_time, r.end_time) == (10, 30)
        assert [x_of(m.data) for m in r.messages()] == [10.0, 20.0, 30.0]
        assert r.topics()[0].offered_qos_profiles == []


def flip_bytes_in_chunk(src, dst, which: int, n: int = 64):
    """Copies `src` to `dst` with `n` bytes inverted in the middle of chunk number `which`;
    returns that chunk's index record (from the intact original)."""
    from mcap.reader import make_reader
    with open(src, 'rb') as f:
        chunks = sorted(make_reader(f).get_summary().chunk_indexes,
                        key=lambda c: c.chunk_start_offset)
    chunk = chunks[which]
    data = bytearray(Path(src).read_bytes())
    middle = chunk.chunk_start_offset + chunk.chunk_length // 2
    for i in range(middle - n // 2, middle + n // 2):
        data[i] ^= 0xFF
    Path(dst).write_bytes(bytes(data))
    return chunk


@pytest.mark.parametrize('compression', ['none', 'zstd'])
@pytest.mark.parametrize('summary', [True, False])
def test_damaged_chunk_is_skipped_and_named(tmp_path, compression, summary):
    times = list(range(1_000, 1_000 + 10 * 600, 10))             # increasing: chunks in order
    w = BagWriter(tmp_path / 'ok.mcap', chunk_size=2048, compression=compression)
    w.open()
    w.create_topic('/p', POINT, [LATCHED])
    for i, t in enumerate(times):
        w.write('/p', cdr_point(i) + bytes(range(40)), log_time=t)
    w.close()
    chunk = flip_bytes_in_chunk(tmp_path / 'ok.mcap', tmp_path / 'bad.mcap', which=3)
    bad = tmp_path / 'bad.mcap'
    if not summary:                                   # and cut: read linearly, no index
        bad.write_bytes(bad.read_bytes()[:-2000])
    lost = [t for t in times if chunk.message_start_time <= t <= chunk.message_end_time]
    assert 10 < len(lost) < 100
    met = []
    with BagReader(bad) as r:
        assert r.truncated is not summary
        got = [m.log_time for m in r.messages(on_damaged=met.append)]
        got_again = [m.log_time for m in r.messages(on_damaged=met.append)]
        (damaged,) = r.damaged_chunks
    assert damaged.offset == chunk.chunk_start_offset
    assert (damaged.start_time, damaged.end_time) == (chunk.message_start_time,
                                                      chunk.message_end_time)
    assert f'offset {chunk.chunk_start_offset}' in str(damaged)
    assert met == ([damaged] if summary else [])      # once, not again on a second pass
    expected = [t for t in times if t not in lost]
    if summary:
        assert got == expected == got_again
    else:                                             # the cut end is lost too
        assert got == expected[:len(got)] and len(got) > len(expected) - 100
