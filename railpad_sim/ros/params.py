"""ROS 2 parameter plumbing for railpad_sim's parameter groups (declare, read, validate)."""
from __future__ import annotations

import dataclasses

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.parameter import Parameter

from railpad_sim.model.params import allowed_range, number_from_text

#: parameters fixed at start-up (rclpy refuses a set): the publishers are made with them
READ_ONLY = frozenset({"publish.qos_depth"})


def as_double(value):
    """``value`` as a float where it is an int (``ros2 param set ... 300``) or a string in a
    YAML 1.2 float form (``1e-06`` of a dump, a string to ``ros2 param load``); else as is."""
    if isinstance(value, bool):
        return value
    if isinstance(value, int):
        return float(value)
    if isinstance(value, str):
        number = number_from_text(value)
        return value if number is None else number
    return value


def declare_groups(node, groups) -> None:
    """Declare every field of the given ParamGroup classes with description and range (once
    per node: it also adds the node's pre-set callback).

    Doubles are dynamically typed so that a YAML integer (``20360``) in a parameters file is
    accepted at start-up, and then coerced: at declaration and, by a pre-set callback, on every
    set, an int or a number written as a string becomes a float, so a DOUBLE stays DOUBLE;
    any other value reaches the group's validation and its one-line error.
    """
    doubles = set()
    for group in groups:
        for f in dataclasses.fields(group):
            if "description" not in f.metadata:
                continue
            md = f.metadata
            name = group.qualified(f.name)
            desc = ParameterDescriptor(
                description=f"{md['description']}; allowed: {allowed_range(f)}",
                read_only=name in READ_ONLY)
            is_bool = isinstance(f.default, bool)
            is_int = isinstance(f.default, int) and not is_bool
            lo, hi = md.get("low"), md.get("high")
            if is_bool or md.get("choices") or md.get("text"):
                pass
            elif is_int and lo is not None and hi is not None:
                desc.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
            elif not is_int:
                doubles.add(name)
                desc.dynamic_typing = True
                if lo is not None and hi is not None:
                    desc.floating_point_range = [FloatingPointRange(
                        from_value=float(lo), to_value=float(hi), step=0.0)]
            value = node.declare_parameter(name, f.default, desc).value
            if name in doubles and as_double(value) is not value:
                node.set_parameters([Parameter(name, value=as_double(value))])

    def coerce(params):
        return [Parameter(p.name, value=as_double(p.value)) if p.name in doubles else p
                for p in params]
    node.add_pre_set_parameters_callback(coerce)


def declare_plain(node, specs: dict, dynamic_typing: bool = False) -> None:
    """Declare parameters that are no ParamGroup field: ``{name: (default, description)}``."""
    for name, (default, description) in specs.items():
        node.declare_parameter(name, default, ParameterDescriptor(
            description=description, dynamic_typing=dynamic_typing))


def flat_values(node, groups, overrides: dict | None = None) -> dict:
    """Current values of the groups' parameters, with pending ``overrides`` applied."""
    out = {}
    for group in groups:
        for f in dataclasses.fields(group):
            name = group.qualified(f.name)
            if "description" in f.metadata and node.has_parameter(name):
                out[name] = node.get_parameter(name).value
    out.update(overrides or {})
    return out


def answers_of(futures: dict, names: list) -> dict:
    """``{key: {name: value}}`` of GetParameters calls ``{key: future}``; for a call without a
    full answer None (not answered) or "answered oddly"."""
    from rclpy.parameter import parameter_value_to_python
    out: dict = {}
    for key, fut in futures.items():
        result = fut.result() if fut.done() else None
        got = [parameter_value_to_python(v) for v in result.values] if result is not None else []
        full = len(got) == len(names) and all(v is not None for v in got)
        out[key] = dict(zip(names, got)) if full else ("answered oddly" if fut.done() else None)
    return out
