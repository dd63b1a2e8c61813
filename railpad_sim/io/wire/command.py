"""Load command, ``geometry_msgs/msg/Vector3`` on ``<ns>/load_command``.

``x`` = static load P0 (N, downwards positive), ``y`` = harmonic amplitude P1 (N), ``z`` =
harmonic frequency f0 (Hz, >= 0; 0 = no harmonic part). The load is
``P0 + P1 sin(2 pi f0 (t - t_start))`` from the step the command is applied at.
"""
from __future__ import annotations

import dataclasses
from typing import Any

from railpad_sim.io.wire.cdr import vector3_fields, vector3_from_cdr, vector3_to_cdr

TOPIC = "load_command"
MSG_TYPE = "geometry_msgs/msg/Vector3"


@dataclasses.dataclass(frozen=True)
class LoadCommand:
    """Static load P0 (N, downwards), harmonic amplitude P1 (N) and frequency f0 (Hz, >= 0)."""

    static_load_N: float = 0.0
    amplitude_N: float = 0.0
    frequency_Hz: float = 0.0


def to_cdr(cmd: LoadCommand) -> bytes:
    """The CDR bytes of :func:`to_msg` (for a raw publish or a recording)."""
    return vector3_to_cdr(cmd.static_load_N, cmd.amplitude_N, cmd.frequency_Hz)


def from_cdr(raw: bytes) -> LoadCommand:
    """A command from the CDR bytes of a Vector3; ValueError otherwise."""
    return LoadCommand(*vector3_from_cdr(raw))


def to_msg(cmd: LoadCommand):
    """An rclpy ``geometry_msgs/msg/Vector3`` (imports geometry_msgs when called)."""
    from geometry_msgs.msg import Vector3
    return Vector3(x=float(cmd.static_load_N), y=float(cmd.amplitude_N),
                   z=float(cmd.frequency_Hz))


def from_msg(msg: Any) -> LoadCommand:
    """A command from a Vector3 message, decoded object or dict; ValueError otherwise."""
    return LoadCommand(*vector3_fields(msg))
