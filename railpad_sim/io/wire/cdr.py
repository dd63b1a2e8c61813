"""CDR (little-endian, ROS 2's ``cdr`` encoding) of the std_msgs / geometry_msgs messages the
wire modules are built on, without rclpy: what ``rclpy.serialization.serialize_message`` gives
(padding zeroed), read back as numpy views of the bytes.

``std_msgs/msg/Float64MultiArray``: ``layout.dim`` (a sequence of ``label``, ``size``,
``stride``), ``layout.data_offset``, ``data`` (float64[]); ``geometry_msgs/msg/Vector3``: three
float64. A reader of messages that came another way (an rclpy message, an mcap_ros2 decoded
object, a dict) uses :func:`multiarray_fields`.
"""
from __future__ import annotations

import array
import struct
from typing import Any, NamedTuple

import numpy as np

#: encapsulation header: little-endian CDR
CDR_LE = b"\x00\x01\x00\x00"
_U32 = struct.Struct("<I")
_VECTOR3 = struct.Struct("<3d")


class Dim(NamedTuple):
    """One ``std_msgs/MultiArrayDimension``."""

    label: str
    size: int
    stride: int


class MultiArray(NamedTuple):
    """A decoded ``Float64MultiArray``: its layout and its data (float64 array, read-only view
    of the bytes when it came from CDR)."""

    dims: tuple
    data_offset: int
    data: np.ndarray


def multiarray_head(dims, data_offset: int, count: int) -> bytes:
    """The CDR bytes of a Float64MultiArray up to its first double (``count`` doubles)."""
    head = bytearray(CDR_LE)
    head += _U32.pack(len(dims))
    for d in dims:
        name = d.label.encode("utf-8") + b"\0"
        head += bytes(-(len(head) - 4) % 4)
        head += _U32.pack(len(name)) + name
        head += bytes(-(len(head) - 4) % 4)
        head += struct.pack("<II", d.size, d.stride)
    head += bytes(-(len(head) - 4) % 4)
    head += struct.pack("<II", data_offset, count)
    head += bytes(-(len(head) - 4) % 8)        # doubles align to 8 from the header's end
    return bytes(head)


def multiarray_to_cdr(dims, data, data_offset: int = 0) -> bytes:
    """CDR bytes of a Float64MultiArray with these ``dims`` (:class:`Dim`), ``data_offset``
    and ``data`` (float64)."""
    values = np.ascontiguousarray(data, dtype="<f8")
    return multiarray_head(dims, data_offset, values.size) + values.tobytes()


def multiarray_from_cdr(raw: bytes) -> MultiArray:
    """Read a Float64MultiArray from its CDR bytes; ValueError for bytes that are not a
    little-endian CDR Float64MultiArray."""
    try:
        if bytes(raw[:2]) != b"\x00\x01":
            raise ValueError("not a Float64MultiArray: not little-endian CDR")
        pos = 4

        def u32():
            nonlocal pos
            pos += -(pos - 4) % 4
            (value,) = _U32.unpack_from(raw, pos)
            pos += 4
            return value

        dims = []
        for _ in range(u32()):
            n = u32()
            if n == 0 or pos + n > len(raw):
                raise ValueError("not a Float64MultiArray: a label runs past the end")
            label = bytes(raw[pos:pos + n - 1]).decode("utf-8")
            pos += n
            size = u32()
            dims.append(Dim(label, size, u32()))
        offset = u32()
        count = u32()
        pos += -(pos - 4) % 8
        if pos + 8 * count > len(raw):
            raise ValueError(f"not a Float64MultiArray: {count} doubles run past the end")
        data = np.frombuffer(raw, dtype="<f8", count=count, offset=pos)
    except (struct.error, UnicodeDecodeError) as exc:
        raise ValueError(f"not a Float64MultiArray: {exc}") from None
    return MultiArray(tuple(dims), offset, data)


def _field(obj: Any, name: str) -> Any:
    return obj[name] if isinstance(obj, dict) else getattr(obj, name)


def multiarray_fields(msg: Any) -> MultiArray:
    """The layout and data of a Float64MultiArray given as an rclpy message, an mcap_ros2
    decoded object or a dict; ValueError if it is none of these."""
    try:
        layout = _field(msg, "layout")
        dims = tuple(Dim(str(_field(d, "label")), int(_field(d, "size")),
                         int(_field(d, "stride"))) for d in _field(layout, "dim"))
        offset = int(_field(layout, "data_offset"))
        data = np.asarray(_field(msg, "data"), dtype=float)
    except (AttributeError, KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"not a Float64MultiArray ({exc})") from None
    return MultiArray(dims, offset, data)


def multiarray_msg(dims, data, data_offset: int = 0):
    """An rclpy ``std_msgs/msg/Float64MultiArray`` (imports std_msgs when called)."""
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=d.label, size=d.size, stride=d.stride)
                      for d in dims]
    msg.layout.data_offset = int(data_offset)
    # an array.array('d') is taken as it is, where a list is checked element by element
    msg.data = array.array("d", np.ascontiguousarray(data, dtype=float).tobytes())
    return msg


def reshape(array_: MultiArray) -> np.ndarray:
    """The data as a generic reader takes it: ``data[data_offset:]`` reshaped by the dims'
    sizes (the std_msgs rule ``a(i, j, ...) = data[data_offset + stride[1] i + ...]`` for a
    dense layout); ValueError where the layout does not describe the data."""
    sizes = [d.size for d in array_.dims]
    body = array_.data[array_.data_offset:]
    if int(np.prod(sizes)) != body.size:
        raise ValueError(f"layout {[tuple(d) for d in array_.dims]} with data_offset "
                         f"{array_.data_offset} does not describe {array_.data.size} values")
    return body.reshape(sizes)


def vector3_to_cdr(x: float, y: float, z: float) -> bytes:
    """CDR bytes of a ``geometry_msgs/msg/Vector3``."""
    return CDR_LE + _VECTOR3.pack(float(x), float(y), float(z))


def vector3_from_cdr(raw: bytes) -> tuple:
    """``(x, y, z)`` of a Vector3's CDR bytes; ValueError otherwise."""
    if bytes(raw[:2]) != b"\x00\x01" or len(raw) < 4 + _VECTOR3.size:
        raise ValueError("not a geometry_msgs/msg/Vector3 (little-endian CDR)")
    return _VECTOR3.unpack_from(raw, 4)


def vector3_fields(msg: Any) -> tuple:
    """``(x, y, z)`` of a Vector3 message, decoded object or dict; ValueError otherwise."""
    try:
        return tuple(float(_field(msg, k)) for k in ("x", "y", "z"))
    except (AttributeError, KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"not a geometry_msgs/msg/Vector3 ({exc})") from None
