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
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from mcap.writer import CompressionType, Writer

from railpad_sim.io.private_api import mcap_serializer
from railpad_sim.io.ros2_types import (
    LIBRARY,
    METADATA_CRC_KEY,
    METADATA_KEY,
    METADATA_NAME,
    TYPE_HASHES,
    RecordingError,
    canonical_type,
    message_definition,
    metadata_crc,
    normalize_qos,
    qos_to_yaml,
)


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
