"""A track's features from their dict (YAML) form: every kind registered, the hanging sleeper's
included (its module registers it when imported, here)."""
from __future__ import annotations

import dataclasses
from typing import Any

from railpad_sim.errors import ConfigError
from railpad_sim.model import (
    hanging,  # noqa: F401  (registers the hanging_sleeper kind)
    joints,  # noqa: F401  (registers the rail_joint kind)
)
from railpad_sim.model.features import FACTOR_BOUNDS, FEATURE_KINDS, Feature
from railpad_sim.model.params import check_number


def parse_feature(item: Any, where: str) -> Feature:
    """One feature from its dict form ``{kind: ..., key: value, ...}``."""
    if not isinstance(item, dict):
        raise ConfigError(where, item, "a mapping with a kind and its keys")
    kind = item.get("kind")
    if kind not in FEATURE_KINDS:
        raise ConfigError(f"{where}.kind", kind, "one of " + ", ".join(sorted(FEATURE_KINDS)))
    cls = FEATURE_KINDS[kind]
    unknown = sorted(set(item) - {"kind"} - set(cls.keys))
    if unknown:
        raise ConfigError(f"{where}.{unknown[0]}", item[unknown[0]],
                          f"a key of a {kind} feature: " + ", ".join(cls.keys))
    fields = {f.name for f in dataclasses.fields(cls)}
    kw: dict[str, Any] = {}
    values = []
    for key, value in item.items():
        if key == "kind":
            continue
        if key == "positions_m":
            if not isinstance(value, (list, tuple)) or not value:
                raise ConfigError(f"{where}.positions_m", value,
                                  "a non-empty list of positions (m)")
            kw[key] = tuple(check_number(f"{where}.positions_m", x) for x in value)
        elif key.startswith("table_"):
            if not isinstance(value, (list, tuple)) or not value:
                raise ConfigError(f"{where}.{key}", value, "a non-empty list of numbers")
            kw[key] = tuple(check_number(f"{where}.{key}", x) for x in value)
        elif key in ("layer",):
            kw[key] = value
        elif key == "hinge":
            if not isinstance(value, bool):
                raise ConfigError(f"{where}.hinge", value, "true or false")
            kw[key] = value
        elif key == "seed":
            kw[key] = check_number(f"{where}.seed", value, low=0, high=2 ** 63 - 1,
                                   integer=True)
        elif key in fields:
            bounds = FACTOR_BOUNDS if key.endswith("_factor") else dict(low=0.0)
            kw[key] = check_number(f"{where}.{key}", value, **bounds)
        else:       # a pad law field of a pad override: checked as the law is made
            values.append((key, check_number(f"{where}.{key}", value)))
    if values:
        kw["values"] = tuple(values)
    return cls(**kw, where=where)


def parse_features(items: Any, where: str = "features") -> tuple[Feature, ...]:
    """Features from their list form (a YAML ``features:`` list)."""
    if items is None:
        return ()
    if not isinstance(items, list):
        raise ConfigError(where, items, "a list of features (mappings with a kind)")
    return tuple(parse_feature(item, f"{where}[{i}]") for i, item in enumerate(items))
