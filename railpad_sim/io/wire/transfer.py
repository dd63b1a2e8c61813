"""Transfer sample batch, ``std_msgs/msg/Float64MultiArray`` on ``<ns>/transfer/samples``: the
total rail displacement at positions along the rail besides the load point, step by step (a
track_node with ``publish.decay_positions``), batched and lossless as the load-point samples
(:mod:`.samples`: same steps, reliable, the same gap check; a shorter queue, :data:`QOS_DEPTH`).

Layout, by the std_msgs rules (``data[data_offset:]`` reshaped by the dims' sizes is the
``step x position`` array):

- ``layout.data_offset`` = 6 + m: the load-point header (:data:`.samples.HEADER_FIELDS`:
  ``first_step``, ``dt_s``, ``load_start_step``, ``static_load_N``, ``amplitude_N``,
  ``frequency_Hz``), then the m positions ``x_m`` (m from the load point along the rail);
- ``layout.dim[0]``: label ``step``, size n, stride n m; ``layout.dim[1]``: label
  ``position``, size m, stride m;
- ``data[6 + m + i m + j]``: the total rail displacement (m) at position j after step
  ``first_step + i`` (simulated time ``(first_step + i) dt_s``).
"""
from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from railpad_sim.io.wire.cdr import (
    Dim,
    MultiArray,
    multiarray_fields,
    multiarray_from_cdr,
    multiarray_msg,
    multiarray_to_cdr,
)
from railpad_sim.io.wire.command import LoadCommand
from railpad_sim.io.wire.samples import HEADER_FIELDS, header_values, parse_header

TOPIC = "transfer/samples"
MSG_TYPE = "std_msgs/msg/Float64MultiArray"
#: most batches the stream's reliable queue holds (the publisher's and the sweep's): a batch is
#: m times a load-point batch (28 positions x 2000 steps x 8 B = 450 kB), so its history is kept
#: shorter than ``publish.qos_depth``; a subscriber that falls further behind loses the oldest
#: (the gap check tells)
QOS_DEPTH = 100
DIM_LABELS = ("step", "position")
_H = len(HEADER_FIELDS)


@dataclasses.dataclass(frozen=True)
class TransferBatch:
    """Rail displacement samples ``displacement_m[step, position]`` (m) of consecutive steps at
    ``x_m`` (m from the load point), under ``command`` (see the module docstring)."""

    first_step: int
    dt_s: float
    load_start_step: int
    command: LoadCommand
    x_m: np.ndarray
    displacement_m: np.ndarray

    def header(self) -> list:
        """The load-point batch's header, field for field."""
        return header_values(self)

    @property
    def steps(self) -> np.ndarray:
        return self.first_step + np.arange(self.displacement_m.shape[0])

    @property
    def last_step(self) -> int:
        return self.first_step + int(self.displacement_m.shape[0]) - 1


def _parts(batch: TransferBatch) -> tuple:
    x = np.asarray(batch.x_m, dtype=float).ravel()
    y = np.asarray(batch.displacement_m, dtype=float).reshape(-1, x.size)
    n, m = y.shape
    return (Dim(DIM_LABELS[0], n, n * m), Dim(DIM_LABELS[1], m, m)), \
        np.concatenate([batch.header(), x, y.ravel()]), _H + m


def to_cdr(batch: TransferBatch) -> bytes:
    """The CDR bytes of :func:`to_msg` (a raw publish, a recording)."""
    dims, data, offset = _parts(batch)
    return multiarray_to_cdr(dims, data, offset)


def to_msg(batch: TransferBatch):
    """An rclpy ``std_msgs/msg/Float64MultiArray`` (imports std_msgs when called)."""
    return multiarray_msg(*_parts(batch))


def from_cdr(raw: bytes) -> TransferBatch:
    """A batch from its CDR bytes; ValueError for anything else."""
    return _from_array(multiarray_from_cdr(raw))


def from_msg(msg: Any) -> TransferBatch:
    """A batch from a Float64MultiArray message, decoded object or dict; ValueError otherwise."""
    return _from_array(multiarray_fields(msg))


def _from_array(array: MultiArray) -> TransferBatch:
    dims, data = array.dims, array.data
    if not (len(dims) == 2 and tuple(d.label for d in dims) == DIM_LABELS
            and array.data_offset == _H + dims[1].size and dims[1].size > 0
            and data.size == array.data_offset + dims[0].size * dims[1].size):
        raise ValueError(f"not a transfer sample batch: layout "
                         f"{[(d.label, d.size) for d in dims]}, data_offset {array.data_offset}, "
                         f"{data.size} values (data_offset {_H} + m, [step(n), position(m)])")
    first, dt, start, command = parse_header(data, "transfer sample batch")
    m = dims[1].size
    return TransferBatch(first_step=first, dt_s=dt, load_start_step=start, command=command,
                         x_m=data[_H:_H + m],
                         displacement_m=data[_H + m:].reshape(dims[0].size, m))
