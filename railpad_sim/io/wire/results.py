"""Sweep point results, ``std_msgs/msg/Float64MultiArray``, one point a message.

Two layouts, one per kind of point (:class:`ResultLayout`), each on its own topic so that a
reader of one never misreads the other:

- :data:`RECEPTANCE` on ``/sweep/results`` (a receptance point, version 2): ``layout.dim[0]``
  of size and stride 8, labelled with the field names joined by commas (:data:`LABEL`),
  data_offset 0; ``data`` the :data:`FIELDS` in that order, ``settled`` as 1.0 / 0.0. Version
  1 labelled the dimension ``result``; both are read.
- :data:`PASS` on ``/sweep/pass_results`` (a wheel pass of a speed sweep): the same rules with
  the :data:`PASS_FIELDS` (``complete`` as 1.0 / 0.0).
- :data:`TRANSFER` on ``/sweep/transfer_results`` (the transfer responses of a receptance point
  whose track_node publishes transfer samples, one message per position): the same rules with
  the :data:`TRANSFER` fields.

The module-level functions are those of :data:`RECEPTANCE`.
"""
from __future__ import annotations

from typing import Any

from railpad_sim.io.wire.cdr import (
    Dim,
    MultiArray,
    multiarray_fields,
    multiarray_from_cdr,
    multiarray_msg,
    multiarray_to_cdr,
)

MSG_TYPE = "std_msgs/msg/Float64MultiArray"


class ResultLayout:
    """One result layout: ``topic``, the ``fields`` in order, which of them are booleans,
    and older labels still read."""

    def __init__(self, name: str, topic: str, fields: tuple, bools: tuple = (),
                 old_labels: tuple = ()):
        self.name, self.topic, self.fields, self.bools = name, topic, tuple(fields), tuple(bools)
        self.label = ",".join(self.fields)
        self.labels = (self.label, *old_labels)
        self._dims = (Dim(self.label, len(self.fields), len(self.fields)),)

    def values(self, values) -> list:
        """The fields of a mapping (or sequence) as floats, booleans 1.0 / 0.0."""
        if isinstance(values, dict):
            values = [values[k] for k in self.fields]
        data = [float(v) for v in values]
        if len(data) != len(self.fields):
            raise ValueError(f"a result holds {len(self.fields)} values, got {len(data)}")
        return data

    def to_cdr(self, values) -> bytes:
        """CDR bytes of one result from a mapping (or sequence) of the fields."""
        return multiarray_to_cdr(self._dims, self.values(values))

    def to_msg(self, values):
        """An rclpy ``std_msgs/msg/Float64MultiArray`` (imports std_msgs when called)."""
        return multiarray_msg(self._dims, self.values(values))

    def from_cdr(self, raw: bytes) -> dict:
        """``{field: value}`` of a result's CDR bytes; ValueError for anything else."""
        return self._from_array(multiarray_from_cdr(raw))

    def from_msg(self, msg: Any) -> dict:
        """``{field: value}`` of a result message, decoded object or dict; ValueError
        otherwise."""
        return self._from_array(multiarray_fields(msg))

    def _from_array(self, array: MultiArray) -> dict:
        dims, n = array.dims, len(self.fields)
        if len(dims) != 1 or dims[0].label not in self.labels or array.data_offset != 0 \
                or dims[0].size != n or array.data.size != n:
            raise ValueError(f"not a {self.name}: layout "
                             f"{[(d.label, d.size) for d in dims]}, {array.data.size} values "
                             f"(one dimension of {n}: {self.label})")
        out = dict(zip(self.fields, array.data.tolist()))
        for k in self.bools:
            out[k] = bool(out[k])
        return out


RECEPTANCE = ResultLayout(
    "sweep result", "sweep/results",
    ("static_load_N", "frequency_Hz", "amplitude_N", "amplitude_m_per_N", "phase_deg", "periods",
     "change", "settled"),
    bools=("settled",), old_labels=("result",))
#: a wheel pass's result: the pass's command (static wheel load N, speed m/s, start m actually
#: used), its size (wheels, steps, distance m), the contact force's peak and RMS (N, over every
#: wheel and step), the dynamic amplification (peak / static load), the losses of contact, the
#: sleeper-passing frequency v/d and the leading wheel's contact-force spectrum peak (Hz), and
#: ``complete`` (every step of the planned pass, none missing)
PASS = ResultLayout(
    "sweep pass result", "sweep/pass_results",
    ("static_load_N", "speed_m_s", "start_m", "n_wheels", "steps", "distance_m",
     "peak_contact_force_N", "rms_contact_force_N", "dynamic_amplification", "losses_of_contact",
     "sleeper_passing_Hz", "spectrum_peak_Hz", "complete"),
    bools=("complete",))

#: a transfer response of a receptance point (one message per position, after the point's
#: ``sweep/results`` message): the point's command, the position ``x_m`` (m from the load
#: point), the transfer receptance there (amplitude m/N, phase deg) fitted over the window of
#: the load point's deciding fit, its change from the window one period earlier, and the
#: point's ``settled`` (the load point's decision)
TRANSFER = ResultLayout(
    "sweep transfer result", "sweep/transfer_results",
    ("static_load_N", "frequency_Hz", "amplitude_N", "x_m", "amplitude_m_per_N", "phase_deg",
     "change", "settled"),
    bools=("settled",))

TOPIC, FIELDS, LABEL = RECEPTANCE.topic, RECEPTANCE.fields, RECEPTANCE.label
PASS_TOPIC, PASS_FIELDS = PASS.topic, PASS.fields
to_cdr, to_msg = RECEPTANCE.to_cdr, RECEPTANCE.to_msg
from_cdr, from_msg = RECEPTANCE.from_cdr, RECEPTANCE.from_msg
