"""Declarative, validated parameter groups.

A parameter group is a frozen dataclass whose fields are declared with :func:`param`: default,
unit-bearing description and allowed range live in one place, and serve the YAML loader, the
command line and the ROS 2 parameter descriptors alike. Validation raises :class:`ConfigError`
naming the field, the value and the allowed range.
"""
from __future__ import annotations

import dataclasses
import math
import re
from typing import Any, ClassVar

import numpy as np

from railpad_sim.errors import ConfigError


def param(default, description: str, *, low=None, high=None, low_open=False, high_open=False,
          choices: tuple[str, ...] | None = None, text: str | None = None):
    """Declare a numeric field (``low``/``high`` bound it, ``*_open`` excludes the bound), a
    boolean one (a ``bool`` default; no bounds), a choice among strings (``choices``), or a
    free string (``text``: what it may hold, for messages; the group checks its content)."""
    if choices is not None and default not in choices:
        raise ValueError(f"default {default!r} is not one of {choices}")
    return dataclasses.field(default=default, metadata={
        "description": description, "low": low, "high": high,
        "low_open": low_open, "high_open": high_open, "choices": choices, "text": text})


#: a float as YAML 1.2 (and rcl's parser) reads one: ``1e-06``, ``6.4e6``, ``2.``, ``.inf``;
#: PyYAML (YAML 1.1, ``ros2 param load``) reads the forms without a dot as strings
YAML12_FLOAT = re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                   |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                   |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                   |[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$""", re.X)


def number_from_text(text: str) -> float | None:
    """The float a string holds in a YAML 1.2 float form (``"1e-06"`` -> 1e-06), else None."""
    text = text.strip()
    if not YAML12_FLOAT.match(text) and not re.fullmatch(r"[-+]?[0-9]+", text):
        return None
    low = text.lower().replace("_", "")
    return float(low.replace(".inf", "inf").replace(".nan", "nan"))


def range_text(low=None, high=None, low_open=False, high_open=False,
               integer=False) -> str:
    """Human-readable allowed range, e.g. ``a finite number > 0 and <= 0.1``."""
    kind = "an integer" if integer else "a finite number"
    parts = []
    if low is not None:
        parts.append(("> " if low_open else ">= ") + f"{low:g}")
    if high is not None:
        parts.append(("< " if high_open else "<= ") + f"{high:g}")
    return kind + (" " + " and ".join(parts) if parts else "")


def check_number(qualified: str, value, low=None, high=None, low_open=False, high_open=False,
                 integer=False):
    """The one numeric guard: ``value`` as an int (``integer``) or a finite float inside the
    bounds, or ConfigError naming ``qualified``, the value and the allowed range."""
    def bad():
        allowed = range_text(low, high, low_open, high_open, integer)
        if isinstance(value, str):
            allowed += (" (a string arrived; write the number without quotes, e.g. 20 or "
                        "1.0e-06)")
        return ConfigError(qualified, value, allowed)
    if isinstance(value, (bool, np.bool_)) or \
            not isinstance(value, (int, float, np.integer, np.floating)):
        raise bad()
    if integer:
        if isinstance(value, (float, np.floating)):
            if not math.isfinite(value) or not float(value).is_integer():
                raise bad()
        value = int(value)
    else:
        value = float(value)
        if not math.isfinite(value):
            raise bad()
    if low is not None and (value < low or (low_open and value == low)):
        raise bad()
    if high is not None and (value > high or (high_open and value == high)):
        raise bad()
    return value


def _bounds(f: dataclasses.Field) -> dict:
    md = f.metadata
    return {"low": md.get("low"), "high": md.get("high"), "low_open": md.get("low_open", False),
            "high_open": md.get("high_open", False), "integer": isinstance(f.default, int)}


def allowed_range(f: dataclasses.Field) -> str:
    """Human-readable allowed range of a field declared with :func:`param`."""
    if isinstance(f.default, bool):
        return "true or false"
    if f.metadata.get("choices"):
        return "one of " + ", ".join(f.metadata["choices"])
    if f.metadata.get("text"):
        return f.metadata["text"]
    return range_text(**_bounds(f))


def check_value(f: dataclasses.Field, value, qualified: str):
    """Return ``value`` coerced to the field's type, or raise ConfigError."""
    if isinstance(f.default, bool):
        if not isinstance(value, (bool, np.bool_)):
            raise ConfigError(qualified, value, allowed_range(f))
        return bool(value)
    md = f.metadata
    if md.get("choices"):
        if not isinstance(value, str) or value not in md["choices"]:
            raise ConfigError(qualified, value, allowed_range(f))
        return value
    if md.get("text"):
        if not isinstance(value, str):
            raise ConfigError(qualified, value, allowed_range(f))
        return value
    return check_number(qualified, value, **_bounds(f))


class ParamGroup:
    """Mixin for frozen dataclasses of :func:`param` fields; validates on construction."""

    #: prefix used in error messages and in flattened parameter names, e.g. ``"pad"``
    section: str = ""
    #: set by @dataclass on every subclass (declared so that type checkers see a dataclass)
    __dataclass_fields__: ClassVar[dict[str, dataclasses.Field[Any]]]

    def __post_init__(self):
        for f in dataclasses.fields(self):
            if "description" not in f.metadata:
                continue
            checked = check_value(f, getattr(self, f.name), self.qualified(f.name))
            object.__setattr__(self, f.name, checked)

    @classmethod
    def qualified(cls, name: str) -> str:
        return f"{cls.section}.{name}" if cls.section else name

    @classmethod
    def from_flat(cls, flat: dict[str, Any]):
        """Build from a flat ``{"section.field": value}`` mapping; absent fields take defaults."""
        kwargs = {}
        for f in dataclasses.fields(cls):
            key = cls.qualified(f.name)
            if key in flat:
                kwargs[f.name] = flat[key]
        return cls(**kwargs)

    def to_flat(self) -> dict[str, Any]:
        return {self.qualified(f.name): getattr(self, f.name) for f in dataclasses.fields(self)}

    @classmethod
    def descriptors(cls):
        """(qualified name, default, description, low, high) of every field, for ROS 2 nodes."""
        return [(cls.qualified(f.name), f.default, f.metadata["description"],
                 f.metadata.get("low"), f.metadata.get("high"))
                for f in dataclasses.fields(cls) if "description" in f.metadata]
