"""The one parameters file: read identically by the command line and the nodes."""
import os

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


def _launch_ros_params_file(directory, node_name: str, params: dict, i: int) -> str:
    """A parameters file as launch_ros 0.28 writes one for ``Node(parameters=[{...}])``
    (``Node._create_params_file_from_dict``: ``yaml.dump`` of the evaluated parameters, whose
    lists evaluate_parameters makes tuples), under ``node_name`` or the wildcard ``/**``."""
    path = os.path.join(str(directory), f"launch_params_{i}")
    with open(path, "w") as h:
        yaml.dump({node_name: {"ros__parameters": params}}, h, default_flow_style=False)
    return path


def test_params_files_written_by_launch_ros_are_accepted(tmp_path):
    """sweep.launch.py's parameters as launch_ros writes them: ``!!python/tuple`` lists, a
    node name in a namespace, ``ros__parameters`` under ``/**``, dotted and nested names."""
    from railpad_sim.cli.sweep import track_node_overrides
    from railpad_sim.io.config import check_params_files
    sweep = {"track_config": "/x/track.yaml", "track_namespaces": ("/track_1", "/track_2"),
             "static_loads_N": (0.0, 50000.0), "frequency.list_Hz": (10.0, 20.0),
             "output.mcap_path": "/tmp/o/sweep.mcap", "settling.tolerance": 1e-06}
    track = track_node_overrides(load_section(default_config_path(), "sweep_node"))
    files = [_launch_ros_params_file(tmp_path, name, params, i) for i, (name, params) in
             enumerate([("/**", sweep), ("/sweep_node", sweep),
                        ("/track_1/track_node", dict(track)),
                        ("/**", {"settling": {"tolerance": 1e-3}})])]
    assert "!!python/tuple" in open(files[0]).read()
    for path in files:
        check_params_files(["--ros-args", "--params-file", path])
    assert load_section(files[1], "sweep_node")["static_loads_N"] == (0.0, 50000.0)


@pytest.mark.parametrize("text, match", [
    ("/**:\n  ros__parameters:\n    static_loads_Nx: !!python/tuple [1.0]\n",
     r"static_loads_Nx = \(1\.0,\) is not allowed: a parameter of a railpad_sim node"),
    ("/**/track_node:\n  ros__parameters:\n    track:\n      bays: 10\n      bays: 20\n",
     "duplicate key 'bays'"),
    ("/**/track_node:\n  ros__parameters: {}\n/**/track_node:\n  ros__parameters: {}\n",
     "duplicate key '/\\*\\*/track_node'"),
    ("/**:\n  ros__parameters:\n    x: !!python/object/apply:os.system [echo]\n",
     "could not determine a constructor"),
])
def test_params_files_still_refuse_unknown_and_duplicate_keys(tmp_path, text, match):
    from railpad_sim.io.config import check_params_files
    p = tmp_path / "p.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=match):
        check_params_files(["--params-file", str(p)])


def test_numbers_of_a_dump_in_yaml_1_2_forms(tmp_path):
    """``ros2 param dump``-like file with the float forms YAML 1.1 reads as strings
    (``1e-06``, ``6.4e6``): numbers here (as for rcl); a quoted number is a string, and the
    error says so and how to write it."""
    p = tmp_path / "dump.yaml"
    p.write_text("/track_node:\n  ros__parameters:\n    integration:\n"
                 "      residual_tolerance_N: 1e-06\n    rail:\n"
                 "      bending_stiffness_N_m2: 6.4e6\n    pad:\n      a1_kN_per_mm: 20\n")
    from railpad_sim.io.config import check_params_files
    check_params_files(["--params-file", str(p)])
    flat = load_section(str(p), "track_node")
    assert flat["integration.residual_tolerance_N"] == 1e-6
    assert load_track_config(str(p)).rail.bending_stiffness_N_m2 == 6.4e6
    p.write_text("/track_node:\n  ros__parameters:\n    rail:\n"
                 "      bending_stiffness_N_m2: '6.4e6'\n")
    with pytest.raises(ConfigError, match=r"rail\.bending_stiffness_N_m2 = '6\.4e6' is not "
                       r"allowed: .*a string arrived; write the number without quotes"):
        load_track_config(str(p))
