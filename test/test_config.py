"""The one parameters file: read identically by the command line and the nodes."""
import pytest
import yaml

from railpad_sim.errors import ConfigError
from railpad_sim.io.config import default_config_path, load_section, load_track_config
from railpad_sim.solve.track_config import TrackConfig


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
    from railpad_sim.sweep.track_settings import ALL_GROUPS
    flat = load_section(default_config_path(), "track_node")
    declared = {g.qualified(f) for g in ALL_GROUPS for f in g.__dataclass_fields__}
    assert declared <= set(flat), declared - set(flat)


def test_section_forms_are_layered_like_ros(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("/**:\n  ros__parameters:\n    track:\n      bays: 10\n      pad_spacing_m: 0.5\n"
                 "track_node:\n  ros__parameters:\n    track:\n      bays: 20\n")
    cfg = load_track_config(str(p))
    assert cfg.geometry.bays == 20 and cfg.geometry.pad_spacing_m == 0.5


def _all_groups():
    from railpad_sim.sweep.config import GROUPS
    from railpad_sim.sweep.track_settings import ALL_GROUPS
    return dict.fromkeys(ALL_GROUPS + GROUPS)


def test_every_number_has_a_documented_physical_range():
    """The one numeric guard: every numeric parameter is bounded on both sides (so that its
    derived quantities are too), and its descriptor says so."""
    import dataclasses

    from railpad_sim.model.params import allowed_range
    unbounded = []
    for g in _all_groups():
        for f in dataclasses.fields(g):
            if "description" not in f.metadata or isinstance(f.default, bool) or \
                    f.metadata.get("choices") or f.metadata.get("text"):
                continue
            if f.metadata.get("low") is None or f.metadata.get("high") is None:
                unbounded.append(g.qualified(f.name))
            else:
                assert ">" in allowed_range(f) and "<" in allowed_range(f)
    assert not unbounded, unbounded


@pytest.mark.parametrize("text, field", [
    ("rail:\n      bending_stiffness_N_m2: 1.0e+308", "rail.bending_stiffness_N_m2"),
    ("track:\n      pad_spacing_m: 1.0e-300", "track.pad_spacing_m"),
    ("track:\n      bays: 100000", "track.bays"),
    ("integration:\n      dt_s: 1.0e-300", None),     # not a TrackConfig field: see track_node
])
def test_extreme_values_in_the_file_are_refused(tmp_path, text, field):
    p = tmp_path / "c.yaml"
    p.write_text("/**/track_node:\n  ros__parameters:\n    " + text + "\n")
    if field is None:
        from railpad_sim.sweep.track_settings import Integration
        with pytest.raises(ConfigError, match=r"integration\.dt_s = 1e-300 is not allowed"):
            Integration.from_flat(load_section(str(p), "track_node"))
        return
    with pytest.raises(ConfigError, match=field.replace(".", r"\.") + " = .* is not allowed"):
        load_track_config(str(p))
