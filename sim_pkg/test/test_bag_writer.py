"""Unit tests for sim_pkg.bag.writer (no rclpy): the file is checked record by record with the
plain `mcap` reader and decoded by two independent ROS 2 readers (rosbags, mcap-ros2-support),
which only use what the file itself holds (embedded definitions, channel metadata)."""
import shutil
import struct

import pytest
import yaml
from mcap.reader import make_reader
from mcap.records import Chunk, Message, Metadata
from mcap.stream_reader import StreamReader

from sim_pkg.bag.definitions import MessageDefinitionSource
from sim_pkg.bag.metadata import NS_MAX
from sim_pkg.bag.qos import DURATION_INFINITE, QosProfile, dump_qos_profiles
from sim_pkg.bag.writer import BagWriter, BagWriterError

POINT = 'geometry_msgs/msg/Point'
STRING = 'std_msgs/msg/String'
RELIABLE = QosProfile(history='unknown', depth=0, deadline=DURATION_INFINITE,
                      lifespan=DURATION_INFINITE, liveliness='automatic',
                      liveliness_lease_duration=DURATION_INFINITE)
LATCHED = QosProfile(history='unknown', depth=0, durability='transient_local')


def installed_type_hash(type_name: str) -> str:
    """The RIHS01 hash rosidl generated for a type (share/<pkg>/msg/<Type>.json)."""
    import json
    from pathlib import Path

    from ament_index_python.packages import get_package_share_directory
    pkg, ns, name = type_name.split('/')
    doc = json.loads((Path(get_package_share_directory(pkg)) / ns / f'{name}.json').read_text())
    return next(h['hash_string'] for h in doc['type_hashes'] if h['type_name'] == type_name)


HASH = installed_type_hash(POINT)


def cdr_point(x, y, z) -> bytes:          # CDR little endian header + 3 float64
    return b'\x00\x01\x00\x00' + struct.pack('<3d', x, y, z)


def cdr_string(s: str) -> bytes:
    raw = s.encode() + b'\x00'
    return b'\x00\x01\x00\x00' + struct.pack('<I', len(raw)) + raw


def write_sample(path, n=40, chunk_size=512, compression='none', close=True):
    w = BagWriter(path, chunk_size=chunk_size, compression=compression, ros_distro='jazzy')
    w.open()
    w.create_topic('/points', POINT, [RELIABLE], HASH)
    w.create_topic('/text', STRING, [LATCHED, RELIABLE], installed_type_hash(STRING))
    w.create_topic('/text', STRING, [])                 # again: no-op, as in rosbag2
    for i in range(n):
        w.write('/points', cdr_point(i, 2.0 * i, -i), log_time=1_000_000 + 10 * i,
                publish_time=999_000 + 10 * i)
    w.write('/text', cdr_string('hello'), log_time=1_000_005, publish_time=1_000_001)
    if close:
        w.close()
    return w


def test_bag_folder_layout_and_records(tmp_path):
    bag = tmp_path / 'run1'
    write_sample(bag)
    assert sorted(p.name for p in bag.iterdir()) == ['metadata.yaml', 'run1_0.mcap']
    with open(bag / 'run1_0.mcap', 'rb') as f:
        reader = make_reader(f)
        header = reader.get_header()
        assert header.profile == 'ros2'
        summary = reader.get_summary()
        schemas = {s.name: s for s in summary.schemas.values()}
        assert set(schemas) == {POINT, STRING}
        definitions = MessageDefinitionSource()
        for name, schema in schemas.items():
            assert schema.encoding == 'ros2msg'
            assert schema.data.decode() == definitions.get(name).data
        channels = {c.topic: c for c in summary.channels.values()}
        assert set(channels) == {'/points', '/text'}
        assert all(c.message_encoding == 'cdr' for c in channels.values())
        assert channels['/points'].metadata == {
            'offered_qos_profiles': dump_qos_profiles([RELIABLE]), 'topic_type_hash': HASH}
        assert channels['/text'].metadata['topic_type_hash'].startswith('RIHS01_')
        assert channels['/text'].metadata['offered_qos_profiles'].count('- history') == 2
        assert summary.statistics.message_count == 41
        assert len(summary.chunk_indexes) > 3            # small chunks were cut
        assert all(ci.compression == '' for ci in summary.chunk_indexes)   # rosbag2 default

        msgs = list(reader.iter_messages())
        assert [m.log_time for _, _, m in msgs] == sorted(m.log_time for _, _, m in msgs)
        points = [m for _, c, m in msgs if c.topic == '/points']
        assert [(m.log_time, m.publish_time, m.sequence) for m in points[:2]] == [
            (1_000_000, 999_000, 0), (1_000_010, 999_010, 0)]

        records = list(reader.iter_metadata())
    # written at open (empty) and at close (final); only the key rosbag2 Jazzy writes
    assert [r.name for r in records] == ['rosbag2', 'rosbag2']
    assert all(list(r.metadata) == ['serialized_metadata'] for r in records)
    first = yaml.safe_load(records[0].metadata['serialized_metadata'])
    last = yaml.safe_load(records[1].metadata['serialized_metadata'])
    assert first['message_count'] == 0 and first['topics_with_message_count'] == []
    assert first['starting_time']['nanoseconds_since_epoch'] == NS_MAX
    assert first['relative_file_paths'] == ['run1_0.mcap'] and first['version'] == 9
    assert last['message_count'] == 41 and last['ros_distro'] == 'jazzy'
    assert last['starting_time']['nanoseconds_since_epoch'] == 1_000_000
    assert last['duration']['nanoseconds'] == 390
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in last['topics_with_message_count']}
    assert counts == {'/points': 40, '/text': 1}
    assert last['files'] == [{'path': 'run1_0.mcap',
                              'starting_time': {'nanoseconds_since_epoch': 1_000_000},
                              'duration': {'nanoseconds': 390}, 'message_count': 41}]
    meta_yaml = (bag / 'metadata.yaml').read_text()
    assert yaml.safe_load(meta_yaml) == {'rosbag2_bagfile_information': last}
    qos = last['topics_with_message_count'][1]['topic_metadata']['offered_qos_profiles']
    assert qos[0]['durability'] == 'transient_local' and qos[0]['history'] == 'unknown'


def test_single_mcap_file_has_no_folder(tmp_path):
    write_sample(tmp_path / 'one.mcap')
    assert [p.name for p in tmp_path.iterdir()] == ['one.mcap']


@pytest.mark.parametrize('compression', ['none', 'zstd'])
def test_rosbags_reads_folder_and_bare_file(tmp_path, compression):
    from rosbags.highlevel import AnyReader
    bag = tmp_path / 'rb'
    write_sample(bag, compression=compression)
    for path in (bag, bag / 'rb_0.mcap'):
        with AnyReader([path]) as reader:
            conns = {c.topic: c for c in reader.connections}
            assert conns['/points'].msgtype == POINT and conns['/points'].msgcount == 40
            qos = conns['/text'].ext.offered_qos_profiles
            assert [q.durability.name for q in qos] == ['TRANSIENT_LOCAL', 'VOLATILE']
            got = [(c.topic, t, reader.deserialize(raw, c.msgtype))
                   for c, t, raw in reader.messages()]
        points = [(t, m.x, m.y, m.z) for topic, t, m in got if topic == '/points']
        assert points == [(1_000_000 + 10 * i, float(i), 2.0 * i, float(-i)) for i in range(40)]
        assert [m.data for topic, _, m in got if topic == '/text'] == ['hello']


def test_rosbags_checks_the_type_hash_against_the_embedded_definition(tmp_path):
    """rosbags recomputes RIHS01 from the definition we embed and compares it with the
    metadata.yaml hash: the correct hash passes above, a wrong one is caught here."""
    from rosbags.highlevel import AnyReader, AnyReaderError
    bag = tmp_path / 'bad'
    w = BagWriter(bag)
    w.open()
    w.create_topic('/points', POINT, [RELIABLE], 'RIHS01_' + '0' * 64)
    w.write('/points', cdr_point(1, 2, 3), 10)
    w.close()
    with pytest.raises(AnyReaderError, match='hash mismatch'):
        with AnyReader([bag]):
            pass


def test_mcap_ros2_decoder_reads_every_message(tmp_path):
    from mcap_ros2.decoder import DecoderFactory
    write_sample(tmp_path / 'd.mcap')
    with open(tmp_path / 'd.mcap', 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        got = [(c.topic, m) for _, c, _, m in reader.iter_decoded_messages()]
    assert [(m.x, m.y, m.z) for t, m in got if t == '/points'] == [
        (float(i), 2.0 * i, float(-i)) for i in range(40)]
    assert [m.data for t, m in got if t == '/text'] == ['hello']


def test_unclosed_file_is_readable_up_to_its_last_chunk(tmp_path):
    """What a SIGKILL leaves: the file as it is on disk, without summary and footer."""
    w = write_sample(tmp_path / 'k.mcap', n=200, chunk_size=1024, close=False)
    copy = tmp_path / 'copy.mcap'
    shutil.copy(w.mcap_path, copy)
    stream_msgs, chunks, error = [], 0, None
    with open(copy, 'rb') as f:
        try:
            for record in StreamReader(f, emit_chunks=True).records:
                if isinstance(record, Chunk):
                    chunks += 1
        except Exception as exc:  # noqa: BLE001 - the end of a cut file
            error = exc
    assert chunks >= 10 and error is not None        # complete chunks, then the cut
    with open(copy, 'rb') as f:
        try:
            for record in StreamReader(f).records:
                if isinstance(record, Message):
                    stream_msgs.append(record.log_time)
        except Exception:  # noqa: BLE001
            pass
    assert 150 < len(stream_msgs) < 201
    assert stream_msgs == [1_000_000 + 10 * i for i in range(len(stream_msgs))]
    records = []
    with open(copy, 'rb') as f:                        # the open-time metadata record is there
        try:
            for record in StreamReader(f).records:
                if isinstance(record, Metadata):
                    records.append(record)
        except Exception:  # noqa: BLE001
            pass
    assert records and records[0].name == 'rosbag2'
    # flush() writes the chunk in progress: then every message so far is on disk
    w.flush()
    shutil.copy(w.mcap_path, copy)
    n = 0
    with open(copy, 'rb') as f:
        try:
            for record in StreamReader(f).records:
                n += isinstance(record, Message)
        except Exception:  # noqa: BLE001
            pass
    assert n == 201
    w.close()


def test_writer_errors(tmp_path):
    (tmp_path / 'exists').mkdir()
    with pytest.raises(BagWriterError, match='already exists'):
        BagWriter(tmp_path / 'exists').open()
    with pytest.raises(BagWriterError, match='compression'):
        BagWriter(tmp_path / 'x', compression='gzip')
    w = BagWriter(tmp_path / 'y.mcap')
    with pytest.raises(BagWriterError, match='not open'):
        w.write('/a', b'', 1)
    w.open()
    with pytest.raises(BagWriterError, match='create_topic'):
        w.write('/a', b'', 1)
    w.close()


def test_unknown_type_gets_an_empty_unknown_schema(tmp_path):
    w = BagWriter(tmp_path / 'u.mcap')
    w.open()
    w.create_topic('/u', 'nopkg/msg/Nothing', [])
    w.write('/u', b'\x00\x01\x00\x00', 5)
    w.close()
    with open(tmp_path / 'u.mcap', 'rb') as f:
        (schema,) = make_reader(f).get_summary().schemas.values()
    assert (schema.name, schema.encoding, schema.data) == ('nopkg/msg/Nothing', 'unknown', b'')
