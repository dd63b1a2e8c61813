"""Sweep point result, ``std_msgs/msg/Float64MultiArray`` on ``/sweep/results`` (one point a
message).

Layout (version 2): ``layout.dim[0]`` of size and stride 8, labelled with the field names
joined by commas (:data:`LABEL`), data_offset 0; ``data`` the :data:`FIELDS` in that order,
``settled`` as 1.0 / 0.0. Version 1 labelled the dimension ``result``; both are read.
"""
from __future__ import annotations

from typing import Any

from .cdr import (
    Dim,
    MultiArray,
    multiarray_fields,
    multiarray_from_cdr,
    multiarray_msg,
    multiarray_to_cdr,
)

TOPIC = "sweep/results"
MSG_TYPE = "std_msgs/msg/Float64MultiArray"
FIELDS = ("static_load_N", "frequency_Hz", "amplitude_N", "amplitude_m_per_N", "phase_deg",
          "periods", "change", "settled")
LABEL = ",".join(FIELDS)
_DIMS = (Dim(LABEL, len(FIELDS), len(FIELDS)),)
_V1_LABEL = "result"


def _values(values) -> list:
    """The :data:`FIELDS` of a mapping (or sequence) as floats, ``settled`` 1.0 / 0.0."""
    if isinstance(values, dict):
        values = [values[k] for k in FIELDS]
    data = [float(v) for v in values]
    if len(data) != len(FIELDS):
        raise ValueError(f"a result holds {len(FIELDS)} values, got {len(data)}")
    return data


def to_cdr(values) -> bytes:
    """CDR bytes of one result from a mapping (or sequence) of :data:`FIELDS`."""
    return multiarray_to_cdr(_DIMS, _values(values))


def to_msg(values):
    """An rclpy ``std_msgs/msg/Float64MultiArray`` (imports std_msgs when called)."""
    return multiarray_msg(_DIMS, _values(values))


def from_cdr(raw: bytes) -> dict:
    """``{field: value}`` of a result's CDR bytes (``settled`` a bool); ValueError otherwise."""
    return _from_array(multiarray_from_cdr(raw))


def from_msg(msg: Any) -> dict:
    """``{field: value}`` of a result message, decoded object or dict; ValueError otherwise."""
    return _from_array(multiarray_fields(msg))


def _from_array(array: MultiArray) -> dict:
    dims = array.dims
    if len(dims) != 1 or dims[0].label not in (LABEL, _V1_LABEL) or array.data_offset != 0 \
            or dims[0].size != len(FIELDS) or array.data.size != len(FIELDS):
        raise ValueError(f"not a sweep result: layout {[(d.label, d.size) for d in dims]}, "
                         f"{array.data.size} values (one dimension of {len(FIELDS)}: "
                         f"{LABEL})")
    out = dict(zip(FIELDS, array.data.tolist()))
    out["settled"] = bool(out["settled"])
    return out
