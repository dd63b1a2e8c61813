"""A features file: YAML whose only key is ``features:``, a list (``--features FILE``, or the
parameter ``track.features_file`` of the config and of ``track_node``)."""
from __future__ import annotations

import dataclasses
from typing import Any

import yaml

from railpad_sim.errors import ConfigError
from railpad_sim.model.feature_list import parse_features
from railpad_sim.model.features import Feature
from railpad_sim.model.params import ParamGroup, param


def load_features(path: str, field: str = "--features") -> tuple[Feature, ...]:
    """The features of a YAML file whose only key is ``features:`` (a list); ``field`` names
    the option or parameter that gave the path in errors."""
    try:
        with open(path, encoding="utf-8") as fh:
            doc = yaml.safe_load(fh)
    except OSError as e:
        raise ConfigError(field, path, f"a readable YAML file ({e.strerror})") from None
    except UnicodeDecodeError:
        raise ConfigError(field, path, "a YAML text file (UTF-8); this one is binary") \
            from None
    except yaml.YAMLError as e:
        raise ConfigError(field, path, f"valid YAML ({str(e).splitlines()[0]})") \
            from None
    if not isinstance(doc, dict) or set(doc) != {"features"}:
        keys = sorted(doc) if isinstance(doc, dict) else doc
        raise ConfigError(f"{path}: top-level keys", keys, "exactly one key, features")
    return parse_features(doc["features"])


@dataclasses.dataclass(frozen=True)
class TrackFeatures(ParamGroup):
    """Where the track is not uniform, as a parameter: the path of a features file."""

    section = "track"
    features_file: str = param("", "a YAML file whose features: list says where the track is "
                               "not uniform (railpad_sim.model.features; docs/models.md); "
                               "empty: a uniform track", text="a path to a features YAML "
                               "file, or empty")


def config_with_features(config, flat: dict[str, Any]):
    """``config`` (a :class:`~railpad_sim.solve.track_config.TrackConfig`) with the features of
    ``flat``'s ``track.features_file`` (unchanged if it is empty), checked against the track
    now: a bad file or feature is a one-line ConfigError naming the parameter and the file."""
    path = TrackFeatures.from_flat(flat).features_file
    if not path:
        return config
    name = TrackFeatures.qualified("features_file")
    try:
        out = dataclasses.replace(config, features=load_features(path, name))
        out.model()
    except ConfigError as e:
        if e.field == name:         # the file itself: unreadable, not YAML
            raise
        field = e.field[len(path) + 2:] if e.field.startswith(f"{path}: ") else e.field
        raise ConfigError(f"{name} {path}: {field}", e.value, e.allowed) from None
    return out
