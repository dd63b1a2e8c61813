"""Labelled one-dimensional arrays, ``std_msgs/msg/Float64MultiArray``: the track node's
``rail/node_positions`` (``node_x_m``), ``pads/positions`` (``pad_x_m``), ``rail/displacement``
(``node_displacement_m``) and ``pads/force`` (``pad_force_N``). ``layout.dim[0]`` carries the
label (quantity and unit), size = stride = ``len(data)``, data_offset 0.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from railpad_sim.io.wire.cdr import (
    Dim,
    multiarray_fields,
    multiarray_from_cdr,
    multiarray_msg,
    multiarray_to_cdr,
)

MSG_TYPE = "std_msgs/msg/Float64MultiArray"


def _dims(label: str, n: int) -> tuple:
    return (Dim(label, n, n),)


def to_cdr(label: str, values) -> bytes:
    """CDR bytes of :func:`to_msg`."""
    data = np.ascontiguousarray(values, dtype=float)
    return multiarray_to_cdr(_dims(label, data.size), data)


def to_msg(label: str, values):
    """An rclpy ``std_msgs/msg/Float64MultiArray`` (imports std_msgs when called)."""
    data = np.ascontiguousarray(values, dtype=float)
    return multiarray_msg(_dims(label, data.size), data)


def from_cdr(raw: bytes) -> tuple:
    """``(label, values)`` of a one-dimensional array's CDR bytes; ValueError otherwise."""
    return _one(multiarray_from_cdr(raw))


def from_msg(msg: Any) -> tuple:
    """``(label, values)`` of a one-dimensional array message; ValueError otherwise."""
    return _one(multiarray_fields(msg))


def _one(array) -> tuple:
    if len(array.dims) != 1 or array.data_offset != 0 or array.dims[0].size != array.data.size:
        raise ValueError(f"not a labelled one-dimensional array: layout "
                         f"{[(d.label, d.size) for d in array.dims]}, {array.data.size} values")
    return array.dims[0].label, array.data
