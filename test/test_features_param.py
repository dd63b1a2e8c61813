"""``track.features_file``: the features of a track_node (and of a parameters file), read from
its parameters, validated at start-up and on change; a bad file is a one-line error and the
running simulation is left as it was. In process (track_changes, io.config), and one test
that starts the installed node with a missing file."""
import os

import numpy as np
import pytest

from railpad_sim.errors import ConfigError
from railpad_sim.io.config import default_config_path, load_section, load_track_config
from railpad_sim.io.features_file import load_features
from railpad_sim.model.track import TrackModel
from railpad_sim.sweep import track_changes

EXAMPLE = os.path.join(os.path.dirname(__file__), "..", "config", "features_example.yaml")
JOINT = "features:\n  - {kind: rail_joint, position_m: 12.3, hinge: true}\n"


def base_flat(**values):
    f = load_section(default_config_path(), "track_node")
    f.update({"track.bays": 40, "real_time_factor": 0.0})
    f.update(values)
    return f


def test_the_example_file_is_valid_on_the_packaged_track():
    m = TrackModel(features=load_features(EXAMPLE))
    kinds = [f.kind for f in m.features]
    assert kinds == ["pad", "rail_joint", "transition"] and not m.uniform
    a1 = np.asarray(m.pad_laws.a1_kN_per_mm)
    assert a1[67] == 10.0 and a1[150] == 80.0
    assert len(m.feature_roughness) == 1


def test_build_reads_the_features_file(tmp_path):
    p = tmp_path / "joint.yaml"
    p.write_text(JOINT)
    sim = track_changes.build(base_flat(**{"track.features_file": str(p)}))
    assert [f.kind for f in sim.config.features] == ["rail_joint"]
    assert sim.model.layout.hinges == (40,)
    assert track_changes.build(base_flat()).config.features == ()


@pytest.mark.parametrize("text,where", [
    (None, "a readable YAML file"),
    ("features: [\n", "valid YAML"),
    ("feature: []\n", "exactly one key, features"),
    ("features:\n  - {kind: rail_joint, position_m: 30.0}\n", "features[0].position_m"),
    ("features:\n  - {kind: rail_joint, position_m: 12.0, hinj: true}\n", "features[0].hinj"),
])
def test_a_bad_file_is_refused_in_one_line_and_the_running_track_is_kept(tmp_path, text,
                                                                         where):
    good = tmp_path / "good.yaml"
    good.write_text(JOINT)
    sim = track_changes.build(base_flat(**{"track.features_file": str(good)}))
    sim.advance(3)
    before = (sim.config, sim.model, sim.t_s if hasattr(sim, "t_s") else None)
    bad = tmp_path / "bad.yaml"
    if text is not None:
        bad.write_text(text)
    changes = {"track.features_file": str(bad)}
    with pytest.raises(ConfigError) as e:
        track_changes.plan_change(sim, base_flat(**changes), changes)
    reason = track_changes.refusal(e.value, changes)
    assert "track.features_file" in reason and where in reason and "\n" not in reason
    assert (sim.config, sim.model, sim.t_s if hasattr(sim, "t_s") else None) == before
    # the start-up build refuses it the same way
    with pytest.raises(ConfigError, match="track.features_file"):
        track_changes.build(base_flat(**changes))


def test_a_new_file_rebuilds_and_the_same_file_changes_nothing(tmp_path):
    good = tmp_path / "good.yaml"
    good.write_text(JOINT)
    sim = track_changes.build(base_flat())
    changes = {"track.features_file": str(good)}
    kind, _, new = track_changes.plan_change(sim, base_flat(**changes), changes)
    assert kind == "rebuild" and new.model.layout.hinges == (40,)
    # set again to the same file with the same content: no rebuild
    kind, _, _ = track_changes.plan_change(new, base_flat(**changes), changes)
    assert kind == "settings"
    # back to none: a rebuild to the uniform track
    back = {"track.features_file": ""}
    kind, _, uni = track_changes.plan_change(new, base_flat(**back), back)
    assert kind == "rebuild" and uni.model.uniform


def test_a_parameters_file_gives_the_command_line_its_features(tmp_path):
    feats = tmp_path / "joint.yaml"
    feats.write_text(JOINT)
    text = open(default_config_path()).read().replace('features_file: ""',
                                                      f'features_file: "{feats}"')
    text = text.replace("bays: 200", "bays: 40")
    cfg = tmp_path / "track.yaml"
    cfg.write_text(text)
    assert [f.kind for f in load_track_config(str(cfg)).features] == ["rail_joint"]
    assert load_track_config().features == ()


def test_the_node_refuses_a_missing_features_file_at_start_up(tmp_path):
    from conftest import one_line_error
    missing = tmp_path / "none.yaml"
    line = one_line_error("track_node", f"track.features_file:={missing}", 1)
    assert line.startswith(f"track_node: error: track.features_file = '{missing}' is not "
                           "allowed: a readable YAML file"), line
