"""Tests of railpad_sim.io.recording: ROS 2 MCAP writing/reading without ROS."""
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import threading
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as RosbagsWriter
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

from railpad_sim.errors import RailpadSimError  # noqa: E402
from railpad_sim.io import recording as rec_mod  # noqa: E402
from railpad_sim.io import ros2_types  # noqa: E402
from railpad_sim.io.recording import McapRecorder  # noqa: E402
from railpad_sim.io.recording_reader import message_to_dict, read_recording  # noqa: E402
from railpad_sim.io.ros2_types import (  # noqa: E402
    DEFAULT_QOS,
    TYPE_HASHES,
    RecordingError,
    message_definition,
    normalize_qos,
    parse_qos_yaml,
    qos_to_yaml,
)

CONFIG = {'sweep': {'f_start_Hz': 1.0, 'f_stop_Hz': 200.0, 'amplitude_N': np.float64(5e3)},
          'track': {'n_pads': 40, 'spacing_m': 0.6, 'pad_stiffness': np.array([1e8, 2e9])}}

# (topic, type, qos, message dict as written, expected decoded dict)
SAMPLES = [
    ('/response', 'std_msgs/msg/Float64MultiArray', {'depth': 50},
     {'layout': {'dim': ({'label': 'pad', 'size': 3, 'stride': 3},), 'data_offset': 0},
      'data': np.array([1.5, -2.25, 3e-9])},
     {'layout': {'dim': [{'label': 'pad', 'size': 3, 'stride': 3}], 'data_offset': 0},
      'data': [1.5, -2.25, 3e-9]}),
    ('/rail_accel', 'geometry_msgs/msg/Vector3Stamped', {'reliability': 'best_effort'},
     {'header': {'stamp': {'sec': 12, 'nanosec': 345}, 'frame_id': 'rail'},
      'vector': {'x': 0.1, 'y': np.float32(0.5), 'z': -9.81}},
     {'header': {'stamp': {'sec': 12, 'nanosec': 345}, 'frame_id': 'rail'},
      'vector': {'x': 0.1, 'y': 0.5, 'z': -9.81}}),
    ('/clock', 'rosgraph_msgs/msg/Clock', {'durability': 'transient_local', 'depth': 1},
     {'clock': {'sec': 3, 'nanosec': 999_999_999}},
     {'clock': {'sec': 3, 'nanosec': 999_999_999}}),
    ('/load', 'std_msgs/msg/Float64', None, {'data': np.float64(-1234.5)}, {'data': -1234.5}),
    ('/status', 'std_msgs/msg/String', None, {'data': 'sweep 3/10 ✓'},
     {'data': 'sweep 3/10 ✓'}),
    ('/vec', 'geometry_msgs/msg/Vector3', None, {'x': 1.0, 'y': 2.0, 'z': 3.0},
     {'x': 1.0, 'y': 2.0, 'z': 3.0}),
]
N_EACH = 5


def _write_sample_file(path, chunk_size=256 * 1024, n_each=N_EACH):
    with McapRecorder(path, CONFIG, chunk_size=chunk_size) as rec:
        for topic, msg_type, qos, _, _ in SAMPLES:
            rec.add_topic(topic, msg_type, qos)
        for i in range(n_each):
            for k, (topic, _, _, msg, _) in enumerate(SAMPLES):
                rec.write(topic, msg, log_time_ns=1_000_000 * i + k)
    return rec.message_counts  # counts of messages actually written


@pytest.fixture
def sample(tmp_path):
    path = tmp_path / 'sweep.mcap'
    counts = _write_sample_file(path)
    return path, counts


# ----------------------------------------------------------------------------- definitions

def _share_dir():
    distro = os.environ.get('ROS_DISTRO', '_')
    for base in (Path(sys.prefix) / 'share', Path('/opt/ros') / distro / 'share'):
        if (base / 'std_msgs' / 'msg' / 'Float64.msg').exists():
            return base
    return None


def _fields(text):
    lines = (line.split('#')[0].split() for line in text.splitlines())
    return [tuple(t) for t in lines if t]


@pytest.mark.parametrize('msg_type', sorted(ros2_types._MSG_DEFS))
def test_definitions_match_installed_msg_files(msg_type):
    share = _share_dir()
    if share is None:
        pytest.skip('no installed .msg files found')
    pkg, _, name = msg_type.split('/')
    installed = (share / pkg / 'msg' / f'{name}.msg').read_text()
    assert _fields(ros2_types._MSG_DEFS[msg_type]) == _fields(installed)


@pytest.mark.parametrize('msg_type', sorted(TYPE_HASHES))
def test_schema_text_hashes_to_official_rihs01(msg_type):
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(message_definition(msg_type), msg_type))
    assert store.hash_rihs01(msg_type) == TYPE_HASHES[msg_type]
    assert get_typestore(Stores.ROS2_JAZZY).hash_rihs01(msg_type) == TYPE_HASHES[msg_type]


def test_schema_text_uses_rosbag2_layout():
    text = message_definition('geometry_msgs/Vector3Stamped')
    sep = '\n' + '=' * 80 + '\nMSG: '
    assert text.startswith('std_msgs/Header header\nVector3 vector\n')
    assert [part.split('\n')[0] for part in text.split(sep)[1:]] == [
        'geometry_msgs/Vector3', 'std_msgs/Header', 'builtin_interfaces/Time']


# ----------------------------------------------------------------------------- round trip

def test_round_trip_every_type(sample):
    path, counts = sample
    rec = read_recording(path)
    assert not rec.truncated and rec.has_summary and rec.warnings == []
    assert rec.profile == 'ros2'
    assert counts == {s[0]: N_EACH for s in SAMPLES}
    for topic, msg_type, _, _, expected in SAMPLES:
        msgs = rec.messages_on(topic)
        assert rec.topics[topic].msg_type == msg_type
        assert rec.topics[topic].message_count == N_EACH == len(msgs)
        for m in msgs:
            assert m.msg_type == msg_type
            assert m.publish_time_ns == m.log_time_ns
            assert message_to_dict(m.message) == expected
    times = [m.log_time_ns for m in rec.messages]
    assert times == sorted(times)


def test_metadata_record_round_trip(sample):
    path, _ = sample
    rec = read_recording(path)
    expected = {'sweep': {'f_start_Hz': 1.0, 'f_stop_Hz': 200.0, 'amplitude_N': 5e3},
                'track': {'n_pads': 40, 'spacing_m': 0.6, 'pad_stiffness': [1e8, 2e9]}}
    assert rec.metadata == expected
    with open(path, 'rb') as f:
        records = {r.name: r.metadata for r in make_reader(f).iter_metadata()}
    assert set(records) == {'railpad_sim', 'rosbag2'}
    assert yaml.safe_load(records['railpad_sim']['config_json']) == expected


def test_rosbag2_metadata_record(sample):
    """rosbag2 reads the metadata version (9: QoS policies as names) from this record."""
    path, _ = sample
    with open(path, 'rb') as f:
        records = {r.name: r.metadata for r in make_reader(f).iter_metadata()}
    info = yaml.safe_load(records['rosbag2']['serialized_metadata'])
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['message_count'] == N_EACH * len(SAMPLES)
    assert info['relative_file_paths'] == [path.name]
    assert info['duration']['nanoseconds'] == 1_000_000 * (N_EACH - 1) + len(SAMPLES) - 1
    for key in ('compression_format', 'compression_mode', 'files', 'custom_data',
                'ros_distro', 'starting_time'):
        assert key in info
    topics = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}
    assert set(topics) == {s[0] for s in SAMPLES}
    clock = topics['/clock']
    assert clock['message_count'] == N_EACH
    assert clock['topic_metadata']['type'] == 'rosgraph_msgs/msg/Clock'
    assert clock['topic_metadata']['offered_qos_profiles'][0]['durability'] == 'transient_local'
    assert clock['topic_metadata']['type_description_hash'] == TYPE_HASHES[
        'rosgraph_msgs/msg/Clock']


def test_file_layout_for_rosbag2(sample):
    path, _ = sample
    with open(path, 'rb') as f:
        reader = make_reader(f)
        header = reader.get_header()
        summary = reader.get_summary()
    assert header.profile == 'ros2' and 'railpad_sim' in header.library
    assert summary is not None and summary.statistics.message_count == N_EACH * len(SAMPLES)
    schemas = {s.name: s for s in summary.schemas.values()}
    assert set(schemas) == {s[1] for s in SAMPLES}
    assert all(s.encoding == 'ros2msg' for s in schemas.values())
    for channel in summary.channels.values():
        assert channel.message_encoding == 'cdr'
        name = summary.schemas[channel.schema_id].name
        assert channel.metadata['topic_type_hash'] == TYPE_HASHES[name]
        profiles = yaml.safe_load(channel.metadata['offered_qos_profiles'])
        assert isinstance(profiles, list) and len(profiles) == 1
        assert list(profiles[0]) == list(DEFAULT_QOS)  # rosbag2's key order
        assert parse_qos(channel.metadata['offered_qos_profiles'])  # rosbags parses it too


def test_recorded_qos_is_exposed(sample):
    path, _ = sample
    topics = read_recording(path).topics
    assert topics['/clock'].replay_qos['durability'] == 'transient_local'
    assert topics['/clock'].replay_qos['depth'] == 1
    assert topics['/rail_accel'].qos_profiles[0]['reliability'] == 'best_effort'
    assert topics['/response'].qos_profiles[0]['depth'] == 50
    assert topics['/load'].replay_qos == DEFAULT_QOS


def test_read_back_by_mcap_ros2(sample):
    """mcap_ros2.reader is deprecated in 0.6; this is its documented replacement."""
    path, _ = sample
    got = {}
    with open(path, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages():
            got.setdefault(channel.topic, []).append(message_to_dict(msg))
    assert got == {t: [exp] * N_EACH for t, _, _, _, exp in SAMPLES}


def _rosbags_to_dict(msg):
    if hasattr(msg, '__dataclass_fields__'):
        return {k: _rosbags_to_dict(getattr(msg, k)) for k in msg.__dataclass_fields__
                if k != '__msgtype__'}
    if isinstance(msg, np.ndarray):
        return msg.tolist()
    if isinstance(msg, list):
        return [_rosbags_to_dict(v) for v in msg]
    return msg


def test_read_back_by_rosbags_anyreader(sample):
    path, _ = sample
    got = {}
    with AnyReader([path]) as reader:  # a bare .mcap path is accepted in rosbags 0.11
        assert {c.topic: c.msgcount for c in reader.connections} == {
            s[0]: N_EACH for s in SAMPLES}
        for conn, _, raw in reader.messages():
            got.setdefault(conn.topic, []).append(
                _rosbags_to_dict(reader.deserialize(raw, conn.msgtype)))
        qos = {c.topic: c.ext.offered_qos_profiles[0] for c in reader.connections}
    assert got == {t: [exp] * N_EACH for t, _, _, _, exp in SAMPLES}
    assert qos['/clock'].durability == QosDurability.TRANSIENT_LOCAL
    assert qos['/rail_accel'].reliability == QosReliability.BEST_EFFORT


# ----------------------------------------------------------------------------- damaged files

def test_truncated_file_reads_messages_before_cut(tmp_path):
    full = tmp_path / 'full.mcap'
    _write_sample_file(full, chunk_size=2048, n_each=200)
    complete = read_recording(full).messages
    cut = tmp_path / 'cut.mcap'
    data = full.read_bytes()
    cut.write_bytes(data[:int(len(data) * 0.7)])
    rec = read_recording(cut)
    assert rec.truncated and not rec.has_summary
    assert 'truncated: a record is cut off' in rec.warning and str(cut) in rec.warning
    assert 0.5 * len(complete) < len(rec.messages) < len(complete)
    assert rec.metadata['track']['n_pads'] == 40
    by_key = {(m.topic, m.log_time_ns): m for m in complete}
    for m in rec.messages:
        original = by_key[m.topic, m.log_time_ns].message
        assert message_to_dict(m.message) == message_to_dict(original)
    assert sum(t.message_count for t in rec.topics.values()) == len(rec.messages)


def test_unclosed_file_keeps_flushed_messages(tmp_path):
    path = tmp_path / 'open.mcap'
    rec = McapRecorder(path, CONFIG)
    rec.add_topic('/load', 'std_msgs/msg/Float64')
    for i in range(10):
        rec.write('/load', {'data': float(i)}, i)
    rec.flush()
    snapshot = tmp_path / 'snapshot.mcap'
    shutil.copy(path, snapshot)  # what is on disk if the process dies now
    rec.close()
    got = read_recording(snapshot)
    assert got.truncated and 'no footer' in got.warning
    assert [m.message.data for m in got.messages] == [float(i) for i in range(10)]


@pytest.mark.parametrize('content', [b'', b'hello, not a recording\n', b'\x89PNG\r\n\x1a\n....'])
def test_not_an_mcap_raises_clear_error(tmp_path, content):
    path = tmp_path / 'bogus.mcap'
    path.write_bytes(content)
    with pytest.raises(RecordingError, match='not an MCAP') as err:
        read_recording(path)
    assert str(path) in str(err.value)
    assert isinstance(err.value, RailpadSimError)


def test_missing_file_raises_recording_error(tmp_path):
    with pytest.raises(RecordingError, match='no such recording'):
        read_recording(tmp_path / 'nope.mcap')


# ----------------------------------------------------------------------------- foreign writer

@pytest.mark.parametrize('version', [8, 9])
def test_reads_file_written_by_rosbags(tmp_path, version):
    store = get_typestore(Stores.ROS2_JAZZY)
    qos = Qos(QosHistory.KEEP_LAST, 7, QosReliability.BEST_EFFORT, QosDurability.VOLATILE,
              QosTime(0, 0), QosTime(0, 0), QosLiveliness.AUTOMATIC, QosTime(0, 0), False)
    Float64 = store.types['std_msgs/msg/Float64']
    Clock = store.types['rosgraph_msgs/msg/Clock']
    Time = store.types['builtin_interfaces/msg/Time']
    bag = tmp_path / 'bag'
    with RosbagsWriter(bag, version=version, storage_plugin=StoragePlugin.MCAP) as writer:
        load = writer.add_connection('/load', 'std_msgs/msg/Float64', typestore=store,
                                     offered_qos_profiles=[qos])
        clock = writer.add_connection('/clock', 'rosgraph_msgs/msg/Clock', typestore=store)
        for i in range(4):
            writer.write(load, 10 + i, store.serialize_cdr(Float64(data=i * 0.5),
                                                           Float64.__msgtype__))
            writer.write(clock, 10 + i, store.serialize_cdr(Clock(clock=Time(sec=i, nanosec=1)),
                                                            Clock.__msgtype__))
    for path in (bag, next(bag.glob('*.mcap'))):
        rec = read_recording(path)
        assert not rec.truncated and rec.warnings == []
        assert rec.metadata == {} and 'rosbag2' in rec.mcap_metadata
        assert [m.message.data for m in rec.messages_on('/load')] == [0.0, 0.5, 1.0, 1.5]
        assert [m.message.clock.sec for m in rec.messages_on('/clock')] == [0, 1, 2, 3]
        assert rec.topics['/load'].replay_qos['reliability'] == 'best_effort'
        assert rec.topics['/load'].replay_qos['depth'] == 7


# ----------------------------------------------------------------------------- signals

RECORD_SCRIPT = textwrap.dedent('''
    import signal, sys
    sys.path.insert(0, {repo!r})
    from railpad_sim.io.recording import McapRecorder
    mode = {mode!r}
    rec = McapRecorder({path!r}, {{'run': mode}}, chunk_size=4096)
    rec.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
    rec.add_topic('/response', 'std_msgs/msg/Float64MultiArray')

    def on_signal(signum, frame):
        rec.close()
        sys.exit(0)

    if mode == 'handler_closes':
        signal.signal(signal.SIGINT, on_signal)
        signal.signal(signal.SIGTERM, on_signal)

    def loop():
        i = 0
        while True:
            rec.write('/clock', {{'clock': {{'sec': i // 1000, 'nanosec': i % 1000}}}}, i)
            rec.write('/response', {{'data': [float(i)] * 64}}, i)
            i += 1
            if i == 500:
                print('recording', flush=True)

    if mode == 'finally_closes':  # default SIGINT handler raises KeyboardInterrupt anywhere
        try:
            loop()
        except KeyboardInterrupt:
            pass
        finally:
            rec.close()
    else:  # 'handler_closes', or 'atexit': nobody calls close()
        loop()
''')


@pytest.mark.parametrize('mode,sig,code', [
    ('handler_closes', signal.SIGINT, 0),
    ('handler_closes', signal.SIGTERM, 0),
    ('finally_closes', signal.SIGINT, 0),
    ('atexit', signal.SIGINT, -signal.SIGINT),  # uncaught KeyboardInterrupt
])
def test_interrupted_recording_subprocess_leaves_valid_file(tmp_path, mode, sig, code):
    path = tmp_path / 'interrupted.mcap'
    script = tmp_path / 'record.py'
    script.write_text(RECORD_SCRIPT.format(repo=str(REPO), path=str(path), mode=mode))
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True)
    try:
        assert proc.stdout.readline().strip() == 'recording'
        proc.send_signal(sig)
        assert proc.wait(timeout=30) == code
    finally:
        if proc.poll() is None:
            proc.kill()
    with open(path, 'rb') as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    rec = read_recording(path)
    assert rec.warnings == [] and not rec.truncated and rec.has_summary
    assert rec.metadata == {'run': mode}
    assert summary.statistics.message_count == len(rec.messages) >= 1000
    with AnyReader([path]) as reader:  # rosbags' strict reader accepts it too
        assert reader.message_count == len(rec.messages)


def test_close_from_signal_handler_during_write(tmp_path, monkeypatch):
    """close() called (as by a signal handler) while this thread is inside write()."""
    path = tmp_path / 'mid_write.mcap'
    rec = McapRecorder(path, {})
    rec.add_topic('/load', 'std_msgs/msg/Float64')
    assert rec.write('/load', {'data': 1.0}, 5)
    real_plain = rec_mod._plain

    def interrupted(value):
        rec.close()  # as if SIGINT arrived here
        return real_plain(value)
    monkeypatch.setattr(rec_mod, '_plain', interrupted)
    assert rec.write('/load', {'data': 2.0}, 6) is False
    assert rec.closed and rec.dropped == 1 and rec.error is None
    rec.close()  # idempotent
    with pytest.raises(RecordingError, match='closed'):
        rec.add_topic('/other', 'std_msgs/msg/Float64')
    got = read_recording(path)
    assert not got.truncated and [m.message.data for m in got.messages] == [1.0]
    assert rec.message_counts == {'/load': 1}


def test_concurrent_writers(tmp_path):
    path = tmp_path / 'threads.mcap'
    with McapRecorder(path, {}, chunk_size=1024) as rec:
        for k in range(4):
            rec.add_topic(f'/t{k}', 'std_msgs/msg/Float64')

        def work(k):
            for i in range(500):
                rec.write(f'/t{k}', {'data': float(i)}, i)
        threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert rec.flush()
        assert rec.message_counts == {f'/t{k}': 500 for k in range(4)}
    got = read_recording(path)
    assert {t: i.message_count for t, i in got.topics.items()} == {
        f'/t{k}': 500 for k in range(4)}


# ----------------------------------------------------------------------------- API details

def test_write_raw_and_rclpy_interop(tmp_path):
    serialization = pytest.importorskip('rclpy.serialization')
    std_msgs = pytest.importorskip('std_msgs.msg')
    geometry_msgs = pytest.importorskip('geometry_msgs.msg')
    arr = std_msgs.Float64MultiArray(data=[1.0, 2.5])
    arr.layout.dim = [std_msgs.MultiArrayDimension(label='pad', size=2, stride=2)]
    vec = geometry_msgs.Vector3Stamped()
    vec.header.frame_id = 'rail'
    vec.header.stamp.sec = 7
    vec.vector.z = -1.0
    path = tmp_path / 'raw.mcap'
    with McapRecorder(path, {}) as rec:
        rec.add_topic('/response', 'std_msgs/msg/Float64MultiArray')
        rec.add_topic('/rail_accel', 'geometry_msgs/msg/Vector3Stamped')
        rec.write_raw('/response', serialization.serialize_message(arr), 1)
        rec.write('/response', arr, 2)  # rclpy objects work as attribute containers
        rec.write_raw('/rail_accel', memoryview(serialization.serialize_message(vec)), 3, 4)
        rec.write('/rail_accel', vec, 5)
    got = read_recording(path)
    assert [m.publish_time_ns for m in got.messages] == [1, 2, 4, 5]
    for m in got.messages:
        cls = type(arr) if m.topic == '/response' else type(vec)
        assert serialization.deserialize_message(m.data, cls) == (arr if cls is type(arr) else vec)
    assert message_to_dict(got.messages[1].message)['data'] == [1.0, 2.5]


def test_qos_normalization():
    assert normalize_qos(None) == DEFAULT_QOS
    q = normalize_qos({'history': 2, 'reliability': 2, 'durability': 1, 'liveliness': 3,
                       'deadline': 1_500_000_000, 'lifespan': {'sec': 2, 'nsec': 5},
                       'liveliness_lease_duration': 0.25})
    assert (q['history'], q['reliability'], q['durability'], q['liveliness']) == (
        'keep_all', 'best_effort', 'transient_local', 'manual_by_topic')
    assert q['deadline'] == {'sec': 1, 'nsec': 500_000_000}
    assert q['lifespan'] == {'sec': 2, 'nsec': 5}
    assert q['liveliness_lease_duration'] == {'sec': 0, 'nsec': 250_000_000}
    assert parse_qos_yaml(qos_to_yaml([q, None])) == [q, DEFAULT_QOS]
    v8 = yaml.safe_dump([{'history': 1, 'depth': 3, 'reliability': 1, 'durability': 2,
                          'deadline': {'sec': 0, 'nsec': 0}, 'lifespan': {'sec': 0, 'nsec': 0},
                          'liveliness': 1, 'liveliness_lease_duration': {'sec': 0, 'nsec': 0},
                          'avoid_ros_namespace_conventions': False}])
    assert parse_qos_yaml(v8)[0]['durability'] == 'volatile'
    assert '&' not in qos_to_yaml([None])  # no YAML anchors/aliases
    with pytest.raises(RecordingError, match='reliability'):
        normalize_qos({'reliability': 'sometimes'})
    with pytest.raises(RecordingError, match='unknown QoS keys'):
        normalize_qos({'relability': 'reliable'})


def test_qos_from_rclpy_profile():
    qos_mod = pytest.importorskip('rclpy.qos')
    profile = qos_mod.QoSProfile(depth=3, reliability=qos_mod.ReliabilityPolicy.BEST_EFFORT,
                                 durability=qos_mod.DurabilityPolicy.TRANSIENT_LOCAL)
    q = normalize_qos(profile)
    assert (q['depth'], q['reliability'], q['durability']) == (3, 'best_effort',
                                                               'transient_local')


def test_writer_errors(tmp_path):
    with McapRecorder(tmp_path / 'e.mcap', {}) as rec:
        rec.add_topic('/load', 'std_msgs/Float64')  # pkg/Type is accepted
        rec.add_topic('/load', 'std_msgs/msg/Float64')  # same again: no-op
        with pytest.raises(RecordingError, match='already recorded'):
            rec.add_topic('/load', 'std_msgs/msg/String')
        with pytest.raises(RecordingError, match='not added'):
            rec.write('/nope', {'data': 1.0}, 0)
        with pytest.raises(RecordingError, match='no built-in definition'):
            rec.add_topic('/odom', 'nav_msgs/msg/Odometry')
        with pytest.raises(RecordingError, match='fully qualified'):
            rec.add_topic('load2', 'std_msgs/msg/Float64')
        with pytest.raises(RecordingError, match='/load'):
            rec.write('/load', {'data': 'not a number'}, 0)
        with pytest.raises(RecordingError, match='timestamp'):
            rec.write('/load', {'data': 1.0}, -1)
        rec.add_topic('/flag', 'std_msgs/msg/Bool', definition='bool data\n')
        rec.write('/flag', {'data': True}, 1)
    got = read_recording(tmp_path / 'e.mcap')
    assert got.messages_on('/flag')[0].message.data is True
    assert got.topics['/flag'].type_hash == ''
    with pytest.raises(RecordingError, match='cannot create'):
        McapRecorder(tmp_path / 'no' / 'such' / 'dir.mcap', {})


def test_module_does_not_import_rclpy():
    code = (f'import sys; sys.path.insert(0, {str(REPO)!r}); import railpad_sim.io.recording; '
            'assert "rclpy" not in sys.modules')
    subprocess.run([sys.executable, '-c', code], check=True)


def test_repair_makes_a_hard_killed_file_readable_by_every_reader(tmp_path):
    """A hard-killed recording (no summary, no footer) was read by analyze only: after
    railpad-sim repair, rosbags and the mcap reader accept it with every message."""
    import subprocess

    from conftest import executable, record_fault
    path = tmp_path / 'killed.mcap'
    rec = McapRecorder(path, {'run': 'killed'})
    rec.add_topic('/load', 'std_msgs/msg/Float64')
    for i in range(500):
        rec.write('/load', {'data': float(i)}, 10**9 + i)
    assert rec.flush()
    data = path.read_bytes()
    rec.close()
    path.write_bytes(data)                 # what a SIGKILL leaves: no summary, no footer
    with pytest.raises(AnyReaderError):
        with AnyReader([path]) as reader:
            list(reader.messages())
    p = subprocess.run([executable('railpad-sim'), 'repair', str(path)], capture_output=True,
                       text=True, timeout=60)
    assert p.returncode == 0 and 'Traceback' not in p.stderr, p.stderr
    assert (tmp_path / 'killed.mcap.orig').read_bytes() == data
    with AnyReader([path]) as reader:
        assert reader.message_count == 500
    with open(path, 'rb') as fh:
        summary = make_reader(fh).get_summary()
    assert summary.statistics.message_count == 500
    back = read_recording(path)
    assert not back.truncated and back.metadata == {'run': 'killed'}
    assert [m.message.data for m in back.messages] == [float(i) for i in range(500)]
    record_fault('rosbags / mcap reader on a hard-killed recording, after repair', True)


def test_a_stalled_writer_drops_and_counts_instead_of_growing(tmp_path, monkeypatch):
    """The recorder's queue grew without bound on a stalled disk (328 MB for 20 000 batches):
    it is now bounded, and what it refuses is counted in ``dropped``."""
    import threading

    from conftest import record_fault
    from railpad_sim.io import recording
    gate = threading.Event()
    real = recording._Sink.add_message

    def stalled(self, *args):             # a disk that does not take writes for a while
        gate.wait(60)
        real(self, *args)
    monkeypatch.setattr(recording._Sink, 'add_message', stalled)
    path = tmp_path / 'stalled.mcap'
    rec = McapRecorder(path, {})
    rec.max_queued_bytes = 1024 * 1024
    rec.add_topic('/load', 'std_msgs/msg/Float64MultiArray')
    raw = bytes(16 * 1024)
    accepted = sum(rec.write_raw('/load', raw, 10**9 + i) for i in range(2000))
    assert accepted <= 1024 * 1024 // len(raw) + 1 and rec.dropped == 2000 - accepted
    assert rec.dropped_full == rec.dropped > 0
    gate.set()
    rec.close()
    assert rec.message_counts['/load'] == accepted and rec.error is None
    record_fault('recorder on a stalled disk (2000 batches of 16 kB)', True,
                 f'{rec.dropped} message(s) dropped, counted')
