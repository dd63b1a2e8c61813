"""Write and read ROS 2 MCAP recordings without a ROS installation (no rclpy).

Files follow the MCAP ``ros2`` profile as written by rosbag2's ``mcap`` storage
plugin, so ``ros2 bag info|play file.mcap`` (Jazzy and newer) accept them:

* header profile ``ros2``; channels use message encoding ``cdr``;
* schemas use encoding ``ros2msg`` and are named ``pkg/msg/Type``; the schema text is
  the root ``.msg`` followed by each dependency as
  ``\\n`` + 80 ``=`` + ``\\nMSG: pkg/Type\\n`` + text, depth first (rosbag2's layout);
* channel metadata ``offered_qos_profiles`` (rosbag2 metadata v9 YAML: a list of
  profiles, policies as lower-case names, durations as ``{sec, nsec}``) and
  ``topic_type_hash`` (``RIHS01_...``, empty when unknown);
* a Metadata record ``railpad_sim`` (written first, so even a crashed file has it)
  whose ``config_json`` entry holds the caller's sweep/track configuration as JSON;
* on close, a Metadata record ``rosbag2`` with ``serialized_metadata`` (BagMetadata
  v9 YAML), as rosbag2 writes.  rosbag2 takes the metadata version from it; a
  ``rosbag2`` record without it means v8, where QoS policies must be integers;
* a summary with statistics (rosbag2 needs them for ``info``/``play``).

Times are integer nanoseconds (MCAP ``log_time``/``publish_time``; for simulation
data this is the sim clock).  Messages are written in chunks (no compression by
default, like rosbag2); a hard crash (SIGKILL, power loss) loses the chunk still in
memory, so call :meth:`McapRecorder.flush` periodically to bound the loss.
"""
from __future__ import annotations

import array
import atexit
import collections
import json
import os
import queue
import threading
import zlib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, cast

import yaml
from mcap.exceptions import EndOfFile
from mcap.records import Channel, Chunk, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import CRCValidationError, StreamReader, breakup_chunk
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer
from mcap_ros2 import __version__ as _MCAP_ROS2_VERSION
from mcap_ros2.decoder import DecoderFactory

from railpad_sim.errors import RailpadSimError
from railpad_sim.io import salvage as mcap_salvage
from railpad_sim.io.private_api import mcap_serializer

MCAP_MAGIC = b'\x89MCAP0\r\n'
METADATA_NAME = 'railpad_sim'
METADATA_KEY = 'config_json'
#: the CRC32 (8 hex digits) of METADATA_KEY's text (UTF-8), in the same record
METADATA_CRC_KEY = 'config_json_crc32'
LIBRARY = f'railpad_sim.recording; {LIBRARY_IDENTIFIER}; mcap-ros2-support/{_MCAP_ROS2_VERSION}'
_SEPARATOR = '=' * 80 + '\n'

# Bare .msg texts (comments dropped) of the message types railpad_sim uses.
_MSG_DEFS = {
    'builtin_interfaces/msg/Time': 'int32 sec\nuint32 nanosec\n',
    'std_msgs/msg/Header': 'builtin_interfaces/Time stamp\nstring frame_id\n',
    'std_msgs/msg/MultiArrayDimension': 'string label\nuint32 size\nuint32 stride\n',
    'std_msgs/msg/MultiArrayLayout': 'MultiArrayDimension[] dim\nuint32 data_offset\n',
    'std_msgs/msg/Float64MultiArray': 'MultiArrayLayout layout\nfloat64[] data\n',
    'std_msgs/msg/Float64': 'float64 data\n',
    'std_msgs/msg/String': 'string data\n',
    'geometry_msgs/msg/Vector3': 'float64 x\nfloat64 y\nfloat64 z\n',
    'geometry_msgs/msg/Vector3Stamped': 'std_msgs/Header header\nVector3 vector\n',
    'rosgraph_msgs/msg/Clock': 'builtin_interfaces/Time clock\n',
    'rcl_interfaces/msg/ParameterEvent':
        'builtin_interfaces/Time stamp\nstring node\nParameter[] new_parameters\n'
        'Parameter[] changed_parameters\nParameter[] deleted_parameters\n',
    'rcl_interfaces/msg/Parameter': 'string name\nParameterValue value\n',
    'rcl_interfaces/msg/ParameterValue':
        'uint8 type\nbool bool_value\nint64 integer_value\nfloat64 double_value\n'
        'string string_value\nbyte[] byte_array_value\nbool[] bool_array_value\n'
        'int64[] integer_array_value\nfloat64[] double_array_value\n'
        'string[] string_array_value\n',
}
# RIHS01 type hashes, copied from the installed packages' share/<pkg>/msg/<Type>.json.
TYPE_HASHES = {
    'std_msgs/msg/Float64MultiArray':
        'RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f',
    'std_msgs/msg/Float64':
        'RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a',
    'std_msgs/msg/String':
        'RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18',
    'std_msgs/msg/Header':
        'RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01',
    'geometry_msgs/msg/Vector3':
        'RIHS01_cc12fe83e4c02719f1ce8070bfd14aecd40f75a96696a67a2a1f37f7dbb0765d',
    'geometry_msgs/msg/Vector3Stamped':
        'RIHS01_d4829622288cbb443886e7ea94ea5671a3b1be6bab4ad04224432a65f7d7887a',
    'rosgraph_msgs/msg/Clock':
        'RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564',
    'builtin_interfaces/msg/Time':
        'RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197',
    'rcl_interfaces/msg/ParameterEvent':
        'RIHS01_043e627780fcad87a22d225bc2a037361dba713fca6a6b9f4b869a5aa0393204',
}
_PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16',
               'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}

# rmw enum values -> rosbag2 (metadata v9) policy names.
_POLICIES = {
    'history': ('system_default', 'keep_last', 'keep_all', 'unknown'),
    'reliability': ('system_default', 'reliable', 'best_effort', 'unknown', 'best_available'),
    'durability': ('system_default', 'transient_local', 'volatile', 'unknown', 'best_available'),
    'liveliness': ('system_default', 'automatic', 'manual_by_node', 'manual_by_topic',
                   'unknown', 'best_available'),
}
_DURATIONS = ('deadline', 'lifespan', 'liveliness_lease_duration')
INFINITE_DURATION = {'sec': 9223372036, 'nsec': 854775807}  # RMW_DURATION_INFINITE
DEFAULT_QOS = {  # what rosbag2 records for a default rclpy/rclcpp publisher (depth 10)
    'history': 'keep_last', 'depth': 10, 'reliability': 'reliable', 'durability': 'volatile',
    'deadline': INFINITE_DURATION, 'lifespan': INFINITE_DURATION, 'liveliness': 'automatic',
    'liveliness_lease_duration': INFINITE_DURATION, 'avoid_ros_namespace_conventions': False,
}


class RecordingError(RailpadSimError):
    """A recording cannot be written or read (bad file, unknown topic/type, bad message)."""


# --------------------------------------------------------------------------- types


def canonical_type(msg_type: str) -> str:
    """Return ``pkg/msg/Type`` for ``pkg/msg/Type`` or ``pkg/Type``."""
    parts = msg_type.strip().split('/')
    if len(parts) == 2:
        parts.insert(1, 'msg')
    if len(parts) != 3 or not all(parts):
        raise RecordingError(f'message type {msg_type!r} is not of the form pkg/msg/Type')
    return '/'.join(parts)


def _dependencies(msg_type: str) -> list[str]:
    """Non-primitive field types of a bare definition, as ``pkg/Type``, sorted."""
    pkg = msg_type.split('/')[0]
    deps = set()
    for line in _MSG_DEFS[msg_type].splitlines():
        tokens = line.split('#')[0].split()
        if not tokens:
            continue
        base = tokens[0].split('[')[0].split('<=')[0]
        if base not in _PRIMITIVES:
            deps.add(base if '/' in base else f'{pkg}/{base}')
    return sorted(deps)


def message_definition(msg_type: str) -> str:
    """Full ros2msg schema text for a built-in type, laid out like rosbag2 does."""
    root = canonical_type(msg_type)
    if root not in _MSG_DEFS:
        raise RecordingError(f'no built-in definition for {root}; pass definition=')
    seen: set[str] = set()

    def expand(name: str) -> str:
        text = _MSG_DEFS[name]
        for dep in _dependencies(name):
            if dep not in seen:
                seen.add(dep)
                text += f'\n{_SEPARATOR}MSG: {dep}\n' + expand(canonical_type(dep))
        return text
    return expand(root)


# --------------------------------------------------------------------------- QoS


def _policy(key: str, value: Any) -> str:
    names = _POLICIES[key]
    if isinstance(value, int) and 0 <= int(value) < len(names):
        return names[int(value)]
    name = str(getattr(value, 'name', value)).lower()
    if name not in names:
        raise RecordingError(f'invalid QoS {key} {value!r}; expected one of {names}')
    return name


def _duration(value: Any) -> dict:
    """Duration as ``{sec, nsec}`` from a mapping, int ns, float s or rclpy Duration."""
    if isinstance(value, Mapping):
        return {'sec': int(value.get('sec', 0)), 'nsec': int(value.get('nsec', 0))}
    if hasattr(value, 'nanoseconds'):
        value = int(value.nanoseconds)
    elif isinstance(value, float):
        value = round(value * 1e9)
    nsec = int(value)
    return {'sec': nsec // 10**9, 'nsec': nsec % 10**9}


def normalize_qos(qos: Any = None) -> dict:
    """Canonical QoS dict (keys of :data:`DEFAULT_QOS`) from a dict, QoS-like object or None.

    Policies may be rmw ints (v8 bags), names (``'best_effort'``) or enums with ``.name``;
    missing keys take :data:`DEFAULT_QOS` values.
    """
    out = {k: dict(v) if isinstance(v, dict) else v for k, v in DEFAULT_QOS.items()}
    if qos is None:
        return out
    if isinstance(qos, Mapping):
        unknown = set(qos) - set(DEFAULT_QOS)
        if unknown:
            raise RecordingError(f'unknown QoS keys {sorted(unknown)}')

    def get(key: str) -> Any:
        return qos.get(key) if isinstance(qos, Mapping) else getattr(qos, key, None)

    for key in DEFAULT_QOS:
        value = get(key)
        if value is None:
            continue
        try:
            if key in _POLICIES:
                out[key] = _policy(key, value)
            elif key in _DURATIONS:
                out[key] = _duration(value)
            else:
                out[key] = int(value) if key == 'depth' else bool(value)
        except (TypeError, ValueError, OverflowError):
            raise RecordingError(f'invalid QoS {key} {value!r}') from None
    return out


def qos_to_yaml(profiles: Iterable[Any]) -> str:
    """Serialize QoS profiles as the ``offered_qos_profiles`` string rosbag2 writes."""
    dumped = yaml.safe_dump([normalize_qos(p) for p in profiles],
                            sort_keys=False, default_flow_style=False)
    return dumped.rstrip('\n')


def parse_qos_yaml(text: str) -> list[dict]:
    """Parse an ``offered_qos_profiles`` string (rosbag2 v8 ints or v9 names)."""
    if not text or not text.strip():
        return []
    try:
        items = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise RecordingError(f'offered_qos_profiles is not YAML: {exc}') from None
    if not isinstance(items, list) or not all(isinstance(i, Mapping) for i in items):
        raise RecordingError('offered_qos_profiles is not a YAML list of mappings')
    return [normalize_qos(item) for item in items]


# --------------------------------------------------------------------------- writing


def _plain(value: Any) -> Any:
    """Make a message value encodable: numpy arrays/scalars -> Python, tuples -> lists."""
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, 'tolist') and not isinstance(value, array.array):
        return value.tolist()  # numpy ndarray or numpy scalar
    return value


def _json_default(value: Any) -> Any:
    """numpy values -> Python; anything else (Path, enum...) -> str."""
    return value.tolist() if hasattr(value, 'tolist') else str(value)


@dataclass
class _Topic:
    msg_type: str
    encode: Any


_STOP = object()
#: the writer thread is woken once per this many queued messages, and at least every
#: WAKE_AFTER_S seconds: a wake-up per message costs more than writing it
WAKE_EVERY = 64
WAKE_AFTER_S = 0.05
#: most bytes of messages waiting for the writer thread (a stalled disk): beyond this a
#: message is dropped and counted in ``dropped``, never held in memory without bound
MAX_QUEUED_BYTES = 64 * 1024 * 1024


class McapRecorder:
    """Record ROS 2 messages into one MCAP file (see module docstring for the format).

    Callers only encode and enqueue; a private writer thread owns the MCAP writer.  So a
    signal handler (or KeyboardInterrupt) striking inside :meth:`write` on the main thread
    can never leave a half-written record, and :meth:`close` is safe from a signal
    handler: it is idempotent, writes everything queued, the summary and the footer.
    An unclosed recorder is closed at interpreter exit.  Thread-safe.
    """

    def __init__(self, path: str | Path, metadata: Mapping | None = None, *,
                 chunk_size: int = 256 * 1024, compression: str = 'none') -> None:
        """Create ``path`` (overwritten) and write the header and the metadata record.

        ``metadata`` is the sweep/track configuration (JSON-serializable, numpy allowed);
        ``compression`` is ``'none'`` (rosbag2's default), ``'zstd'`` or ``'lz4'``.
        """
        self.path = Path(path)
        try:
            comp = CompressionType[compression.upper()]
            config = json.dumps(dict(metadata or {}), sort_keys=True, default=_json_default)
        except (KeyError, TypeError, ValueError) as exc:
            raise RecordingError(f'{self.path}: bad compression or metadata: {exc}') from None
        try:
            file = open(self.path, 'wb')
        except OSError as exc:
            raise RecordingError(f'cannot create recording {self.path}: {exc}') from None
        writer = Writer(file, chunk_size=chunk_size, compression=comp)
        writer.start(profile='ros2', library=LIBRARY)
        writer.add_metadata(METADATA_NAME, {METADATA_KEY: config,
                                            METADATA_CRC_KEY: metadata_crc(config)})
        self._topics: dict[str, _Topic] = {}
        self._counts: dict[str, int] = {}
        self.dropped = 0  #: messages refused: the recorder was closing, or its queue was full
        self.dropped_full = 0  #: of those, refused because MAX_QUEUED_BYTES were waiting
        self.max_queued_bytes = MAX_QUEUED_BYTES
        self._queued_bytes = 0
        self._queued_lock = threading.Lock()
        self.error: BaseException | None = None  #: first failure of the writer thread
        self._closing = False
        # work items, in order, for the writer thread; it is woken through _wake once per
        # WAKE_EVERY messages (and for anything else), not once per message
        self._items: collections.deque = collections.deque()
        self._wake: queue.SimpleQueue = queue.SimpleQueue()
        self._unsignalled = 0
        self._thread = threading.Thread(target=self._run, args=(_Sink(file, writer),),
                                        daemon=True,
                                        name=f'mcap-writer:{self.path.name}')
        self._thread.start()
        atexit.register(self.close)

    # -- caller side
    def add_topic(self, topic: str, msg_type: str, qos: Any = None, *,
                  definition: str | None = None, type_hash: str | None = None) -> None:
        """Register ``topic`` (fully qualified, e.g. ``/clock``) with its type and QoS.

        ``qos`` is one QoS dict/object or a list of them (one per publisher);
        ``definition`` (full ros2msg text) is needed only for types without a built-in one.
        Re-adding a topic with the same type is a no-op.
        """
        msg_type = canonical_type(msg_type)
        if not topic.startswith('/'):
            raise RecordingError(f'topic {topic!r} must be fully qualified (start with "/")')
        if topic in self._topics:
            if self._topics[topic].msg_type != msg_type:
                raise RecordingError(f'topic {topic} already recorded as '
                                     f'{self._topics[topic].msg_type}, not {msg_type}')
            return
        text = definition if definition is not None else message_definition(msg_type)
        profiles = qos if isinstance(qos, (list, tuple)) else [qos]
        profiles = [normalize_qos(p) for p in profiles]
        try:
            encode = mcap_serializer(msg_type, text)
        except ImportError:
            raise
        except Exception as exc:  # the msg parser raises assorted errors on bad text
            raise RecordingError(f'bad definition for {msg_type}: {exc}') from None
        self._check_open()
        self._counts[topic] = 0
        self._topics[topic] = _Topic(msg_type, encode)
        self._put(('topic', topic, msg_type, text.encode(), profiles,
                   type_hash or TYPE_HASHES.get(msg_type, '')))

    def write(self, topic: str, message: Any, log_time_ns: int,
              publish_time_ns: int | None = None) -> bool:
        """Encode ``message`` (dict of fields, or an object with attributes) and record it.

        Missing fields take their defaults; numpy arrays are accepted.  Times are ns.
        Returns False if the recorder is closing (message dropped).
        """
        entry = self._topic(topic)
        try:
            data = entry.encode(_plain(message))
        except Exception as exc:  # encoder raises ValueError/TypeError/struct.error
            raise RecordingError(f'cannot encode message for {topic} ({entry.msg_type}): '
                                 f'{exc}') from None
        return self.write_raw(topic, data, log_time_ns, publish_time_ns)

    def write_raw(self, topic: str, cdr_bytes: bytes | bytearray | memoryview,
                  log_time_ns: int, publish_time_ns: int | None = None) -> bool:
        """Record an already CDR-serialized message (e.g. from a ``raw=True`` subscription)."""
        self._topic(topic)
        log_time = _check_time(log_time_ns)
        pub_time = log_time if publish_time_ns is None else _check_time(publish_time_ns)
        if self._closing:
            self.dropped += 1
            return False
        self._check_open()
        data = bytes(cdr_bytes)
        with self._queued_lock:
            if self._queued_bytes + len(data) > self.max_queued_bytes:
                self.dropped += 1
                self.dropped_full += 1
                return False
            self._queued_bytes += len(data)
        self._items.append(('msg', topic, log_time, pub_time, data))
        self._unsignalled += 1
        if self._unsignalled >= WAKE_EVERY:
            self._unsignalled = 0
            self._wake.put(None)
        return True

    def flush(self, timeout: float = 10.0) -> bool:
        """Write everything queued, including the chunk in progress, to disk; True if done."""
        if self._closing:
            return False
        done = threading.Event()
        self._put(('flush', done))
        return done.wait(timeout)

    def close(self, timeout: float | None = None) -> None:
        """Finish the file (queued messages, summary, footer); idempotent, signal-safe.

        Never raises for I/O failures of the writer thread: check :attr:`error`.
        """
        if not self._closing:
            self._closing = True
            self._put(_STOP)
            atexit.unregister(self.close)
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout)

    @property
    def message_counts(self) -> dict[str, int]:
        """Messages written to the file so far, per topic (queued ones not yet included)."""
        return dict(self._counts)

    @property
    def closed(self) -> bool:
        """True once the file is complete and closed."""
        return self._closing and not self._thread.is_alive()

    def __enter__(self) -> McapRecorder:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def _topic(self, topic: str) -> _Topic:
        try:
            return self._topics[topic]
        except KeyError:
            raise RecordingError(f'topic {topic} was not added (call add_topic)') from None

    def _check_open(self) -> None:
        if self.error is not None:
            raise RecordingError(f'writing {self.path} failed: {self.error}')
        if self._closing:
            raise RecordingError(f'{self.path}: recorder is closed')

    def _put(self, item) -> None:
        self._items.append(item)
        self._unsignalled = 0
        self._wake.put(None)

    # -- writer thread
    def _run(self, sink: _Sink) -> None:
        try:
            while True:
                try:
                    self._wake.get(timeout=WAKE_AFTER_S)
                except queue.Empty:
                    pass
                while self._items:
                    item = self._items.popleft()
                    if item is _STOP:
                        return
                    try:
                        if item[0] == 'msg':
                            with self._queued_lock:
                                self._queued_bytes -= len(item[4])
                            sink.add_message(*item[1:])
                            self._counts[item[1]] += 1
                        elif item[0] == 'topic':
                            sink.add_topic(*item[1:])
                        else:  # ('flush', event)
                            try:
                                sink.flush()
                            finally:
                                item[1].set()
                    except Exception as exc:  # keep draining so close() cannot hang
                        self.error = self.error or exc
        finally:
            try:
                sink.finish(self._counts)
            except Exception as exc:
                self.error = self.error or exc


class _Sink:
    """The MCAP writer and its bookkeeping; used by the writer thread only."""

    def __init__(self, file: Any, writer: Writer) -> None:
        self.file, self.writer = file, writer
        self.schemas: dict[str, int] = {}
        self.channels: dict[str, int] = {}
        self.topics: list[dict] = []
        self.t0: int | None = None
        self.t1 = 0

    def add_topic(self, topic: str, msg_type: str, text: bytes, profiles: list,
                  type_hash: str) -> None:
        if msg_type not in self.schemas:
            self.schemas[msg_type] = self.writer.register_schema(msg_type, 'ros2msg', text)
        meta = {'offered_qos_profiles': qos_to_yaml(profiles), 'topic_type_hash': type_hash}
        self.channels[topic] = self.writer.register_channel(
            topic, 'cdr', self.schemas[msg_type], meta)
        self.topics.append({'name': topic, 'type': msg_type, 'serialization_format': 'cdr',
                            'offered_qos_profiles': profiles,
                            'type_description_hash': type_hash})

    def add_message(self, topic: str, log_time: int, pub_time: int, data: bytes) -> None:
        self.writer.add_message(self.channels[topic], log_time, data, pub_time)
        self.t0 = log_time if self.t0 is None else min(self.t0, log_time)
        self.t1 = max(self.t1, log_time)

    def flush(self) -> None:
        self.writer.flush()

    def finish(self, counts: dict) -> None:
        """Write the ``rosbag2`` metadata record, summary and footer; close the file."""
        try:
            self.writer.add_metadata('rosbag2', {'serialized_metadata': self._bag_info(counts)})
            self.writer.finish()
            self.file.flush()
            os.fsync(self.file.fileno())
        finally:
            self.file.close()

    def _bag_info(self, counts: dict) -> str:
        """rosbag2 BagMetadata (v9) YAML, as rosbag2 stores it when closing an MCAP file."""
        start = self.t0 or 0
        duration = {'nanoseconds': self.t1 - start}
        total = sum(counts.values())
        name = Path(self.file.name).name
        info = {
            'version': 9, 'storage_identifier': 'mcap', 'duration': duration,
            'starting_time': {'nanoseconds_since_epoch': start}, 'message_count': total,
            'topics_with_message_count': [{'topic_metadata': t,
                                           'message_count': counts.get(t['name'], 0)}
                                          for t in self.topics],
            'compression_format': '', 'compression_mode': '', 'relative_file_paths': [name],
            'files': [{'path': name, 'starting_time': {'nanoseconds_since_epoch': start},
                       'duration': duration, 'message_count': total}],
            'custom_data': {}, 'ros_distro': os.environ.get('ROS_DISTRO', ''),
        }
        return yaml.safe_dump(info, sort_keys=False, default_flow_style=False)


def _check_time(value: int) -> int:
    value = int(value)
    if not 0 <= value < 2**64:
        raise RecordingError(f'timestamp {value} ns is outside the MCAP range [0, 2^64)')
    return value


# --------------------------------------------------------------------------- reading


@dataclass(frozen=True)
class TopicInfo:
    """A recorded topic: type, offered QoS profiles (canonical dicts) and message count."""
    topic: str
    msg_type: str
    qos_profiles: list
    type_hash: str
    message_count: int
    definition: str = ''          #: the schema text (ros2msg)

    @property
    def replay_qos(self) -> dict:
        """QoS to offer on replay: the recorded profile if all publishers' profiles agree on
        the compatibility policies (rosbag2's rule; unlike rosbag2, history/depth are kept),
        else :data:`DEFAULT_QOS`."""
        keys = ('reliability', 'durability', 'deadline', 'liveliness',
                'liveliness_lease_duration')
        profiles = self.qos_profiles
        if profiles and all({k: p[k] for k in keys} == {k: profiles[0][k] for k in keys}
                            for p in profiles):
            return dict(profiles[0])
        return dict(DEFAULT_QOS)


@dataclass(frozen=True)
class RecordedMessage:
    """One message: times in ns, raw CDR ``data`` and decoded ``message`` (or None)."""
    topic: str
    msg_type: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes
    message: Any


@dataclass
class Recording:
    """Everything read from a file; ``truncated`` means it had no valid footer/end."""
    path: Path
    profile: str = ''
    library: str = ''
    metadata: dict = field(default_factory=dict)
    mcap_metadata: dict = field(default_factory=dict)
    topics: dict = field(default_factory=dict)
    messages: list = field(default_factory=list)
    truncated: bool = False
    has_summary: bool = False
    warnings: list = field(default_factory=list)
    #: chunks whose CRC did not match, as (index, first log time ns, last log time ns): their
    #: messages are not in ``messages`` (read with ``salvage``: those that decode are)
    damaged_chunks: list = field(default_factory=list)
    #: the metadata's CRC (:data:`METADATA_CRC_KEY`): 'ok', 'mismatch' (changed after it was
    #: written), 'absent' (a recording from before it was written) or '' (no metadata)
    metadata_crc: str = ''
    #: where :func:`repair` kept the original (None: not in place)
    backup: Path | None = None

    @property
    def warning(self) -> str | None:
        """All warnings joined, or None."""
        return '; '.join(self.warnings) or None

    def messages_on(self, topic: str) -> list:
        """Messages of one topic, in log-time order."""
        return [m for m in self.messages if m.topic == topic]


def message_to_dict(message: Any) -> Any:
    """Turn a decoded mcap_ros2 message (slots objects) into plain dicts/lists."""
    if hasattr(message, '__slots__') and not isinstance(message, (str, bytes)):
        return {k: message_to_dict(getattr(message, k)) for k in message.__slots__}
    if isinstance(message, (list, tuple)):
        return [message_to_dict(v) for v in message]
    return message


class _StrictStream:
    """File wrapper whose short reads raise EndOfFile (a record was cut off)."""

    def __init__(self, file: Any) -> None:
        self._file = file
        self.clean_end = False  # EOF hit exactly where the next record (opcode) would start
        self.pos = 0            # bytes read

    def read(self, n: int = -1) -> bytes:
        data = self._file.read(n)
        self.pos += len(data)
        if n is not None and n > 0 and len(data) < n:
            self.clean_end = n == 1 and not data
            raise EndOfFile()
        return data


def _of_rec(name: str) -> property:
    """A property reading the field ``name`` of the object's ``rec`` (a :class:`Recording`)."""
    return property(lambda self: getattr(self.rec, name),
                    doc=f'the ``{name}`` read so far (see :class:`Recording`)')


def _resolve(path: str | Path) -> Path:
    path = Path(path)
    if path.is_dir():  # a rosbag2 bag directory
        files = sorted(path.glob('*.mcap'))
        if len(files) != 1:
            raise RecordingError(f'{path}: expected exactly one .mcap file, found {len(files)}')
        path = files[0]
    if not path.is_file():
        raise RecordingError(f'{path}: no such recording file')
    return path


def read_recording(path: str | Path, *, decode: bool = True,
                   salvage: bool = False) -> Recording:
    """Read a ROS 2 MCAP file (or a bag directory holding one) completely; with ``salvage``
    (repair) a damaged chunk's messages that decode are kept (and named in a warning).

    Messages come in log-time order, decoded with mcap_ros2 unless ``decode=False``.
    A file cut short (crash) yields the messages of all complete records,
    ``truncated=True`` and a warning; a file that is not an MCAP raises RecordingError.
    For a file of any length read it as a stream instead (:class:`RecordingStream`).
    """
    stream = RecordingStream(path, decode=decode, salvage=salvage)
    messages = sorted(stream, key=lambda m: m.log_time_ns)
    return stream.recording(messages)


class RecordingStream:
    """A recording's messages one at a time, in file order (for railpad_sim's recorder, log
    time order), holding one chunk in memory: the memory of a read does not grow with the
    file's length. Iterate it (once; a new stream reads the file again); what the file says
    about itself is filled in as it is read and complete once the iteration ends:
    ``profile``, ``library``, ``metadata`` (the ``railpad_sim`` record, written first, so
    known from the first message on), ``mcap_metadata``, ``topics`` (with message counts),
    ``truncated``, ``has_summary``, ``warnings`` and ``damaged_chunks`` as in
    :class:`Recording`. Messages are decoded with mcap_ros2 when ``decode`` is true;
    :meth:`decoded` decodes one on demand. A file that is not an MCAP raises RecordingError
    when the stream is made."""

    def __init__(self, path: str | Path, *, decode: bool = True, salvage: bool = False) -> None:
        self.path = _resolve(path)
        self.rec = Recording(path=self.path)
        self.decode = decode
        try:
            with open(self.path, 'rb') as f:
                head = f.read(len(MCAP_MAGIC))
        except OSError as exc:
            raise RecordingError(f'cannot read recording {self.path}: {exc}') from None
        if head != MCAP_MAGIC:
            # what the file holds is not echoed: it may be anything the user points at
            what = 'it is empty' if not head else 'it does not start with the MCAP magic'
            raise RecordingError(f'{self.path} is not an MCAP file ({what})')
        self._scanner = _Scanner(self.rec, decode, salvage)
        self._used = False

    profile = _of_rec('profile')
    library = _of_rec('library')
    metadata = _of_rec('metadata')
    mcap_metadata = _of_rec('mcap_metadata')
    topics = _of_rec('topics')
    truncated = _of_rec('truncated')
    has_summary = _of_rec('has_summary')
    warnings = _of_rec('warnings')
    damaged_chunks = _of_rec('damaged_chunks')
    metadata_crc = _of_rec('metadata_crc')
    warning = _of_rec('warning')

    def __iter__(self):
        if self._used:
            raise RecordingError(f'{self.path}: a RecordingStream is read once; make another')
        self._used = True
        try:
            with open(self.path, 'rb') as f:
                yield from self._scanner.run(_StrictStream(f))
        except OSError as exc:
            raise RecordingError(f'cannot read recording {self.path}: {exc}') from None

    def decoded(self, message: RecordedMessage) -> Any:
        """``message`` decoded with mcap_ros2 (its ``message`` if already decoded); None, with a
        warning once per topic, where it cannot be."""
        if message.message is not None:
            return message.message
        channel = self._scanner.by_topic.get(message.topic)
        return self._scanner.decode_data(channel, message.data)

    def recording(self, messages: list) -> Recording:
        """A :class:`Recording` of what was read and ``messages``."""
        self.rec.messages = messages
        return self.rec


def metadata_crc(text: str) -> str:
    """The CRC32 of a metadata text (UTF-8), 8 hex digits (:data:`METADATA_CRC_KEY`)."""
    return f'{zlib.crc32(text.encode("utf-8")):08x}'


def iter_log_time_order(path: str | Path):
    """The raw messages (:class:`RecordedMessage`, ``message`` None) of a complete recording
    (footer, summary and chunk indexes: what :class:`RecordingStream` reports as
    ``has_summary`` and not ``truncated``) in log-time order, read chunk by chunk through its
    index by mcap's seeking reader: the memory is that of the chunks whose times overlap.
    RecordingError where the file has no chunk index."""
    from mcap.reader import SeekingReader
    file = _resolve(path)
    with open(file, 'rb') as f:
        reader = SeekingReader(f, validate_crcs=True)
        summary = reader.get_summary()
        if summary is None or not summary.chunk_indexes:
            raise RecordingError(f'{file} has no chunk index: read it as a stream')
        for schema, channel, msg in reader.iter_messages(log_time_order=True):
            yield RecordedMessage(channel.topic, schema.name if schema else '', msg.log_time,
                                  msg.publish_time, bytes(msg.data), None)


class _Scanner:
    """Linear walk over all records of one file, filling a :class:`Recording`'s description
    and yielding its messages."""

    def __init__(self, rec: Recording, decode: bool, salvage: bool = False) -> None:
        self.rec, self.decode, self.salvage = rec, decode, salvage
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.by_topic: dict[str, Channel] = {}
        self.counts: dict[str, int] = {}
        self.decoders = DecoderFactory()
        self.warned: set = set()
        self.ended = False  # Footer seen
        self.read = 0

    def run(self, stream: _StrictStream):
        """Errors raised while *parsing* records mean a cut-off or corrupt tail; a chunk whose
        CRC does not match is named and skipped (the chunks after it are read)."""
        # StreamReader only calls read(n) on a stream that is not a RawIOBase
        records = iter(StreamReader(cast(IO[bytes], stream), emit_chunks=True).records)
        self.n_chunks = 0
        self.chunk_starts: set = set()     # byte offsets of the chunks read in file order
        self.at: int | None = None          # byte offset of the chunk being read in order
        self._index: list | None = None
        self.orphans: list | None = []   # messages before their channel (damaged chunk)
        while True:
            start = stream.pos
            try:
                record = next(records)
            except StopIteration:
                break
            except EndOfFile:
                if not stream.clean_end and (yield from self._resume(start)):
                    break
                self._cut('is truncated: ' + ('no footer (recording was not closed)'
                                              if stream.clean_end else 'a record is cut off'))
                break
            except Exception as exc:  # corrupt bytes surface as struct/decompression errors
                if (yield from self._resume(start)):
                    break
                self._cut(f'is corrupt ({type(exc).__name__}: {exc})')
                break
            if isinstance(record, Chunk):
                self.chunk_starts.add(start)
                self.at = start
            yield from self._handle(record)
            self.at = None
        if not self.rec.truncated and not self.ended:
            self._cut('is truncated: no footer')
        orphans, self.orphans = self.orphans, None
        for msg in orphans or ():   # their channel came later, in the summary
            yield from self._add_message(msg)
        for channel in self.channels.values():
            self._add_topic(channel)

    def _resume(self, start: int):
        """After a record at byte ``start`` that does not parse: the chunks from there on
        through the file's chunk index (:mod:`railpad_sim.io.salvage`); False without one."""
        later = [c for c in self._chunk_index() if c[0] not in self.chunk_starts]
        if not later:
            return False
        self.rec.warnings.append(f'{self.rec.path}: the record at byte {start} is damaged; '
                                 f'{len(later)} chunk(s) not read before were read through '
                                 "the file's chunk index")
        with open(self.rec.path, 'rb') as f:
            for offset, length, compression in later:
                chunk = mcap_salvage.read_chunk(f, offset, length, compression)
                if chunk is None:
                    self.rec.damaged_chunks.append((self.n_chunks, 0, 0))
                    self.rec.warnings.append(f'{self.rec.path}: no chunk at byte {offset} '
                                             '(the chunk index says there is one)')
                    self.n_chunks += 1
                    continue
                yield from self._chunk(chunk)
        self.ended = self.rec.has_summary = True
        return True

    def _chunk_index(self) -> list:
        if self._index is None:
            self._index = mcap_salvage.chunk_index(self.rec.path) or []
        return self._index

    def _indexed_chunk(self, offset: int) -> Chunk | None:
        """The chunk at ``offset`` as the chunk index gives its length (None: not indexed)."""
        for start, length, compression in self._chunk_index():
            if start == offset:
                with open(self.rec.path, 'rb') as f:
                    return mcap_salvage.read_chunk(f, offset, length, compression)
        return None

    def _cut(self, what: str) -> None:
        self.rec.truncated = True
        self.rec.warnings.append(f'{self.rec.path} {what}; read '
                                 f'{self.read} messages before that point')

    def _warn_once(self, key: tuple, text: str) -> None:
        if key not in self.warned:
            self.warned.add(key)
            self.rec.warnings.append(text)

    def _chunk(self, chunk: Chunk):
        index = self.n_chunks
        self.n_chunks += 1
        try:
            try:
                inner = breakup_chunk(chunk, validate_crc=True)
            except Exception:       # its length fields damaged? as the chunk index has it
                again = self._indexed_chunk(self.at) if self.at is not None else None
                if again is None:
                    raise
                inner = breakup_chunk(again, validate_crc=True)
        except Exception as exc:    # a CRC mismatch, or bytes that no longer parse
            what = "CRC mismatch" if isinstance(exc, CRCValidationError) else \
                f"{type(exc).__name__}"
            self.rec.damaged_chunks.append((index, chunk.message_start_time,
                                            chunk.message_end_time))
            if self.salvage:
                yield from self._salvage(index, chunk, what)
                return
            self.rec.warnings.append(
                f"{self.rec.path}: chunk {index} is damaged ({what}): its messages, log times "
                f"{chunk.message_start_time} to {chunk.message_end_time} ns, are excluded")
            return
        for record in inner:
            yield from self._handle(record)

    def _salvage(self, index: int, chunk: Chunk, what: str):
        """A damaged chunk's messages that still decode (:func:`railpad_sim.io.salvage.chunk_records`)."""
        kept = total = 0
        for record in mcap_salvage.chunk_records(chunk):
            if not isinstance(record, Message):
                yield from self._handle(record)
                continue
            total += 1
            if self.decode_data(self.channels.get(record.channel_id), bytes(record.data)) \
                    is not None:
                kept += 1
                yield from self._add_message(record)
        self.rec.warnings.append(f"{self.rec.path}: chunk {index} is damaged ({what}): {kept} "
                                 f"of the {total} messages parsed in it decode and are kept")

    def _handle(self, record: Any):
        rec = self.rec
        if isinstance(record, Chunk):
            yield from self._chunk(record)
        elif isinstance(record, Message):
            yield from self._add_message(record)
        elif isinstance(record, Header):
            rec.profile, rec.library = record.profile, record.library
            if record.profile != 'ros2':
                rec.warnings.append(f'MCAP profile is {record.profile!r}, not ros2')
        elif isinstance(record, Schema):
            self.schemas[record.id] = record
        elif isinstance(record, Channel):
            self.channels[record.id] = record
            self.by_topic[record.topic] = record
        elif isinstance(record, Metadata):
            rec.mcap_metadata[record.name] = dict(record.metadata)
            if record.name == METADATA_NAME and METADATA_KEY in record.metadata:
                text, crc = record.metadata[METADATA_KEY], record.metadata.get(METADATA_CRC_KEY)
                rec.metadata_crc = 'absent' if crc is None else \
                    'ok' if crc == metadata_crc(text) else 'mismatch'
                if rec.metadata_crc == 'mismatch':
                    rec.warnings.append(f'metadata {METADATA_NAME!r} changed after it was '
                                        f'written: its CRC32 is {metadata_crc(text)}, the '
                                        f'file says {crc!r}')
                try:
                    rec.metadata = json.loads(record.metadata[METADATA_KEY])
                except ValueError as exc:
                    rec.warnings.append(f'metadata {METADATA_NAME!r} is not valid JSON: {exc}')
        elif isinstance(record, Footer):
            self.ended = True
            rec.has_summary = record.summary_start != 0

    def decode_data(self, channel: Channel | None, data: bytes) -> Any:
        if channel is None:
            return None
        schema = self.schemas.get(channel.schema_id)
        try:
            decoder = self.decoders.decoder_for(channel.message_encoding, schema)
            if decoder is None:
                raise RecordingError(f'encoding {channel.message_encoding!r} unsupported')
            return decoder(data)
        except Exception as exc:  # undecodable foreign data must not abort the read
            self._warn_once(('decode', channel.id),
                            f'cannot decode messages on {channel.topic}: {exc}')
            return None

    def _add_message(self, msg: Message):
        channel = self.channels.get(msg.channel_id)
        if channel is None and self.orphans is not None:
            self.orphans.append(msg)
            return
        if channel is None:
            self._warn_once(('channel', msg.channel_id),
                            f'messages on unknown channel {msg.channel_id} skipped')
            return
        schema = self.schemas.get(channel.schema_id)
        data = bytes(msg.data)
        decoded = self.decode_data(channel, data) if self.decode else None
        self.counts[channel.topic] = self.counts.get(channel.topic, 0) + 1
        self.read += 1
        yield RecordedMessage(channel.topic, schema.name if schema else '', msg.log_time,
                              msg.publish_time, data, decoded)

    def _add_topic(self, channel: Channel) -> None:
        schema = self.schemas.get(channel.schema_id)
        try:
            qos = parse_qos_yaml(channel.metadata.get('offered_qos_profiles', ''))
        except RecordingError as exc:
            self.rec.warnings.append(f'{channel.topic}: {exc}')
            qos = []
        text = schema.data.decode('utf-8', 'replace') if schema else ''
        self.rec.topics[channel.topic] = TopicInfo(
            channel.topic, schema.name if schema else '', qos,
            channel.metadata.get('topic_type_hash', ''), self.counts.get(channel.topic, 0),
            text)


def repair(path: str | Path, out: str | Path | None = None) -> Recording:
    """Rewrite a recording that has no footer or summary (a hard kill) or damaged chunks into
    a complete file (rebuilt summary, statistics and ``rosbag2`` metadata) that every MCAP
    reader accepts: every readable message, its topic, QoS and our metadata. ``out`` defaults
    to ``path`` itself, the original then kept as ``path`` + ``.orig`` (``.orig.1`` ... if
    that exists: :attr:`Recording.backup`). Returns what was read; RecordingError if nothing
    was readable."""
    src = _resolve(path)
    rec = read_recording(src, decode=False, salvage=True)
    if not rec.messages:
        raise RecordingError(f'{src}: no readable message: nothing to repair (the file is '
                             'left as it is)')
    if rec.metadata_crc == 'mismatch':      # a rewrite would give it a valid CRC
        raise RecordingError(f'{src}: its metadata changed after it was written (CRC '
                             'mismatch): not repaired (the file is left as it is)')
    dst = Path(out) if out is not None else src
    tmp = dst.with_name(dst.name + '.repairing')
    kept = {t for t, info in rec.topics.items() if info.msg_type}
    with McapRecorder(tmp, rec.metadata) as w:
        w.max_queued_bytes = 2**62           # not a live recording: nothing may be dropped
        for topic in kept:
            info = rec.topics[topic]
            w.add_topic(topic, info.msg_type, info.qos_profiles or None,
                        definition=info.definition or None, type_hash=info.type_hash)
        for m in rec.messages:
            if m.topic in kept:
                w.write_raw(m.topic, m.data, m.log_time_ns, m.publish_time_ns)
    if w.error is not None:
        raise RecordingError(f'cannot write {tmp}: {w.error}')
    if dst == src:
        rec.backup = _free_backup(src)
        os.replace(src, rec.backup)
    os.replace(tmp, dst)
    return rec


def _free_backup(src: Path) -> Path:
    """``FILE.orig``, or ``FILE.orig.1``, ``.2`` ... if that exists (a backup is never
    overwritten)."""
    candidate, k = src.with_name(src.name + '.orig'), 0
    while candidate.exists() or candidate.is_symlink():
        k += 1
        candidate = src.with_name(f'{src.name}.orig.{k}')
    return candidate
