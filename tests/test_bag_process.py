"""bag_record and bag_play as real processes over DDS, with the simulator as traffic; recorded
bags are decoded by independent readers (rosbags, mcap-ros2-support) and compared with what
this test received live."""
from __future__ import annotations

import signal
from pathlib import Path
import time

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

SIM_PARAMS = {'world': 'paper_obstacles', 'clock_mode': 'real_time', 'obstacles_rate': 5.0,
              'r_det': 6.0}


@pytest.fixture
def bag_procs(procs):
    """bag_record / bag_play of sim_pkg, started as `ros2 run sim_pkg <exe> ARGS` would."""
    return lambda exe, args=(), **kwargs: procs('sim_pkg', exe, args=args, **kwargs)


def wait_for_output(node, proc, text: str, timeout: float) -> bool:
    from ros_processes import spin_until
    return spin_until(node, lambda: text in proc.output() or proc.proc.poll() is not None,
                      timeout) and text in proc.output()


def recorder_status(node, ns: str = '') -> list:
    """bag_record's latched ~/recording statuses as they arrive (the last is the current one)."""
    from diagnostic_msgs.msg import DiagnosticStatus
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    got = []
    node.create_subscription(DiagnosticStatus, f'{ns}/bag_record/recording', got.append,
                             QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                        durability=DurabilityPolicy.TRANSIENT_LOCAL))
    return got


def recording(statuses: list, *topics: str) -> bool:
    """The recorder is up and subscribes to each of `topics` (absolute names)."""
    from sim_pkg.bag.ros import recording_counts
    return bool(statuses) and all(t in recording_counts(statuses[-1]) for t in topics)


def stamp_ns(header) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def position(msg):
    p = msg.pose.pose.position
    return (p.x, p.y, p.z)


@pytest.fixture(scope='module')
def recorded_run(module_ros_node, module_procs, tmp_path_factory):
    """A real-time simulator run recorded by bag_record, which was started first (the
    simulator's topics are found by its periodic rescan), stopped with SIGINT: (bag folder,
    odometry received live {stamp: position}, the latched maps received live, /odom's type
    hash, the recorder's exit code, seconds it took to stop, its output)."""
    from nav_msgs.msg import Odometry
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from ros_processes import spin_until
    from sensor_msgs.msg import PointCloud2
    node = module_ros_node
    bag = tmp_path_factory.mktemp('recorded') / 'run'
    rec = module_procs('sim_pkg', 'bag_record', args=[bag])
    status = recorder_status(node)
    assert spin_until(node, lambda: recording(status), 20.0), rec.output()
    sim = module_procs('sim_pkg', 'quadrotor_sim', params=SIM_PARAMS)
    live, maps = {}, []
    subs = [node.create_subscription(Odometry, 'odom', lambda m: live.setdefault(
        stamp_ns(m.header), position(m)), 50),
            node.create_subscription(PointCloud2, 'map_cloud', maps.append, QoSProfile(
                depth=1, reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.TRANSIENT_LOCAL))]
    assert spin_until(node, lambda: recording(status, '/odom'), 30.0), \
        rec.output() + sim.output()
    n0 = len(live)
    assert spin_until(node, lambda: len(live) >= n0 + 40 and maps, 30.0), sim.output()
    odom_hash = str(node.get_publishers_info_by_topic('/odom')[0].topic_type_hash)
    code, seconds = rec.stop()
    sim.stop()
    for sub in subs:
        node.destroy_subscription(sub)
    return bag, live, maps, odom_hash, code, seconds, rec.output()


def rosbags_decoded(path: Path) -> tuple[dict, dict]:
    """({topic: [(log time, message)]}, {topic: offered QoS profiles}) read by rosbags."""
    from rosbags.highlevel import AnyReader
    with AnyReader([path]) as reader:
        decoded = {}
        for conn, t, raw in reader.messages():
            decoded.setdefault(conn.topic, []).append((t, reader.deserialize(raw, conn.msgtype)))
        return decoded, {c.topic: c.ext.offered_qos_profiles for c in reader.connections}


def mcap_decoded(path: Path):
    """({topic: [(mcap Message, decoded message)]}, summary, header) read by mcap-ros2-support
    from the schemas embedded in the file alone."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    with open(path, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        by_topic = {}
        for _, channel, message, msg in reader.iter_decoded_messages():
            by_topic.setdefault(channel.topic, []).append((message, msg))
        return by_topic, reader.get_summary(), reader.get_header()


def test_sigint_stops_the_recorder_within_5_s_with_metadata_and_one_mcap(recorded_run):
    bag, *_rest, code, seconds, output = recorded_run
    assert code == 0 and seconds < 5.0, output
    assert 'recording stopped' in output
    assert sorted(p.name for p in bag.iterdir()) == ['metadata.yaml', 'run_0.mcap']


@pytest.mark.parametrize('bare', [False, True], ids=['folder', 'bare_mcap'])
def test_rosbags_decodes_every_message_bit_identical_to_the_live_ones(recorded_run, bare):
    bag, live = recorded_run[:2]
    decoded, _qos = rosbags_decoded(bag / 'run_0.mcap' if bare else bag)
    assert {'/odom', '/map_cloud', '/obstacles', '/sim_status', '/rosout'} <= set(decoded)
    assert '/bag_record/recording' not in decoded          # its own status is not recorded
    assert len(decoded['/obstacles']) >= 3
    odom = {stamp_ns(m.header): position(m) for _, m in decoded['/odom']}
    common = set(odom) & set(live)
    assert len(common) >= 30
    assert all(odom[s] == live[s] for s in common)          # bit-identical values


def test_the_latched_map_is_recorded_once_with_the_offered_qos(recorded_run):
    bag, _live, maps = recorded_run[:3]
    decoded, qos = rosbags_decoded(bag)
    (_, bag_map), = decoded['/map_cloud']
    assert (bag_map.width, bytes(bag_map.data)) == (maps[0].width, bytes(maps[0].data))
    assert qos['/map_cloud'][0].durability.name == 'TRANSIENT_LOCAL'
    assert qos['/odom'][0].reliability.name == 'RELIABLE'


def test_mcap_ros2_decodes_from_the_embedded_schemas_alone(recorded_run):
    bag, _live, _maps, odom_hash = recorded_run[:4]
    by_topic, summary, header = mcap_decoded(bag / 'run_0.mcap')
    assert header.profile == 'ros2'
    assert all(message.log_time >= message.publish_time > 0      # receive after send
               for messages in by_topic.values() for message, _ in messages)
    decoded, _qos = rosbags_decoded(bag)
    assert {stamp_ns(m.header): position(m) for _, m in by_topic['/odom']} == \
        {stamp_ns(m.header): position(m) for _, m in decoded['/odom']}
    channels = {c.topic: c for c in summary.channels.values()}
    assert channels['/odom'].metadata['topic_type_hash'] == odom_hash


def test_metadata_yaml_counts_what_the_mcap_holds(recorded_run):
    import yaml
    bag = recorded_run[0]
    _by_topic, summary, _header = mcap_decoded(bag / 'run_0.mcap')
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9 and meta['storage_identifier'] == 'mcap'
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in meta['topics_with_message_count']}
    ids = {c.topic: i for i, c in summary.channels.items()}
    assert counts == {t: summary.statistics.channel_message_counts.get(i, 0)
                      for t, i in ids.items()}
    assert meta['message_count'] == summary.statistics.message_count
    assert meta['files'][0]['path'] == 'run_0.mcap'


def test_sigkill_leaves_a_bag_readable_up_to_its_last_chunk(ros_node, procs, bag_procs, tmp_path):
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader
    from mcap_ros2.decoder import DecoderFactory
    from nav_msgs.msg import Odometry
    from ros_processes import spin_until

    from sim_pkg.bag.reader import BagReader

    out = tmp_path / 'killed.mcap'
    sim = procs('sim_pkg', 'quadrotor_sim', params=SIM_PARAMS)
    live = {}
    ros_node.create_subscription(Odometry, 'odom',
                                 lambda m: live.setdefault(stamp_ns(m.header), position(m)), 50)
    assert spin_until(ros_node, lambda: live, 30.0), sim.output()
    rec = bag_procs('bag_record', [out, 'odom', 'sim_status'],
                    params={'chunk_size': 4096, 'flush_period': 0.25})
    status = recorder_status(ros_node)
    assert spin_until(ros_node, lambda: recording(status, '/odom', '/sim_status'), 20.0), \
        rec.output()
    n0 = len(live)
    assert spin_until(ros_node, lambda: len(live) >= n0 + 40, 20.0)
    rec.stop(sig=signal.SIGKILL)
    assert rec.proc.returncode == -signal.SIGKILL

    # a streaming reader gets every complete chunk, then hits the cut
    schemas, channels, odom = {}, {}, []
    factory = DecoderFactory()
    with open(out, 'rb') as f:
        try:
            for record in StreamReader(f).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message) and channels[record.channel_id].topic == '/odom':
                    ch = channels[record.channel_id]
                    decode = factory.decoder_for(ch.message_encoding, schemas[ch.schema_id])
                    odom.append(decode(record.data))
        except Exception:  # noqa: BLE001 - the truncated end
            pass
    assert len(odom) >= 25       # ~2 s at 20 Hz, chunks written every 0.25 s
    common = [m for m in odom if stamp_ns(m.header) in live]
    assert len(common) >= 20
    assert all(position(m) == live[stamp_ns(m.header)] for m in common)
    with BagReader(out) as reader:
        assert reader.truncated
        assert sum(1 for m in reader.messages(topics=['/odom'])) == len(odom)

    # ... and plays, with a warning (looping, so that DDS discovery time cannot matter)
    replayed = []
    ros_node.create_subscription(Odometry, '/replay/odom',
                                 lambda m: replayed.append(position(m)), 100)
    play = bag_procs('bag_play', [out, '--topics', '/odom', '--rate', '4.0', '--loop'],
                     ros_args=['-r', '/odom:=/replay/odom'])
    expected = [position(m) for m in odom]
    assert spin_until(ros_node, lambda: contains_run(replayed, expected), 40.0), play.output()
    code, _ = play.stop()
    assert code == 0, play.output()
    assert 'truncated' in play.output() and 'Traceback' not in play.output()


def contains_run(seq: list, run: list) -> bool:
    """`run` appears in `seq` as a contiguous block."""
    n = len(run)
    return any(seq[i:i + n] == run for i in range(len(seq) - n + 1))


def write_play_bag(path: Path) -> dict:
    """A synthetic bag: /t/odom 20 x 50 ms (reliable), /t/latched once at 0.3 s (transient local),
    /t/be 20 x 50 ms (best effort), /t/skip (not played)."""
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    from sim_pkg.bag.qos import DURATION_INFINITE, QosProfile
    from sim_pkg.bag.writer import BagWriter
    inf = DURATION_INFINITE
    reliable = QosProfile(history='unknown', depth=0, deadline=inf, lifespan=inf,
                          liveliness='automatic', liveliness_lease_duration=inf)
    latched = QosProfile(history='unknown', depth=0, durability='transient_local', deadline=inf,
                         lifespan=inf, liveliness='automatic', liveliness_lease_duration=inf)
    best_effort = QosProfile(history='unknown', depth=0, reliability='best_effort')
    t0 = 1_700_000_000_000_000_000
    odom = []
    w = BagWriter(path)
    w.open()
    w.create_topic('/t/odom', 'nav_msgs/msg/Odometry', [reliable])
    w.create_topic('/t/latched', 'std_msgs/msg/String', [latched])
    w.create_topic('/t/be', 'std_msgs/msg/String', [best_effort])
    w.create_topic('/t/skip', 'std_msgs/msg/String', [reliable])
    for i in range(20):
        if i == 6:
            w.write('/t/latched', serialize_message(String(data='the map')), t0 + 300_000_000)
        m = Odometry()
        m.pose.pose.position.x = float(i)
        data = serialize_message(m)
        odom.append(data)
        w.write('/t/odom', data, t0 + 50_000_000 * i + 1, t0 + 50_000_000 * i)
        w.write('/t/be', serialize_message(String(data=f'be{i}')), t0 + 50_000_000 * i + 2)
        w.write('/t/skip', serialize_message(String(data='no')), t0 + 50_000_000 * i + 3)
    w.close()
    return {'t0': t0, 'odom': odom}


def test_play_timing_qos_clock_and_filters(ros_node, bag_procs, tmp_path):
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy, qos_profile_sensor_data
    from rosgraph_msgs.msg import Clock
    from ros_processes import spin_until
    from std_msgs.msg import String
    from nav_msgs.msg import Odometry

    bag = tmp_path / 'synthetic'
    ref = write_play_bag(bag)
    got, be, clock, skipped = [], [], [], []
    ros_node.create_subscription(Odometry, '/t/odom',
                                 lambda raw: got.append((time.monotonic(), raw)), 100, raw=True)
    ros_node.create_subscription(String, '/t/be', be.append, qos_profile_sensor_data)
    ros_node.create_subscription(String, '/t/skip', skipped.append, 10)
    ros_node.create_subscription(Clock, '/clock', clock.append, qos_profile_sensor_data)
    # looping: whatever DDS discovery takes, a complete pass arrives eventually
    play = bag_procs('bag_play', [bag, '--topics', '/t/odom', '/t/latched', '/t/be', '--rate',
                                  '2.0', '--start-offset', '0.2', '--clock', '50', '--loop'])
    # the offset skips the odometry logged at 0 .. 150 ms: a pass is the last 16 of 20
    expected = ref['odom'][4:]
    assert spin_until(ros_node, lambda: contains_run([r for _, r in got], expected), 40.0), (
        len(got), play.output())
    raws = [r for _, r in got]
    assert not set(ref['odom'][:4]) & set(raws)              # never before the offset
    i = next(i for i in range(len(raws)) if raws[i:i + 16] == expected)
    one_pass = got[i:i + 16]                                  # the recorded bytes, in order
    gaps = sorted(b[0] - a[0] for a, b in zip(one_pass, one_pass[1:]))
    assert 0.015 < gaps[len(gaps) // 2] < 0.040               # 50 ms at rate 2 = 25 ms
    span = one_pass[-1][0] - one_pass[0][0]
    assert 0.25 < span < 0.6                                  # 15 x 25 ms = 0.375 s
    assert spin_until(ros_node, lambda: len(be) >= 10 and len(clock) >= 10, 10.0)
    assert not skipped

    infos = {t: ros_node.get_publishers_info_by_topic(t) for t in ('/t/latched', '/t/be',
                                                                    '/t/skip')}
    assert infos['/t/latched'][0].qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert infos['/t/be'][0].qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
    assert infos['/t/skip'] == []
    stamps = [c.clock.sec * 1_000_000_000 + c.clock.nanosec for c in clock]
    assert all(ref['t0'] + 200_000_000 <= s <= ref['t0'] + 1_000_000_000 for s in stamps)
    code, seconds = play.stop()
    assert code == 0 and seconds < 5.0, play.output()


def test_play_keeps_transient_local_topics_latched(ros_node, bag_procs, tmp_path):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from ros_processes import spin_until
    from std_msgs.msg import String

    bag = tmp_path / 'synthetic'
    write_play_bag(bag)
    play = bag_procs('bag_play', [bag, '--keep-alive', '--rate', '4.0'])
    assert wait_for_output(ros_node, play, 'played 61 messages', 20.0), play.output()
    # subscribed only after the single publication: transient local delivers it
    late = []
    ros_node.create_subscription(String, '/t/latched', late.append, QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL))
    assert spin_until(ros_node, lambda: late, 20.0), play.output()
    assert [m.data for m in late] == ['the map']
    code, _ = play.stop()
    assert code == 0, play.output()


def test_clear_errors_without_traceback(bag_procs, tmp_path):
    from mcap.writer import Writer

    (tmp_path / 'notes.mcap').write_text('not a bag\n')
    with open(tmp_path / 'json.mcap', 'wb') as f:
        w = Writer(f)
        w.start(profile='', library='test')
        w.add_message(w.register_channel('/j', 'json', 0), 1, b'{}', 1)
        w.finish()
    (tmp_path / 'exists').mkdir()
    cases = [   # bags that cannot be read: [ERROR]; cannot start (bad input): [FATAL]
        ('bag_play', [tmp_path / 'missing'], {}, 'ERROR', 'does not exist'),
        ('bag_play', [tmp_path / 'notes.mcap'], {}, 'ERROR', 'not an MCAP file'),
        ('bag_play', [tmp_path / 'json.mcap'], {}, 'ERROR', 'not a ROS 2 bag'),
        ('bag_play', [], {}, '[FATAL]', 'no bag given'),
        ('bag_play', [tmp_path / 'missing', '--rate', '0'], {}, '[FATAL]',
         'rate must be > 0.0, got 0.0'),
        ('bag_play', [tmp_path / 'missing'], {'start_offset': -1.0}, '[FATAL]',
         'start_offset out of range'),
        ('bag_record', [tmp_path / 'exists'], {}, '[FATAL]', 'already exists'),
        ('bag_record', [tmp_path / 'new1'], {'chunk_size': 0}, '[FATAL]',
         'chunk_size must be > 0, got 0'),
        ('bag_record', [tmp_path / 'new2'], {'compression': 'gzip'}, '[FATAL]',
         'compression must be one of none, zstd, lz4'),
    ]
    procs = [(bag_procs(exe, args, params=params), level, text)
             for exe, args, params, level, text in cases]
    for p, level, text in procs:
        code = p.wait(90.0)        # nine processes start at once: a loaded 2-core machine
        out = p.output()
        assert code == 1, out
        assert text in out and level in out, out
        assert 'Traceback' not in out, out
        assert len([line for line in out.splitlines() if line.strip()]) == 1, out
    assert not (tmp_path / 'new1').exists() and not (tmp_path / 'new2').exists()


def test_late_topics_relative_names_and_best_effort(ros_node, bag_procs, tmp_path):
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from ros_processes import spin_until
    from std_msgs.msg import String

    from sim_pkg.bag.reader import BagReader

    out = tmp_path / 'ns_bag'
    rec = bag_procs('bag_record', [out, 'chatter', '/abs'], ros_args=['-r', '__ns:=/ns1'])
    status = recorder_status(ros_node, '/ns1')
    assert spin_until(ros_node, lambda: recording(status), 20.0), rec.output()
    assert 'recording /abs, /ns1/chatter' in rec.output()
    spin_until(ros_node, lambda: False, 1.0)          # the recorder is up before the publishers
    be_pub = ros_node.create_publisher(String, '/ns1/chatter', QoSProfile(
        depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
    rel_pub = ros_node.create_publisher(String, '/abs', 10)

    def publish(i):
        be_pub.publish(String(data=f'be{i}'))
        rel_pub.publish(String(data=f'rel{i}'))

    i = 0
    deadline = time.monotonic() + 30.0
    while not recording(status, '/ns1/chatter', '/abs'):
        assert time.monotonic() < deadline, rec.output()
        publish(i)
        i += 1
        spin_until(ros_node, lambda: False, 0.05)
    spin_until(ros_node, lambda: False, 0.5)          # let the subscriptions match
    first = i
    for _ in range(30):
        publish(i)
        i += 1
        spin_until(ros_node, lambda: False, 0.02)
    spin_until(ros_node, lambda: False, 0.5)
    code, _ = rec.stop(sig=signal.SIGTERM)          # SIGTERM closes the bag like SIGINT
    assert code == 0, rec.output()
    assert (out / 'metadata.yaml').is_file()
    with BagReader(out) as reader:
        assert not reader.truncated
        topics = {t.name: t for t in reader.topics()}
        assert set(topics) == {'/ns1/chatter', '/abs'}
        assert topics['/ns1/chatter'].offered_qos_profiles[0].reliability == 'best_effort'
        assert topics['/abs'].offered_qos_profiles[0].reliability == 'reliable'
        from rclpy.serialization import deserialize_message
        data = {t: [deserialize_message(m.data, String).data for m in reader.messages([t])]
                for t in topics}
    assert [f'rel{k}' for k in range(first, i)] == [d for d in data['/abs']
                                                   if int(d[3:]) >= first]
    # best effort over loopback: nearly all
    assert sum(1 for d in data['/ns1/chatter'] if int(d[2:]) >= first) >= 25


LOCKSTEP_SIM = {'world': 'empty', 'clock_mode': 'lockstep', 'obstacles_rate': 0.0,
                'lockstep_timeout': 1.0}
STEP_NS = 50_000_000     # the simulator's dt


def fly_lockstep(ros_node, procs, out: Path, steps: int) -> tuple[str, int]:
    """One lockstep flight recorded from step 0: the recorder first, the simulator waiting for
    its first command, hover commands stamped with the odometry they answer; the first command
    only once the recorder receives /clock, odom and sim_status and has rotor_thrusts.
    Returns (recorder output, last commanded step)."""
    from diagnostic_msgs.msg import DiagnosticStatus
    from msgs_pkg.msg import RotorThrust
    from nav_msgs.msg import Odometry
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from ros_processes import spin_until

    from sim_pkg.bag.ros import recorder_ready
    from core_pkg.model.quadrotor_model import QuadrotorParams
    hover = QuadrotorParams().hover_thrust
    cmd_pub = ros_node.create_publisher(RotorThrust, 'rotor_thrusts', 10)
    statuses = []
    status_sub = ros_node.create_subscription(
        DiagnosticStatus, '/bag_record/recording', statuses.append,
        QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.TRANSIENT_LOCAL))
    answered: set[int] = set()
    armed = [False]

    def answer(msg: Odometry) -> None:
        stamp = stamp_ns(msg.header)
        if armed[0] and stamp not in answered and len(answered) < steps:
            answered.add(stamp)
            cmd = RotorThrust(thrust=[hover] * 4)
            cmd.header.stamp = msg.header.stamp
            cmd.header.frame_id = 'base_link'
            cmd_pub.publish(cmd)
    odom_sub = ros_node.create_subscription(Odometry, 'odom', answer, 1000)

    rec = procs('sim_pkg', 'bag_record', args=[out, 'odom', 'sim_status', 'rotor_thrusts',
                                               '/clock'], params={'use_sim_time': True})
    sim = procs('sim_pkg', 'quadrotor_sim', params=LOCKSTEP_SIM)

    def ready() -> bool:          # what the demo waits for before unpausing the simulator
        return recorder_ready(statuses[-1] if statuses else None,
                              receiving=('/clock', '/odom', '/sim_status'),
                              subscribed=('/rotor_thrusts',))
    assert spin_until(ros_node, ready, 60.0), rec.output() + sim.output()
    assert 'subscribed to topic' in rec.output()
    # the simulator's (best-effort) command subscription is matched too
    assert spin_until(ros_node, lambda: cmd_pub.get_subscription_count() >= 2, 30.0)
    armed[0] = True
    first = RotorThrust(thrust=[hover] * 4)       # answers step 0 (stamp 0)
    answered.add(0)
    cmd_pub.publish(first)
    # best effort may lose this one command: send it again while the simulator is still at
    # step 0 (it re-announces step 0 every lockstep_timeout until it gets a command)
    while not spin_until(ros_node, lambda: len(answered) > 1, 5.0):
        assert sim.proc.poll() is None, sim.output()
        cmd_pub.publish(first)
    assert spin_until(ros_node, lambda: len(answered) >= steps, 120.0), sim.output()
    armed[0] = False                              # the command node stops
    spin_until(ros_node, lambda: False, 0.3)
    code, _ = rec.stop()
    assert code == 0, rec.output()
    sim.stop()
    for entity in (odom_sub, status_sub):
        ros_node.destroy_subscription(entity)
    ros_node.destroy_publisher(cmd_pub)
    return rec.output(), max(answered) // STEP_NS


@pytest.fixture(scope='module')
def loaded_flights(module_ros_node, module_procs, tmp_path_factory):
    """Three lockstep flights of 200 steps recorded beside a CPU hog: per flight (what
    BagReader reads: {topic: set of stamps [ns]}, the bag's custom data, its start time, the
    recorder's output, the last commanded step)."""
    import subprocess
    import sys

    from rclpy.serialization import deserialize_message

    from sim_pkg.bag.reader import BagReader
    from sim_pkg.bag.ros import import_message_type
    hog = subprocess.Popen([sys.executable, '-c', 'while 1: pass'])
    try:
        runs = []
        for run in range(3):
            out = tmp_path_factory.mktemp('loaded') / f'flight{run}'
            runs.append((out, *fly_lockstep(module_ros_node, module_procs, out, steps=200)))
    finally:
        hog.kill()
        hog.wait()
    flights = []
    for out, log, last_cmd in runs:
        with BagReader(out) as reader:
            types = {t.name: t.type for t in reader.topics()}
            stamps = {t: set() for t in types}
            for m in reader.messages():
                msg = deserialize_message(m.data, import_message_type(types[m.topic]))
                stamp = msg.clock if m.topic == '/clock' else msg.header.stamp
                stamps[m.topic].add(stamp.sec * 1_000_000_000 + stamp.nanosec)
            flights.append((stamps, reader.bag_metadata.custom_data, reader.start_time, log,
                            last_cmd))
    return flights


def test_loaded_lockstep_recordings_start_at_sim_time_0(loaded_flights):
    """Issue item 15: with use_sim_time the log time starts at sim time 0 (was 1.75 s / 0.45 s,
    the first non-zero /clock)."""
    assert [f[2] for f in loaded_flights] == [0, 0, 0]


def test_loaded_lockstep_recordings_miss_no_step_of_any_topic(loaded_flights):
    """Issue item 16: every step of every per-step topic is in the bag, a CPU hog beside."""
    for stamps, _custom, _start, log, _last in loaded_flights:
        assert 'gaps in the recording' not in log, log
        assert set(stamps) == {'/clock', '/odom', '/sim_status', '/rotor_thrusts'}
        for topic, got in stamps.items():
            assert all(s % STEP_NS == 0 for s in got), topic
            last = max(got) // STEP_NS
            missing = sorted(set(range(last + 1)) - {s // STEP_NS for s in got})
            assert missing == [], (topic, missing[:20], log)
            assert last >= (199 if topic == '/rotor_thrusts' else 200), (topic, last)


def test_loaded_lockstep_recordings_count_what_they_received(loaded_flights):
    """The recorder's own bookkeeping in the bag: no missing step, at least one message per
    step received; the test's 200 commands all answered."""
    for stamps, custom, _start, _log, last_cmd in loaded_flights:
        for topic, got in stamps.items():
            assert custom[f'bag_record.missing_steps.{topic}'] == '0'
            assert int(custom[f'bag_record.received.{topic}']) >= max(got) // STEP_NS + 1
        assert last_cmd == 199


def test_sigint_right_after_a_burst_keeps_every_message(ros_node, bag_procs, tmp_path):
    """Issue item 16: what has arrived when SIGINT comes is drained into the bag, and a burst
    the recorder cannot take at once waits in its deep queue (the old recorder, depth 10 and no
    drain, lost the tail)."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from ros_processes import spin_until
    from std_msgs.msg import Header

    from sim_pkg.bag.reader import BagReader
    out = tmp_path / 'burst'
    pub = ros_node.create_publisher(Header, '/burst', QoSProfile(
        depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    rec = bag_procs('bag_record', [out, '/burst'], params={'step_period': 0.05})
    assert spin_until(ros_node, lambda: pub.get_subscription_count() >= 1, 30.0), rec.output()
    n = 900
    for k in range(n):
        msg = Header(frame_id='burst')
        msg.stamp.sec, msg.stamp.nanosec = k // 20, (k % 20) * STEP_NS
        pub.publish(msg)
    assert pub.wait_for_all_acked(rclpy_duration(30.0))      # all in the recorder's queue
    code, _ = rec.stop()
    assert code == 0, rec.output()
    with BagReader(out) as reader:
        assert reader.message_count == n, rec.output()
    assert '/burst: 900 received, 900 stamps 0.000 .. 44.950 s, 0 missing steps' in rec.output()


def rclpy_duration(seconds: float):
    from rclpy.duration import Duration
    return Duration(nanoseconds=int(seconds * 1e9))


@pytest.mark.parametrize('compression', ['none', 'zstd'])
def test_play_skips_a_damaged_chunk_and_says_which(ros_node, bag_procs, tmp_path, compression):
    """Issue item 17: 64 flipped bytes in one chunk: one [ERROR] line naming the chunk's offset,
    every other message played, exit status 3 (was: a traceback, OverflowError / ZstdError)."""
    import sys

    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from ros_processes import spin_until

    from sim_pkg.bag.writer import BagWriter
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'sim_pkg' / 'test'))
    from test_bag_reader import flip_bytes_in_chunk

    good = tmp_path / 'good.mcap'
    w = BagWriter(good, chunk_size=4096, compression=compression)
    w.open()
    w.create_topic('/d/odom', 'nav_msgs/msg/Odometry')
    t0 = 1_000_000_000
    for k in range(200):
        m = Odometry()
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(t0 + k * 5_000_000, 1_000_000_000)
        m.pose.pose.position.x = float(k)
        w.write('/d/odom', serialize_message(m), t0 + k * 5_000_000)
    w.close()
    bad = tmp_path / 'bad.mcap'
    chunk = flip_bytes_in_chunk(good, bad, which=2)
    lost = {k for k in range(200)
            if chunk.message_start_time <= t0 + k * 5_000_000 <= chunk.message_end_time}
    assert 5 < len(lost) < 100

    got = []
    ros_node.create_subscription(Odometry, '/d/odom',
                                 lambda m: got.append(int(m.pose.pose.position.x)), 1000)
    # looping, so that DDS discovery time cannot matter: one whole pass is checked
    play = bag_procs('bag_play', [bad, '--loop', '--rate', '2.0'])
    expected = [k for k in range(200) if k not in lost]
    assert spin_until(ros_node, lambda: contains_run(got, expected), 60.0), play.output()
    code, _ = play.stop()
    out = play.output()
    assert code == 3, out
    assert 'Traceback' not in out, out
    errors = [line for line in out.splitlines() if '[ERROR]' in line]
    assert len(errors) == 2, out              # the chunk (once, not every loop), the count
    assert f'damaged chunk at offset {chunk.chunk_start_offset}' in errors[0], out
    assert '1 damaged chunks were skipped' in errors[1], out
    assert not lost & set(got)


def test_parameters_cannot_change_while_recording(ros_node, bag_procs, tmp_path):
    """Read-only parameters: SetParameters answers successful: false with the reason."""
    from rcl_interfaces.msg import Parameter as ParameterMsg, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from ros_processes import spin_until
    rec = bag_procs('bag_record', [tmp_path / 'p', '/nothing'])
    client = ros_node.create_client(SetParameters, '/bag_record/set_parameters')
    assert client.wait_for_service(timeout_sec=30.0), rec.output()
    request = SetParameters.Request(parameters=[ParameterMsg(
        name='chunk_size', value=ParameterValue(type=ParameterType.PARAMETER_INTEGER,
                                                integer_value=0))])
    # a request sent before the service has matched the client's response reader is answered
    # into the void under load (Fast DDS: "failed to send response"): ask again
    for _attempt in range(3):
        future = client.call_async(request)
        if spin_until(ros_node, future.done, 10.0):
            break
    assert future.done(), rec.output()
    (result,) = future.result().results
    assert not result.successful and 'chunk_size' in result.reason, result.reason
    code, _ = rec.stop()
    assert code == 0, rec.output()
