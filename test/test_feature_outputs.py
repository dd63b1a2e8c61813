"""Results say which features were active; the static support force of every sleeper and its
plot; the pass plot marks the features along the distance axes.

- every result (static, receptance, response, pass) carries the track's features with where
  they act; a uniform track's carry none;
- the support forces balance the load: on a ballasted track the ballast forces sum to the
  wheel load less what the two fixed end sleepers and rail ends take (40 bays: the deflection
  line has decayed by exp(-beta 12 m) ~ 1e-5 there), checked to 1e-4; on the slab they are
  the pad forces, clip preload included (equal by construction);
- a sleeper hanging over a gap larger than its deflection carries 0 N and its neighbours more.
"""
import dataclasses
import json

import numpy as np
import pytest

from railpad_sim.analysis import pass_summary
from railpad_sim.api import LoadHistory, Track
from railpad_sim.cli import main as cli
from railpad_sim.model.components import Support
from railpad_sim.model.feature_list import parse_features

JOINT = {"kind": "rail_joint", "position_m": 12.3, "length_m": 0.6,
         "bending_stiffness_factor": 0.5, "dip_angle_rad": 0.005, "dip_half_length_m": 0.5}
HANGING = {"kind": "hanging_sleeper", "positions_m": [12.0], "gap_m": 5e-3}


def track(features=(), ballast=False):
    t = Track(bays=40, features=list(features))
    if ballast:
        t = Track(dataclasses.replace(t.config, support=Support(type="ballasted")))
    return t


def test_every_result_names_the_features_and_where_they_act():
    t, u = track([JOINT]), track()
    st = t.static(80e3)
    (f,) = st.features
    assert f.description.startswith("rail_joint(position_m=12.3, length_m=0.6")
    assert (f.from_m, f.to_m) == pytest.approx((11.8, 12.8))      # the dip's +-0.5 m
    assert st.to_json()["features"] == [{"feature": f.description, "from_m": f.from_m,
                                         "to_m": f.to_m}]
    assert u.static(80e3).features == () and u.static(80e3).to_json()["features"] == []
    assert t.receptance(np.array([100.0])).features == (f,)
    assert t.receptance(np.array([100.0]), at_m=0.6).features == (f,)
    r = t.response(LoadHistory("step", load_N=10e3), 1e-3, 1e-4)
    assert r.features == (f,)
    p = t.wheel_pass(100e3, 30.0, start_m=11.0, distance_m=0.5, output_every=10)
    assert p.features == (f,) and p.summary()["features"] == [f.to_json()]
    assert "joint dip" in p.roughness


def test_support_forces_balance_the_load():
    st = track(ballast=True).static(80e3)
    assert np.sum(st.support_force_N) == pytest.approx(80e3, rel=1e-4)
    slab = track().static(80e3)
    np.testing.assert_array_equal(slab.support_force_N, slab.preload_N)


def test_a_hanging_sleeper_carries_nothing_and_its_neighbours_more():
    base = track(ballast=True).static(80e3).support_force_N
    cfg = dataclasses.replace(track(ballast=True).config, features=parse_features([HANGING]))
    st = Track(cfg).static(80e3)
    i = 20                                              # 12.0 m
    assert st.support_force_N[i] == 0.0 and base[i] > 10e3
    assert st.support_force_N[i - 1] > 1.2 * base[i - 1]
    assert np.sum(st.support_force_N) == pytest.approx(80e3, rel=1e-4)


def _features_file(tmp_path, text):
    p = tmp_path / "f.yaml"
    p.write_text(text)
    return str(p)


def test_static_plots_the_support_forces_and_says_which_features(tmp_path, capsys):
    path = _features_file(tmp_path, "features:\n  - {kind: rail_joint, position_m: 60.3, "
                                    "length_m: 0.6, bending_stiffness_factor: 0.3}\n")
    png = tmp_path / "support.png"
    assert cli.main(["static", "--load", "0", "80000", "--features", path, "--plot",
                     str(png)]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[0].startswith("features: rail_joint(position_m=60.3") \
        and "at 60-60.6 m" in out.splitlines()[0]
    assert png.stat().st_size > 10000
    assert cli.main(["static", "--load", "80000", "--features", path, "--json"]) == 0
    (entry,) = json.loads(capsys.readouterr().out)["results"]
    assert entry["features"][0]["from_m"] == pytest.approx(60.0)
    assert cli.main(["receptance", "--freq", "100", "--features", path]) == 0
    assert "note: track features: rail_joint(" in capsys.readouterr().err
    bad = tmp_path / "nodir" / "x.png"
    assert cli.main(["static", "--load", "0", "--plot", str(bad)]) != 0


def test_the_pass_plot_marks_the_features(tmp_path, monkeypatch):
    p = track([JOINT, {"kind": "pad", "positions_m": [13.2], "stiffness_factor": 0.5}]
              ).wheel_pass(100e3, 30.0, start_m=11.0, distance_m=2.5, output_every=10)
    marked = []
    real = pass_summary.report.mark_features

    def spy(ax, features, label=True):
        marked.append([f.description.split("(")[0] for f in features])
        return real(ax, features, label)
    monkeypatch.setattr(pass_summary.report, "mark_features", spy)
    png = tmp_path / "pass.png"
    pass_summary.plot(str(png), p, title="joint")
    assert marked == [["rail_joint", "pad"], ["rail_joint", "pad"]]
    assert png.stat().st_size > 10000
