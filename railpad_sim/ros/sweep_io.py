"""What ``sweep_node`` reads and writes besides the scheduler's decisions: its parameters
(:func:`read_parameters`), what it records of each track_node, the commands it sends (topic
and encoding per kind) and the decoding of the sample batches."""
from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64, Float64MultiArray

from railpad_sim.io.config import check_known
from railpad_sim.io.wire import command as wire_command
from railpad_sim.io.wire import samples as wire_samples
from railpad_sim.io.wire import transfer as wire_transfer
from railpad_sim.io.wire import wheels as wire_wheels
from railpad_sim.sweep.track_settings import MODEL_GROUPS

from ..sweep.config import GROUPS, LIST_PARAMS, STRING_PARAMS, Output, SweepConfig
from . import qos
from .params import declare_groups, declare_plain, flat_values

PARAMETER_EVENTS = "/parameter_events"
#: the recorded topics of each track_node besides its samples: (name, QoS, type, class)
ARRAY = ("std_msgs/msg/Float64MultiArray", Float64MultiArray)
TRACK_TOPICS = (("rail/displacement", qos.SNAPSHOT, *ARRAY), ("pads/force", qos.SNAPSHOT, *ARRAY),
                ("rail/node_positions", qos.LATCHED, *ARRAY),
                ("pads/positions", qos.LATCHED, *ARRAY),
                ("status/real_time_factor", qos.STATUS, "std_msgs/msg/Float64", Float64))
#: each kind of command the scheduler sends: its topic and encoding
COMMANDS: dict[type, tuple[str, Callable[[Any], bytes]]] = {
    wire_command.LoadCommand: ("load_command", wire_command.to_cdr),
    wire_wheels.WheelCommand: (wire_wheels.COMMAND_TOPIC, wire_wheels.command_to_cdr)}


def result_prefixes(wheels: bool) -> tuple:
    """The parameter names (prefixes) of a track_node whose change mid-sweep changes its
    results: its model and integration, and for wheel passes (``wheels``) ``wheel.*``, for
    load points ``command.restart_from_rest`` (false: each point from the last one's motion)."""
    model = tuple(g.section + "." for g in MODEL_GROUPS)
    return model + (("wheel.",) if wheels else ("command.restart_from_rest",))


#: a track_node's status topic (diagnostic_msgs/DiagnosticStatus, railpad_sim.sweep.track_status)
STATUS_TOPIC = "track_node/status"


def deserialize(raw: bytes, cls):
    """``raw`` (CDR) as a ``cls`` message; ValueError for bytes that are none (rclpy raises
    its RMWError, a RuntimeError, there: a peer's malformed message must not end the node)."""
    try:
        return deserialize_message(raw, cls)
    except Exception as exc:    # noqa: BLE001 - RMWError and whatever the type support raises
        raise ValueError(f"{len(raw)} bytes that are no {cls.__name__} message "
                         f"({type(exc).__name__})") from None


def step_failure(raw: bytes) -> str:
    """The failed time step a track_node's ~/status reports while it stands paused by it
    ('' otherwise: running, paused by hand, or a wheel pass that failed on its own).
    ValueError for bytes that are no status message."""
    from diagnostic_msgs.msg import DiagnosticStatus
    values = {kv.key: kv.value for kv in deserialize(raw, DiagnosticStatus).values}
    return values.get("last_convergence_failure", "") if values.get("paused") == "true" else ""


def decoder(from_cdr, from_msg):
    """A batch from its CDR bytes, else (another encoding) by the full deserialisation: the
    one place the sweep reads a wire layout."""
    def decode(raw: bytes):
        try:
            return from_cdr(raw)
        except ValueError:
            return from_msg(deserialize(raw, Float64MultiArray))
    return decode


decode_batch = decoder(wire_samples.from_cdr, wire_samples.from_msg)
decode_wheel_batch = decoder(wire_wheels.samples_from_cdr, wire_wheels.samples_from_msg)
decode_transfer_batch = decoder(wire_transfer.from_cdr, wire_transfer.from_msg)


def read_parameters(node) -> SweepConfig:
    """Declare the sweep_node's parameters on ``node`` and read them, validated (ConfigError
    naming the field, the value and its allowed range; unknown names are errors)."""
    # the given values first: a bad one is named with its allowed range, before rclpy's own
    # descriptor check can refuse it less clearly
    given = {name: p.value for name, p in getattr(node, "_parameter_overrides", {}).items()}
    known = {g.qualified(f.name) for g in GROUPS for f in dataclasses.fields(g)}
    SweepConfig.from_flat({k: v for k, v in given.items()
                           if k in known or k in LIST_PARAMS or k in STRING_PARAMS})
    declare_groups(node, GROUPS)
    declare_plain(node, LIST_PARAMS, dynamic_typing=True)
    declare_plain(node, STRING_PARAMS)
    check_known({n: v for n, v in sorted(given.items()) if not node.has_parameter(n)}, None)
    flat = flat_values(node, GROUPS, {n: node.get_parameter(n).value
                                      for n in list(LIST_PARAMS) + list(STRING_PARAMS)})
    cfg = SweepConfig.from_flat(flat)
    cfg.check_outputs(Output.from_flat(flat).overwrite)
    return cfg
