"""Reading a ROS 2 MCAP recording as a stream, without rclpy: its topics, messages and
metadata (CRC checked), damaged chunks salvaged; ``repair``."""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, cast

from mcap.exceptions import EndOfFile
from mcap.records import Channel, Chunk, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import CRCValidationError, StreamReader, breakup_chunk
from mcap_ros2.decoder import DecoderFactory

from railpad_sim.io import salvage as mcap_salvage
from railpad_sim.io.recording import McapRecorder
from railpad_sim.io.ros2_types import (
    DEFAULT_QOS,
    MCAP_MAGIC,
    METADATA_CRC_KEY,
    METADATA_KEY,
    METADATA_NAME,
    RecordingError,
    metadata_crc,
    parse_qos_yaml,
)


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
        """A damaged chunk's messages that still decode
        (:func:`railpad_sim.io.salvage.chunk_records`)."""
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
