"""What a damaged recording still holds (used by :mod:`railpad_sim.io.recording`'s reader).

- A chunk whose header is damaged (its length fields) stops a linear read: the chunks from it
  on are found through the file's chunk index (the summary), each read by the index's offset
  and length (:func:`chunk_index`, :func:`read_chunk`), as a seeking MCAP reader does.
- A chunk whose CRC does not match: its records parsed without the CRC, up to the first that
  does not parse (:func:`chunk_records`); the caller keeps the messages that decode.
"""
from __future__ import annotations

import struct
from pathlib import Path
from typing import Any

from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import get_chunk_data_stream

#: opcode, record length, start, end, uncompressed size (8 each but the opcode), CRC,
#: compression string length
_FIXED = 1 + 8 + 8 + 8 + 8 + 4 + 4


def chunk_index(path: str | Path) -> list | None:
    """``(offset, length, compression)`` of every chunk of the file's summary, in file order;
    None when the file has no readable summary or no chunk index."""
    from mcap.reader import SeekingReader
    try:
        with open(path, "rb") as f:
            summary = SeekingReader(f, validate_crcs=False).get_summary()
    except Exception:       # noqa: BLE001 - no footer or summary: nothing to go by
        return None
    if summary is None or not summary.chunk_indexes:
        return None
    return sorted((int(c.chunk_start_offset), int(c.chunk_length), c.compression)
                  for c in summary.chunk_indexes)


def read_chunk(f: Any, offset: int, length: int, compression: str) -> Chunk | None:
    """The chunk record at ``offset`` (bytes) of ``length`` bytes and ``compression`` (from
    the chunk index), its own length fields not trusted: its data is the rest of those bytes.
    None if the bytes there are no chunk."""
    f.seek(offset)
    raw = f.read(length)
    p = _FIXED + len(compression.encode("utf-8"))
    if len(raw) < p + 8 or raw[0] != Opcode.CHUNK:
        return None
    start, end, size = struct.unpack_from("<QQQ", raw, 9)
    (crc,) = struct.unpack_from("<I", raw, 33)
    return Chunk(compression=compression, data=raw[p + 8:], message_start_time=start,
                 message_end_time=end, uncompressed_crc=crc, uncompressed_size=size)


def chunk_records(chunk: Chunk) -> list:
    """The schema, channel and message records of a chunk, its CRC not checked, up to the
    first record that does not parse."""
    try:
        stream, total = get_chunk_data_stream(chunk, validate_crc=False)
    except Exception:       # noqa: BLE001 - data that does not decompress: nothing
        return []
    out: list = []
    try:
        while stream.count < total:
            opcode, length = stream.read1(), stream.read8()
            if length > total - stream.count:
                break
            if opcode == Opcode.CHANNEL:
                out.append(Channel.read(stream))
            elif opcode == Opcode.MESSAGE:
                out.append(Message.read(stream, length))
            elif opcode == Opcode.SCHEMA:
                out.append(Schema.read(stream))
            else:
                stream.read(length)
    except Exception:       # noqa: BLE001 - the first record that does not parse: the end
        pass
    return out
