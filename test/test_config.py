"""The one parameters file: read identically by the command line and the nodes."""
import yaml

import pytest

from railpad_sim.config import TrackConfig, default_config_path, load_section, \
    load_track_config
from railpad_sim.errors import ConfigError


def test_packaged_file_holds_the_paper_defaults():
    cfg = load_track_config(default_config_path())
    assert cfg == TrackConfig()          # the YAML and the dataclass defaults agree
    assert cfg.pad.a7_kN_per_mm7 == 3.28 and cfg.rail.bending_stiffness_N_m2 == 6.4e6


def test_every_track_parameter_is_in_the_file():
    flat = load_section(default_config_path(), "track_node")
    assert set(TrackConfig().to_flat()) <= set(flat)


def test_ros_parameter_file_form():
    with open(default_config_path()) as fh:
        doc = yaml.safe_load(fh)
    # wildcard keys: a track_node in any namespace reads the file (see test_track_node)
    assert set(doc) >= {"/**/track_node", "/**/sweep_node"}
    assert all("ros__parameters" in doc[k] for k in doc)


@pytest.mark.parametrize("text, field", [
    ("pad:\n      a1_kN_per_mm: -3.0", "pad.a1_kN_per_mm"),
    ("rail:\n      bending_stiffness_N_m2: .nan", "rail.bending_stiffness_N_m2"),
    ("rail:\n      mass_per_length_kg_per_m: heavy", "rail.mass_per_length_kg_per_m"),
    ("track:\n      elements_per_bay: 0", "track.elements_per_bay"),
])
def test_bad_values_in_the_file(tmp_path, text, field):
    p = tmp_path / "c.yaml"
    p.write_text("/**/track_node:\n  ros__parameters:\n    " + text + "\n")
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        load_track_config(str(p))


def test_every_track_node_parameter_is_in_the_file():
    from railpad_sim.ros.track_node import ALL_GROUPS
    flat = load_section(default_config_path(), "track_node")
    declared = {g.qualified(f) for g in ALL_GROUPS for f in g.__dataclass_fields__}
    assert declared <= set(flat), declared - set(flat)


def test_section_forms_are_layered_like_ros(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("/**:\n  ros__parameters:\n    track:\n      bays: 10\n      pad_spacing_m: 0.5\n"
                 "track_node:\n  ros__parameters:\n    track:\n      bays: 20\n")
    cfg = load_track_config(str(p))
    assert cfg.geometry.bays == 20 and cfg.geometry.pad_spacing_m == 0.5
