"""Load-point sample batch, ``std_msgs/msg/Float64MultiArray`` on ``<ns>/load_point/samples``.

Layout (version :data:`LAYOUT_VERSION`), as std_msgs defines it, so that a generic reader's
``data[data_offset:].reshape(dim sizes)`` is the displacement series:

- ``layout.data_offset`` = 6: the header, :data:`HEADER_FIELDS` in this order: ``first_step``,
  ``dt_s`` (s), ``load_start_step``, ``static_load_N``, ``amplitude_N``, ``frequency_Hz``
  (the load command in force);
- ``layout.dim[0]``: label ``displacement_m``, size n, stride n;
- ``data[6 + i]``: the total load-point displacement (m) after step ``first_step + i``, at
  simulated time ``(first_step + i) dt_s``; the load then is ``P0 + P1 sin(2 pi f0 (first_step
  + i - load_start_step) dt_s)``.

Version 1 (recordings made before) declared ``[meta(6, stride 6 + n), displacement_m(n)]``
with data_offset 0; :func:`from_cdr` and :func:`from_msg` read both.

A receiver checks the step numbers of consecutive batches with :class:`GapCheck`: the
stream is reliable with a bounded queue (``depth`` batches), so a subscriber slower than the
publisher for longer than the queue lasts loses the oldest batches; the gap in the step
numbers is how it learns.
"""
from __future__ import annotations

import dataclasses
import math
import struct
from collections.abc import Hashable
from typing import Any, NamedTuple, Protocol

import numpy as np

from railpad_sim.io.wire.cdr import (
    Dim,
    MultiArray,
    multiarray_fields,
    multiarray_from_cdr,
    multiarray_head,
    multiarray_msg,
)
from railpad_sim.io.wire.command import LoadCommand

TOPIC = "load_point/samples"
MSG_TYPE = "std_msgs/msg/Float64MultiArray"
#: the layout this package writes
LAYOUT_VERSION = 2
#: the header values before the samples (``layout.data_offset`` of them)
HEADER_FIELDS = ("first_step", "dt_s", "load_start_step", "static_load_N", "amplitude_N",
                 "frequency_Hz")
LABEL = "displacement_m"
_H = len(HEADER_FIELDS)


@dataclasses.dataclass(frozen=True)
class SampleBatch:
    """Load-point displacement samples of consecutive steps (see the module docstring)."""

    first_step: int
    dt_s: float
    load_start_step: int
    command: LoadCommand
    displacement_m: np.ndarray

    @property
    def steps(self) -> np.ndarray:
        return self.first_step + np.arange(self.displacement_m.size)

    @property
    def t_s(self) -> np.ndarray:
        return self.steps * self.dt_s

    @property
    def last_step(self) -> int:
        return self.first_step + int(self.displacement_m.size) - 1

    @property
    def static_load_N(self) -> float:
        return self.command.static_load_N

    @property
    def amplitude_N(self) -> float:
        return self.command.amplitude_N

    @property
    def frequency_Hz(self) -> float:
        return self.command.frequency_Hz

    def header(self) -> list:
        return header_values(self)


def header_values(batch) -> list:
    """The :data:`HEADER_FIELDS` of a batch (``first_step``, ``dt_s``, ``load_start_step``,
    ``command``) as floats: the header of a load-point and of a transfer batch."""
    c = batch.command
    return [float(batch.first_step), float(batch.dt_s), float(batch.load_start_step),
            float(c.static_load_N), float(c.amplitude_N), float(c.frequency_Hz)]


def _dims(n: int) -> tuple:
    return (Dim(LABEL, n, n),)


def to_cdr(batch: SampleBatch) -> bytes:
    """The CDR bytes of :func:`to_msg` (a raw publish, a recording)."""
    y = np.ascontiguousarray(batch.displacement_m, dtype="<f8")
    return (multiarray_head(_dims(y.size), _H, _H + y.size)
            + struct.pack(f"<{_H}d", *batch.header()) + y.tobytes())


def to_msg(batch: SampleBatch):
    """An rclpy ``std_msgs/msg/Float64MultiArray`` (imports std_msgs when called)."""
    y = np.asarray(batch.displacement_m, dtype=float)
    return multiarray_msg(_dims(y.size), np.concatenate([batch.header(), y]), _H)


# the head of a version-2 batch up to its dimension's size: one unpack on the usual path
_PREFIX = multiarray_head(_dims(0), 0, 0)[:-16]
_REST = struct.Struct("<IIII")


def from_cdr(raw: bytes) -> SampleBatch:
    """A batch from the CDR bytes of its Float64MultiArray (a ``raw=True`` subscription, a
    recording): the samples are a read-only numpy view of the bytes. Reads layout versions 2
    and 1; ValueError for anything else."""
    if bytes(raw[:len(_PREFIX)]) == _PREFIX and len(raw) >= len(_PREFIX) + 16:
        size, stride, offset, count = _REST.unpack_from(raw, len(_PREFIX))
        start = len(_PREFIX) + 16
        if offset == _H and count == _H + size and len(raw) >= start + 8 * count:
            return _batch(np.frombuffer(raw, dtype="<f8", count=count, offset=start))
    return _from_array(multiarray_from_cdr(raw))


def from_msg(msg: Any) -> SampleBatch:
    """A batch from a Float64MultiArray message, decoded object or dict (versions 2 and 1);
    ValueError otherwise."""
    return _from_array(multiarray_fields(msg))


def layout_version(array: MultiArray) -> int | None:
    """2 or 1 for a sample batch of that layout, None for anything else."""
    dims = array.dims
    if len(dims) == 1 and dims[0].label == LABEL and array.data_offset == _H \
            and array.data.size == _H + dims[0].size:
        return 2
    if len(dims) == 2 and dims[0].label == "meta" and dims[0].size == _H \
            and dims[1].label == LABEL and array.data_offset == 0 \
            and array.data.size == _H + dims[1].size:
        return 1
    return None


def _from_array(array: MultiArray) -> SampleBatch:
    if layout_version(array) is None:
        got = [(d.label, d.size) for d in array.dims]
        raise ValueError(f"not a load-point sample batch: layout {got}, data_offset "
                         f"{array.data_offset}, {array.data.size} values (version 2 is "
                         f"data_offset {_H} + [{LABEL}(n)], version 1 [meta({_H}), {LABEL}(n)])")
    return _batch(array.data)


def parse_header(data: np.ndarray, what: str = "load-point sample batch") -> tuple:
    """``(first_step, dt_s, load_start_step, command)`` of the :data:`HEADER_FIELDS` at the
    start of ``data``; ValueError unless finite with ``dt_s > 0``."""
    first, dt, start, p0, p1, f0 = data[:_H].tolist()
    if not (all(math.isfinite(v) for v in (first, dt, start, p0, p1, f0)) and dt > 0):
        raise ValueError(f"not a {what}: header {data[:_H].tolist()} (finite values, dt_s > 0)")
    return int(round(first)), dt, int(round(start)), LoadCommand(p0, p1, f0)


def _batch(data: np.ndarray) -> SampleBatch:
    first, dt, start, command = parse_header(data)
    return SampleBatch(first_step=first, dt_s=dt, load_start_step=start, command=command,
                       displacement_m=data[_H:])


# ----------------------------------------------------------------------------- gaps


class Gap(NamedTuple):
    """A break in one stream's step numbers: ``expected`` was the next step, ``first_step``
    came. ``missing`` > 0: that many samples never arrived (a slow subscriber's queue
    overflowed, or the recording lost them); < 0: the steps went back (the track node was
    reset or restarted, or a batch came twice)."""

    stream: Hashable
    expected: int
    first_step: int

    @property
    def missing(self) -> int:
        return self.first_step - self.expected

    def describe(self) -> str:
        if self.missing > 0:
            return (f"{self.stream}: {self.missing} sample(s) lost (steps {self.expected}.."
                    f"{self.first_step - 1} never arrived)")
        return (f"{self.stream}: steps start again at {self.first_step} (expected "
                f"{self.expected}: the track node was reset or restarted)")


class Stepped(Protocol):
    """A step-numbered batch (a :class:`SampleBatch`, a wheel-pass batch)."""

    @property
    def first_step(self) -> int: ...

    @property
    def last_step(self) -> int: ...


def step_gap(last_step: int | None, batch: Stepped) -> int:
    """Steps missing between a batch that ended at ``last_step`` and ``batch`` (0: they follow
    on; negative: the steps went back); 0 for the first batch (``last_step`` None)."""
    return 0 if last_step is None else batch.first_step - (last_step + 1)


class GapCheck:
    """Step continuity of any number of step-numbered streams (one per topic or per wheel pass,
    say: any :class:`Stepped` batches), for every receiver: :meth:`add` each batch as it
    arrives; a :class:`Gap` comes back where its steps do not follow on from the stream's
    previous batch. ``lost`` counts the missing samples,
    ``restarts`` the times the steps went back."""

    def __init__(self) -> None:
        self.last: dict = {}
        self.lost = 0
        self.restarts = 0
        self.gaps = 0

    def add(self, stream: Hashable, batch: Stepped) -> Gap | None:
        last = self.last.get(stream)
        self.last[stream] = batch.last_step
        if last is None:
            return None
        jump = step_gap(last, batch)
        if jump == 0:
            return None
        if jump > 0:
            self.lost += jump
            self.gaps += 1
        else:
            self.restarts += 1
        return Gap(stream, last + 1, batch.first_step)
