"""Moving-wheel messages of ``track_node``: one definition each, ROS-free (CDR without rclpy,
through :mod:`.cdr`).

Wheel command, ``geometry_msgs/msg/Vector3`` on ``<ns>/wheel_command`` (:class:`WheelCommand`):
    ``x`` = static wheel load P (N, downwards, per wheel), ``y`` = speed v (m/s, constant,
    > 0), ``z`` = the leading wheel's start position (m from the rail's left end; 0 = the first
    position that keeps ``wheel.margin_bays`` free behind the last wheel). Everything else of
    the pass (wheel model, mass, Hertz constant, wheels and axle spacing, roughness, distance)
    comes from the node's ``wheel.*`` parameters.

Wheel samples, ``std_msgs/msg/Float64MultiArray`` on ``<ns>/wheel_pass/samples``
(:class:`WheelSamples`), laid out by the std_msgs rules: ``layout.data_offset`` =
``len(SAMPLE_META)``, the first ``data_offset`` values are the batch's :data:`SAMPLE_META`
(a generic reader skips them as the offset says), then a dense ``channel x step x wheel``
array: ``dim[0]`` label ``channel`` (size 4: :data:`CHANNELS`), ``dim[1]`` label ``step``
(size n), ``dim[2]`` label ``wheel`` (size k), strides ``4 n k``, ``n k``, ``k``. Row i is the
state after pass step ``first_step + i`` (time ``(first_step + i) dt_s`` from the pass's start,
the wheels in the static equilibrium at step 0). Batches of one pass are consecutive
(``first_step`` continues where the previous one ended, so a gap is seen); the pass's last
batch has ``final`` = 1.

Meta: ``pass_id`` (counts the node's accepted wheel commands from 1), ``first_step``,
``dt_s`` (s), ``n_wheels``, ``static_load_N``, ``speed_m_s``, ``start_m`` (the start actually
used), ``pad_spacing_m`` (d, for the sleeper-passing frequency v/d), ``final`` (1.0 / 0.0).
Channels: ``x_m`` (wheel positions, m from the rail's left end), ``contact_force_N`` (N,
compressive positive), ``wheel_displacement_m`` and ``rail_displacement_m`` (m, downwards;
the rail under each wheel).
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
    vector3_fields,
    vector3_from_cdr,
    vector3_to_cdr,
)

COMMAND_TOPIC = "wheel_command"
COMMAND_TYPE = "geometry_msgs/msg/Vector3"
SAMPLES_TOPIC = "wheel_pass/samples"
SAMPLES_TYPE = "std_msgs/msg/Float64MultiArray"

SAMPLE_META = ("pass_id", "first_step", "dt_s", "n_wheels", "static_load_N", "speed_m_s",
               "start_m", "pad_spacing_m", "final")
CHANNELS = ("x_m", "contact_force_N", "wheel_displacement_m", "rail_displacement_m")
DIM_LABELS = ("channel", "step", "wheel")


@dataclasses.dataclass(frozen=True)
class WheelCommand:
    """Static wheel load (N), speed (m/s) and the leading wheel's start (m; 0 = default)."""

    static_load_N: float
    speed_m_s: float
    start_m: float = 0.0


@dataclasses.dataclass(frozen=True)
class WheelSamples:
    """One batch of a pass's wheel channels (see the module docstring); arrays ``[step, wheel]``."""

    pass_id: int
    first_step: int
    dt_s: float
    static_load_N: float
    speed_m_s: float
    start_m: float
    pad_spacing_m: float
    final: bool
    x_m: np.ndarray
    contact_force_N: np.ndarray
    wheel_displacement_m: np.ndarray
    rail_displacement_m: np.ndarray

    @property
    def n_steps(self) -> int:
        return int(self.x_m.shape[0])

    @property
    def n_wheels(self) -> int:
        return int(self.x_m.shape[1])

    @property
    def steps(self) -> np.ndarray:
        return self.first_step + np.arange(self.n_steps)

    @property
    def last_step(self) -> int:
        """The batch's last step (``first_step - 1`` for an empty final batch): what
        :class:`railpad_sim.io.wire.samples.GapCheck` follows."""
        return self.first_step + self.n_steps - 1

    @property
    def t_s(self) -> np.ndarray:
        return self.steps * self.dt_s

    def meta(self) -> list:
        return [float(self.pass_id), float(self.first_step), float(self.dt_s),
                float(self.n_wheels), float(self.static_load_N), float(self.speed_m_s),
                float(self.start_m), float(self.pad_spacing_m), 1.0 if self.final else 0.0]


# -- command -----------------------------------------------------------------------------------
def command_to_cdr(cmd: WheelCommand) -> bytes:
    return vector3_to_cdr(cmd.static_load_N, cmd.speed_m_s, cmd.start_m)


def command_from_cdr(raw: bytes) -> WheelCommand:
    return WheelCommand(*vector3_from_cdr(raw))


def command_to_msg(cmd: WheelCommand):
    """An rclpy ``geometry_msgs/msg/Vector3`` (imports geometry_msgs when called)."""
    from geometry_msgs.msg import Vector3
    return Vector3(x=float(cmd.static_load_N), y=float(cmd.speed_m_s), z=float(cmd.start_m))


def command_from_msg(msg: Any) -> WheelCommand:
    """From a Vector3 message, a decoded object or a dict; ValueError otherwise."""
    return WheelCommand(*vector3_fields(msg))


# -- samples -----------------------------------------------------------------------------------
def _layout(n: int, k: int) -> tuple:
    return (Dim(DIM_LABELS[0], len(CHANNELS), len(CHANNELS) * n * k),
            Dim(DIM_LABELS[1], n, n * k), Dim(DIM_LABELS[2], k, k))


def _data(s: WheelSamples) -> np.ndarray:
    body = np.stack([np.asarray(getattr(s, c), dtype=float) for c in CHANNELS])
    return np.concatenate([s.meta(), body.ravel()])


def samples_to_cdr(s: WheelSamples) -> bytes:
    """CDR bytes of :func:`samples_to_msg`'s message (what ``serialize_message`` gives)."""
    return multiarray_to_cdr(_layout(s.n_steps, s.n_wheels), _data(s), len(SAMPLE_META))


def samples_to_msg(s: WheelSamples):
    """An rclpy ``std_msgs/msg/Float64MultiArray`` (imports std_msgs when called)."""
    return multiarray_msg(_layout(s.n_steps, s.n_wheels), _data(s), len(SAMPLE_META))


def samples_from_cdr(raw: bytes) -> WheelSamples:
    """Read a batch from CDR bytes; ValueError for anything that is not one."""
    try:
        array = multiarray_from_cdr(raw)
    except ValueError as exc:
        raise ValueError(f"not a wheel sample batch: {exc}") from None
    return _from_array(array)


def samples_from_msg(msg: Any) -> WheelSamples:
    """From a Float64MultiArray message, an mcap_ros2 decoded object or a dict."""
    return _from_array(multiarray_fields(msg))


def _from_array(array: MultiArray) -> WheelSamples:
    dims, offset, data = array.dims, array.data_offset, array.data
    labels = tuple(d.label for d in dims)
    if labels != DIM_LABELS or offset != len(SAMPLE_META) or dims[0].size != len(CHANNELS):
        raise ValueError(f"not a wheel sample batch: layout must be channel({len(CHANNELS)}) x "
                         f"step x wheel after {len(SAMPLE_META)} meta values (data_offset)")
    n, k = dims[1].size, dims[2].size
    if data.size != offset + len(CHANNELS) * n * k:
        raise ValueError(f"wheel sample batch holds {data.size} values, layout says "
                         f"{offset + len(CHANNELS) * n * k}")
    meta = dict(zip(SAMPLE_META, data[:offset].tolist()))
    if int(meta["n_wheels"]) != k:
        raise ValueError(f"wheel sample batch: n_wheels {meta['n_wheels']:g} but {k} in the "
                         "layout")
    body = data[offset:].reshape(len(CHANNELS), n, k)
    return WheelSamples(pass_id=int(meta["pass_id"]), first_step=int(meta["first_step"]),
                        dt_s=meta["dt_s"], static_load_N=meta["static_load_N"],
                        speed_m_s=meta["speed_m_s"], start_m=meta["start_m"],
                        pad_spacing_m=meta["pad_spacing_m"], final=meta["final"] != 0.0,
                        **{c: body[i] for i, c in enumerate(CHANNELS)})
