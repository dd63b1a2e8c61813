"""A features file: YAML whose only key is ``features:``, a list (``--features FILE``)."""
from __future__ import annotations

import yaml

from railpad_sim.errors import ConfigError
from railpad_sim.model.feature_list import parse_features
from railpad_sim.model.features import Feature


def load_features(path: str) -> tuple[Feature, ...]:
    """The features of a YAML file whose only key is ``features:`` (a list)."""
    try:
        with open(path, encoding="utf-8") as fh:
            doc = yaml.safe_load(fh)
    except OSError as e:
        raise ConfigError("--features", path, f"a readable YAML file ({e.strerror})") from None
    except yaml.YAMLError as e:
        raise ConfigError("--features", path, f"valid YAML ({str(e).splitlines()[0]})") \
            from None
    if not isinstance(doc, dict) or set(doc) != {"features"}:
        keys = sorted(doc) if isinstance(doc, dict) else doc
        raise ConfigError(f"{path}: top-level keys", keys, "exactly one key, features")
    return parse_features(doc["features"])
