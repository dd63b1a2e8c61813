"""Vehicle files (YAML, :class:`railpad_sim.model.vehicle.Vehicle`) and the shipped library.

A vehicle file is a flat mapping: ``name``, ``source`` (the published source of its values and
which value comes from where), optional ``notes``, and every number of
:class:`~railpad_sim.model.vehicle.VehicleParams` with its unit in the key (``body_mass_kg``,
``primary_stiffness_N_per_m``, ...). Each number goes through ``params.check_number`` (a one-line
error naming the key, the value and the allowed range); unknown and missing keys are errors.
The library (``railpad_sim/data/vehicles/*.yaml``, package data) is found by name:
:func:`load_vehicle` takes a library name or a file path.
"""
from __future__ import annotations

import os

import yaml

from railpad_sim.errors import ConfigError
from railpad_sim.model.vehicle import Vehicle

#: the shipped vehicles, one YAML file each (package data)
LIBRARY_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "data",
                           "vehicles")


def library() -> tuple[str, ...]:
    """The names of the shipped vehicles (their file names without ``.yaml``), sorted."""
    try:
        names = os.listdir(LIBRARY_DIR)
    except OSError:
        return ()
    return tuple(sorted(n[:-5] for n in names if n.endswith(".yaml")))


def read_vehicle_file(path: str, what: str = "--vehicle") -> Vehicle:
    """The vehicle of a YAML file; ConfigError (one line) for an unreadable file, bad YAML or
    a bad key or value (named as ``FILE: vehicle.KEY``)."""
    try:
        with open(path, encoding="utf-8") as fh:
            doc = yaml.safe_load(fh)
    except OSError as e:
        raise ConfigError(what, path, f"a readable YAML file ({e.strerror})") from None
    except yaml.YAMLError as e:
        raise ConfigError(what, path, f"valid YAML ({str(e).splitlines()[0]})") from None
    return Vehicle.from_mapping(doc, where=f"{path}: vehicle")


def load_vehicle(name_or_path: str, what: str = "--vehicle") -> Vehicle:
    """A library vehicle by name, or a vehicle file by path (a path: it has a ``/`` or ends in
    ``.yaml``/``.yml``, or exists)."""
    text = str(name_or_path)
    if os.sep in text or text.endswith((".yaml", ".yml")) or os.path.exists(text):
        return read_vehicle_file(text, what)
    if text in library():
        return read_vehicle_file(os.path.join(LIBRARY_DIR, text + ".yaml"), what)
    raise ConfigError(what, text, "a vehicle file (YAML) or one of the library's vehicles: "
                      + (", ".join(library()) or "(none installed)"))
