"""Configuration: one YAML file in ``ros__parameters`` form, for nodes and command line alike.

The file has one section per node (``/**/track_node``, ``/**/sweep_node``: any namespace, so
that several track nodes in their own namespaces read the same file); each holds nested groups::

    /**/track_node:
      ros__parameters:
        rail: {bending_stiffness_N_m2: 6.4e6, ...}
        pad: {a1_kN_per_mm: 20.0, ...}

A ROS 2 node sees these as dotted parameter names (``rail.bending_stiffness_N_m2``); this module
flattens the same way, so both read identical names, defaults and ranges.
"""
from __future__ import annotations

import difflib
import functools
import os
import sys
from collections import abc
from typing import Any

import yaml

from railpad_sim.errors import ConfigError
from railpad_sim.io.features_file import config_with_features
from railpad_sim.model.params import YAML12_FLOAT
from railpad_sim.solve.steady import SettlingCriteria
from railpad_sim.solve.track_config import TrackConfig

PACKAGE = "railpad_sim"
DEFAULT_CONFIG_NAME = "track.yaml"


def packaged_config_candidates(name: str) -> list[str]:
    """Where the package's ``config/<name>`` may be, in the order looked at: the ament index
    (installed as a ROS 2 package), the source tree, the Python installation's data files."""
    candidates = []
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.append(os.path.join(get_package_share_directory(PACKAGE), "config", name))
    except Exception:  # not in a ROS 2 environment, or package not indexed
        pass
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))     # railpad_sim/
    candidates.append(os.path.join(here, "..", "config", name))
    candidates.append(os.path.join(here, "..", "..", "..", "..", "share", PACKAGE, "config", name))
    candidates.append(os.path.join(sys.prefix, "share", PACKAGE, "config", name))
    return candidates


def packaged_config_path(name: str) -> str | None:
    """The package's ``config/<name>`` (:func:`packaged_config_candidates`), or None."""
    for c in packaged_config_candidates(name):
        if os.path.isfile(c):
            return os.path.normpath(c)
    return None


def default_config_path() -> str:
    """The packaged ``config/track.yaml``: from the ament index when installed as a ROS 2
    package, else from the source tree or the Python installation's data files."""
    found = packaged_config_path(DEFAULT_CONFIG_NAME)
    if found is not None:
        return found
    candidates = packaged_config_candidates(DEFAULT_CONFIG_NAME)
    raise ConfigError("--config", None, f"a YAML file; the packaged {DEFAULT_CONFIG_NAME} was not "
                      f"found (looked in {', '.join(os.path.normpath(c) for c in candidates)})")


def flatten(tree: dict, prefix: str = "") -> dict[str, Any]:
    """Nested mapping -> ``{"a.b.c": value}``, as ROS 2 reads a parameters file."""
    out = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, name + "."))
        else:
            out[name] = value
    return out


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader, with what ROS 2 files hold beyond YAML 1.1: YAML 1.2 floats
    (``6.4e6``, ``1e-06`` are numbers, not strings) and launch_ros's ``!!python/tuple`` lists
    (it writes parameters with ``yaml.dump``); duplicate keys are refused."""

    def construct_mapping(self, node, deep=False):
        seen: set = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            if isinstance(key, abc.Hashable) and key in seen:
                raise yaml.constructor.ConstructorError(
                    "while constructing a mapping", node.start_mark,
                    f"found duplicate key {key!r}", key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep=deep)

    def construct_tuple(self, node):
        return tuple(self.construct_sequence(node, deep=True))


_Loader.add_constructor("tag:yaml.org,2002:python/tuple", _Loader.construct_tuple)


_Loader.add_implicit_resolver("tag:yaml.org,2002:float", YAML12_FLOAT, list("-+0123456789."))


def section_keys(node: str) -> tuple[str, ...]:
    """Keys of a parameters file that apply to a node called ``node``, in the order ROS 2 lays
    them over each other: the wildcards first, the plain name last."""
    return ("/**", f"/**/{node}", node, f"/{node}")


#: the nodes of this package that read the parameters file
NODES = ("track_node", "sweep_node")
#: parameters a node knows that the packaged file leaves out (commented out there)
OPTIONAL_PARAMETERS = {"sweep_node": ("frequency.list_Hz",)}
#: parameters every ROS 2 node may be given
ROS_PARAMETERS = ("use_sim_time", "start_type_description_service")


def _read_yaml(path: str, field: str = "--config"):
    try:
        with open(path, encoding="utf-8") as fh:
            doc = yaml.load(fh, Loader=_Loader)
    except OSError as exc:
        raise ConfigError(field, path, f"a readable YAML file ({exc.strerror})") \
            from None
    except UnicodeDecodeError:
        raise ConfigError(field, path, "a YAML text file (UTF-8); this one is "
                          "binary") from None
    except yaml.YAMLError as exc:
        text = " ".join(str(exc).split())
        raise ConfigError(field, path, f"valid YAML ({text})") from None
    if not isinstance(doc, dict):
        raise ConfigError(field, path, "a mapping of node names to ros__parameters")
    return doc


@functools.cache
def known_parameters(node: str | None = None) -> frozenset:
    """The parameter names ``node`` knows (None: any node of the package): those of the
    packaged file, which lists every one (tested), and :data:`OPTIONAL_PARAMETERS`."""
    doc = _read_yaml(default_config_path())
    out: set = set(ROS_PARAMETERS)
    for name in (NODES if node is None else (node,)):
        out |= set(OPTIONAL_PARAMETERS.get(name, ()))
        for key in section_keys(name):
            out |= set(flatten((doc.get(key) or {}).get("ros__parameters") or {}))
    return frozenset(out)


def check_known(flat: dict, node: str | None, where: str = "") -> None:
    """ConfigError for the first name in ``flat`` that ``node`` (None: no node of the package)
    does not know, naming the closest known one."""
    for name, value in flat.items():
        known = known_parameters(node)        # read once, and only when there is a name
        if name in known or name.startswith("qos_overrides."):
            continue
        close = difflib.get_close_matches(name, known, n=1, cutoff=0.6)
        hint = f"; did you mean {close[0]}?" if close else ""
        raise ConfigError(f"{where}{name}", value,
                          f"a parameter of {node or 'a railpad_sim node'}{hint}")


def _check_sections(doc: dict, path: str) -> None:
    """Section names and their one key ``ros__parameters``: a misspelling is an error, never
    a silent run of the defaults."""
    for key, section in doc.items():
        name = str(key).rsplit("/", 1)[-1]
        if name != "**" and name not in NODES:
            close = difflib.get_close_matches(name, NODES, n=1, cutoff=0.75)
            if close:
                raise ConfigError(f"{path}: section {key}", "", f"a node's name; did you mean "
                                  f"{str(key)[:len(str(key)) - len(name)]}{close[0]}?")
            continue            # another package's node: not ours to check
        if section is None:
            continue
        if not isinstance(section, dict):
            raise ConfigError(f"{key}", section, "a mapping {ros__parameters: {...}}")
        for k, v in section.items():
            if k != "ros__parameters":
                raise ConfigError(f"{key}.{k}", v, "ros__parameters, the only key of a node's "
                                  "section")
        if not isinstance(section.get("ros__parameters") or {}, dict):
            raise ConfigError(f"{key}.ros__parameters", section, "a mapping of parameters")
        params = flatten(section.get("ros__parameters") or {})
        check_known(params, None if name == "**" else name, where=f"{key}: ")


def check_params_files(argv) -> None:
    """Check every ``--params-file FILE`` of a node's command line as :func:`load_section`
    does (readable YAML text, section keys, known names), so that a bad file is one line naming
    the problem rather than rcl's own error on top of it."""
    argv = list(argv)
    for flag, path in zip(argv, argv[1:]):
        if flag == "--params-file":
            _check_sections(_read_yaml(path, "--params-file"), path)


def load_section(path: str, node: str) -> dict[str, Any]:
    """The flattened ``ros__parameters`` that ``node`` gets from a parameters file (``{}`` if
    none): the ``/**``, ``/**/node``, ``node`` and ``/node`` sections, later ones winning.
    Unknown or misspelt section keys and parameter names are errors (the closest known name
    is given)."""
    doc = _read_yaml(path)
    _check_sections(doc, path)
    out: dict[str, Any] = {}
    for key in section_keys(node):
        if key in doc:
            out.update(flatten((doc[key] or {}).get("ros__parameters") or {}))
    return out


def load_track_config(path: str | None = None) -> TrackConfig:
    """Track model of the ``track_node`` section of ``path`` (default: the packaged file),
    with the features of its ``track.features_file`` if set."""
    flat = load_section(path or default_config_path(), "track_node")
    return config_with_features(TrackConfig.from_flat(flat), flat)


def load_settling(path: str | None = None) -> SettlingCriteria:
    """Settling criteria of the ``sweep_node`` section of ``path`` (default: packaged file)."""
    return SettlingCriteria.from_flat(load_section(path or default_config_path(), "sweep_node"))
