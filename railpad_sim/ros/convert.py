"""Pure conversions between railpad_sim quantities and std_msgs / geometry_msgs messages.

No node, no executor: these functions build and read message objects only, so they are tested
without DDS and shared by every node.

Load command, ``geometry_msgs/msg/Vector3`` on ``load_command``:
    x = static load P0 (N, downwards positive), y = harmonic amplitude P1 (N),
    z = harmonic frequency f0 (Hz, >= 0; 0 = no harmonic part).

Load-point samples, ``std_msgs/msg/Float64MultiArray`` on ``load_point/samples``:
    ``layout.dim[0]`` label ``meta`` (size 6): ``first_step``, ``dt_s``, ``load_start_step``,
    ``static_load_N``, ``amplitude_N``, ``frequency_Hz``;
    ``layout.dim[1]`` label ``displacement_m`` (size n): total load-point displacement (m) after
    steps ``first_step, first_step + 1, ...``. Sample i is at simulated time
    ``(first_step + i) * dt_s``; the load then is ``P0 + P1 sin(2 pi f0 (first_step + i -
    load_start_step) dt_s)``.
"""
from __future__ import annotations

import array
import dataclasses
import struct

import numpy as np
from geometry_msgs.msg import Vector3
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from ..layouts import META_FIELDS, RESULT_FIELDS  # noqa: F401  (re-exported)
from ..simulation import LoadCommand



def command_to_msg(cmd: LoadCommand) -> Vector3:
    return Vector3(x=float(cmd.static_load_N), y=float(cmd.amplitude_N), z=float(cmd.frequency_Hz))


def msg_to_command(msg: Vector3) -> LoadCommand:
    return LoadCommand(static_load_N=msg.x, amplitude_N=msg.y, frequency_Hz=msg.z)


def array_msg(label: str, values, unit_label: str | None = None) -> Float64MultiArray:
    """A one-dimensional Float64MultiArray with a labelled dimension."""
    data = np.ascontiguousarray(values, dtype=float)
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=unit_label or label, size=data.size,
                                          stride=data.size)]
    msg.data = _doubles(data)
    return msg


def _doubles(values: np.ndarray) -> array.array:
    """``float64[]`` field value: an ``array.array('d')`` is taken as it is, where a list is
    checked element by element by the message class."""
    return array.array("d", np.ascontiguousarray(values, dtype=float).tobytes())


@dataclasses.dataclass(frozen=True)
class SampleBatch:
    """Load-point displacement samples of consecutive steps (see module docstring)."""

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


def batch_to_msg(batch: SampleBatch) -> Float64MultiArray:
    n = int(batch.displacement_m.size)
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label="meta", size=len(META_FIELDS), stride=6 + n),
                      MultiArrayDimension(label="displacement_m", size=n, stride=n)]
    c = batch.command
    head = [float(batch.first_step), batch.dt_s, float(batch.load_start_step),
            c.static_load_N, c.amplitude_N, c.frequency_Hz]
    msg.data = _doubles(np.concatenate([head, np.asarray(batch.displacement_m, dtype=float)]))
    return msg


def msg_to_batch(msg) -> SampleBatch:
    """Read a batch from a Float64MultiArray (or any object with ``layout`` and ``data``)."""
    dims = list(msg.layout.dim)
    if len(dims) != 2 or dims[0].label != "meta" or dims[0].size != len(META_FIELDS):
        raise ValueError("not a load-point sample batch: layout must be [meta(6), displacement_m]")
    data = np.asarray(msg.data, dtype=float)
    n = int(dims[1].size)
    if data.size != len(META_FIELDS) + n:
        raise ValueError(f"sample batch holds {data.size} values, layout says {6 + n}")
    first, dt, start, p0, p1, f0 = data[:6]
    return SampleBatch(first_step=int(first), dt_s=float(dt), load_start_step=int(start),
                       command=LoadCommand(float(p0), float(p1), float(f0)),
                       displacement_m=data[6:])


#: the CDR of a sample batch's layout as track_node writes it (labels "meta" and
#: "displacement_m"; strides and data_offset are read past, as by the general parser), from
#: the encapsulation header's end to the first double:
#: ndims, then per dimension the label's length, label, padding, size and stride, then
#: data_offset, count and the padding that aligns the doubles
_BATCH_HEAD = struct.Struct("<II5s3xIII15sxIIII4x")
_BATCH_DATA = 4 + _BATCH_HEAD.size


def batch_from_cdr(raw: bytes) -> SampleBatch:
    """Read a batch straight from the CDR bytes of its Float64MultiArray (a ``raw=True``
    subscription): the layout's few fields, then the samples as a numpy view of the bytes. The
    same result as :func:`msg_to_batch` of the deserialised message, without building the
    message. Raises ValueError for bytes that are not a little-endian CDR sample batch."""
    if raw[:2] == b"\x00\x01" and len(raw) >= _BATCH_DATA:     # the usual layout: one unpack
        nd, n0, l0, s0, _, n1, l1, s1, _, _, count = _BATCH_HEAD.unpack_from(raw, 4)
        if (nd, n0, l0, s0, n1, l1) == (2, 5, b"meta\0", 6, 15, b"displacement_m\0") and \
                count == 6 + s1 and len(raw) >= _BATCH_DATA + 8 * count:
            data = np.frombuffer(raw, dtype="<f8", count=count, offset=_BATCH_DATA)
            first, dt, start, p0, p1, f0 = data[:6].tolist()
            return SampleBatch(first_step=int(first), dt_s=dt, load_start_step=int(start),
                               command=LoadCommand(p0, p1, f0), displacement_m=data[6:])
    try:
        if raw[:2] != b"\x00\x01":            # CDR_LE encapsulation
            raise ValueError("not little-endian CDR")
        pos = 4

        def u32():
            nonlocal pos
            pos += -(pos - 4) % 4
            (value,) = struct.unpack_from("<I", raw, pos)
            pos += 4
            return value

        dims = []
        for _ in range(u32()):
            n = u32()
            label = bytes(raw[pos:pos + n - 1]).decode("utf-8")
            pos += n
            size = u32()
            u32()                              # stride
            dims.append((label, size))
        u32()                                  # data_offset
        count = u32()
        pos += -(pos - 4) % 8
        data = np.frombuffer(raw, dtype="<f8", count=count, offset=pos)
    except (struct.error, ValueError, UnicodeDecodeError) as exc:
        raise ValueError(f"not a load-point sample batch: {exc}") from None
    if len(dims) != 2 or dims[0] != ("meta", len(META_FIELDS)):
        raise ValueError("not a load-point sample batch: layout must be [meta(6), displacement_m]")
    if count != len(META_FIELDS) + dims[1][1]:
        raise ValueError(f"sample batch holds {count} values, layout says {6 + dims[1][1]}")
    first, dt, start, p0, p1, f0 = data[:6].tolist()
    return SampleBatch(first_step=int(first), dt_s=dt, load_start_step=int(start),
                       command=LoadCommand(p0, p1, f0), displacement_m=data[6:])


_CDR_LE = b"\x00\x01\x00\x00"               # encapsulation header: little-endian CDR
_VECTOR3 = struct.Struct("<3d")


def command_to_cdr(cmd: LoadCommand) -> bytes:
    """The CDR bytes (little-endian) of :func:`command_to_msg`'s Vector3, for a ``raw``
    publish: what ``serialize_message`` gives, without building the message."""
    return _CDR_LE + _VECTOR3.pack(float(cmd.static_load_N), float(cmd.amplitude_N),
                                   float(cmd.frequency_Hz))


def array_cdr(label: str, values) -> bytes:
    """The CDR bytes (little-endian) of :func:`array_msg`'s one-dimensional Float64MultiArray:
    what ``serialize_message`` gives (its padding zeroed), without building the message."""
    data = np.ascontiguousarray(values, dtype="<f8")
    name = label.encode("utf-8") + b"\0"
    head = bytearray(_CDR_LE)
    head += struct.pack("<II", 1, len(name)) + name
    head += bytes(-(len(head) - 4) % 4)
    head += struct.pack("<IIII", data.size, data.size, 0, data.size)
    head += bytes(-(len(head) - 4) % 8)      # doubles align to 8 from the header's end
    return bytes(head) + data.tobytes()


def _result_values(values) -> list:
    """The :data:`RESULT_FIELDS` of a mapping (or sequence) as floats, ``settled`` 1.0 / 0.0."""
    if isinstance(values, dict):
        values = [values[k] for k in RESULT_FIELDS]
    data = [float(v) for v in values]
    if len(data) != len(RESULT_FIELDS):
        raise ValueError(f"a result holds {len(RESULT_FIELDS)} values, got {len(data)}")
    return data


def result_to_msg(values) -> Float64MultiArray:
    """One ``sweep/results`` message from a mapping (or sequence) of :data:`RESULT_FIELDS`;
    ``settled`` as 1.0 / 0.0."""
    return array_msg("result", _result_values(values))


def result_to_cdr(values) -> bytes:
    """:func:`result_to_msg`, serialised (CDR bytes for a ``raw`` publish)."""
    return array_cdr("result", _result_values(values))


def msg_to_result(msg) -> dict:
    """``{field: value}`` of a ``sweep/results`` message (or any object with ``layout``/``data``);
    ``settled`` comes back as a bool."""
    dims = list(msg.layout.dim)
    data = [float(v) for v in msg.data]
    if len(dims) != 1 or dims[0].label != "result" or len(data) != len(RESULT_FIELDS):
        raise ValueError(f"not a sweep result: layout must be [result({len(RESULT_FIELDS)})]")
    out = dict(zip(RESULT_FIELDS, data))
    out["settled"] = bool(out["settled"])
    return out
