"""One pass over a recording: each message decoded once and handed to the analysers that take it.

A decoder is plugged in per layout (as foxglove's mcap reader plugs decoder factories in per
schema): every railpad_sim stream is a ``std_msgs/msg/Float64MultiArray`` or a
``geometry_msgs/msg/Vector3`` whose layout the topic names (``<ns>/load_point/samples`` ...), so
a :class:`Decoder` is found by the topic's suffix and reads the CDR bytes with its wire module
(else mcap_ros2's decoding of another encoding). An analyser (:class:`Analyser`) names the
kinds it takes; a message no analyser takes is not decoded at all. A message that does not
decode is counted per topic with the reason (``read_once``'s return value) and given to none.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable
from typing import Any, Protocol

from railpad_sim.analysis.decode import decode, namespace_of
from railpad_sim.io.wire import command as wire_command
from railpad_sim.io.wire import results as wire_results
from railpad_sim.io.wire import samples as wire_samples
from railpad_sim.io.wire import transfer as wire_transfer
from railpad_sim.io.wire import wheels as wire_wheels

SAMPLES, TRANSFER, WHEELS = "samples", "transfer", "wheels"
RESULTS, TRANSFER_RESULTS, COMMAND = "results", "transfer_results", "command"


@dataclasses.dataclass(frozen=True)
class Decoder:
    """The reader of one layout: ``kind`` (what analysers ask for), the topic ``suffix``
    after ``<ns>/``, its wire module's readers and, optionally, the reason to report instead
    of the reader's error."""

    kind: str
    suffix: str
    from_cdr: Callable[[bytes], Any]
    from_msg: Callable[[Any], Any]
    reason: str | None = None


#: every layout a railpad_sim recording carries, in the order topics are matched
DECODERS: tuple[Decoder, ...] = (
    Decoder(SAMPLES, wire_samples.TOPIC, wire_samples.from_cdr, wire_samples.from_msg),
    Decoder(TRANSFER, wire_transfer.TOPIC, wire_transfer.from_cdr, wire_transfer.from_msg),
    Decoder(WHEELS, wire_wheels.SAMPLES_TOPIC, wire_wheels.samples_from_cdr,
            wire_wheels.samples_from_msg),
    Decoder(RESULTS, wire_results.TOPIC, wire_results.from_cdr, wire_results.from_msg),
    Decoder(TRANSFER_RESULTS, wire_results.TRANSFER.topic, wire_results.TRANSFER.from_cdr,
            wire_results.TRANSFER.from_msg),
    Decoder(COMMAND, wire_command.TOPIC, wire_command.from_cdr, wire_command.from_msg,
            reason="not a geometry_msgs/msg/Vector3"),
)


class Analyser(Protocol):
    """Takes decoded messages of the ``kinds`` it names, in file order."""

    kinds: frozenset[str]

    def take(self, kind: str, ns: str, value: Any, stream: Any) -> None:
        """``value`` decoded from a message on ``<ns>/<suffix>`` of ``stream`` (a
        :class:`~railpad_sim.io.recording_reader.RecordingStream`, for its metadata and its
        damaged chunks so far)."""


def match(topic: str, decoders: Iterable[Decoder] = DECODERS) -> tuple[Decoder, str] | None:
    """(decoder, namespace) of ``topic``, or None for a topic of no known layout."""
    for d in decoders:
        ns = namespace_of(topic, d.suffix)
        if ns is not None:
            return d, ns
    return None


def read_once(stream, analysers: list) -> dict[str, list]:
    """Read ``stream`` once, handing every decoded message to the analysers that take its
    kind. Returns ``{topic: [messages that did not decode, the reason]}``."""
    bad: dict[str, list] = {}
    found: dict[str, tuple[Decoder, str, list] | None] = {}
    for m in stream:
        hit = found.get(m.topic, ())
        if hit == ():
            got = match(m.topic)
            hit = found[m.topic] = None if got is None else (
                got[0], got[1], [a for a in analysers if got[0].kind in a.kinds])
        if not hit or not hit[2]:
            continue
        decoder, ns, takers = hit
        try:
            value = decode(stream, m, decoder.from_cdr, decoder.from_msg)
        except ValueError as exc:
            bad.setdefault(m.topic, [0, decoder.reason or str(exc)])[0] += 1
            continue
        for a in takers:
            a.take(decoder.kind, ns, value, stream)
    return bad
