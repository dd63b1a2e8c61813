"""ROS 2 parameter plumbing for railpad_sim's parameter groups (declare, read, validate)."""
from __future__ import annotations

import dataclasses

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

from railpad_sim.model.params import allowed_range


def declare_groups(node, groups) -> None:
    """Declare every field of the given ParamGroup classes with description and range.

    Doubles use dynamic typing so that a YAML integer (``20360``) is accepted; the value is
    validated and coerced by the group itself.
    """
    for group in groups:
        for f in dataclasses.fields(group):
            if "description" not in f.metadata:
                continue
            md = f.metadata
            desc = ParameterDescriptor(
                description=f"{md['description']}; allowed: {allowed_range(f)}")
            is_bool = isinstance(f.default, bool)
            is_int = isinstance(f.default, int) and not is_bool
            lo, hi = md.get("low"), md.get("high")
            if is_bool or md.get("choices") or md.get("text"):
                pass
            elif is_int and lo is not None and hi is not None:
                desc.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
            elif not is_int:
                desc.dynamic_typing = True
                if lo is not None and hi is not None:
                    desc.floating_point_range = [FloatingPointRange(
                        from_value=float(lo), to_value=float(hi), step=0.0)]
            node.declare_parameter(group.qualified(f.name), f.default, desc)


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
