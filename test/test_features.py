"""A track that is not uniform: per-position properties (features) in every solver.

The reference case: one pad at half stiffness (its whole static law, a1..a7, halved) and one
sleeper of double mass on a ballasted track.

- compiled backend against the specification (:class:`BatheStepper`): ``TOL = 1e-10`` of each
  output's largest magnitude, as in test_compiled_wheels.py (same iterates and decisions, so
  they differ by rounding, 1e-13..1e-12 measured; a flipped decision would show at the Newton
  tolerance's share, 1e-6 and more);
- the static state against an assembly written here from scratch (dense numpy: Hermite
  elements, pads by their polynomial, ballast springs; Newton to rounding): 1e-10 of the
  largest displacement (dense LU of a matrix of condition ~1e7, so ~1e-9 would be rounding's
  bound; measured ~1e-14);
- where the state must not change (a sleeper's mass has no static effect) it is bit-equal.
"""
import dataclasses

import numpy as np
import pytest

from railpad_sim.errors import ConfigError
from railpad_sim.io.features_file import load_features
from railpad_sim.model.components import Support
from railpad_sim.model.feature_list import parse_features
from railpad_sim.model.features import correlated_lognormal
from railpad_sim.model.pad import PadLaw
from railpad_sim.model.pad_dynamics import PadDynamics
from railpad_sim.model.track import Geometry, TrackModel
from railpad_sim.solve import nonlinear, vehicle_pass
from railpad_sim.solve.backends import compiled
from railpad_sim.solve.bathe import BatheStepper
from railpad_sim.solve.loads import ConstantLoad, PointLoad, Step
from railpad_sim.solve.moving import SpeedProfile, WheelSet
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.stepper import make_stepper
from railpad_sim.solve.track_config import TrackConfig

needs_jit = pytest.mark.skipif(not compiled.AVAILABLE, reason=compiled.REASON or "no numba")
TOL = 1e-10
BALLASTED = Support(type="ballasted")
SOFT_PAD_M, HEAVY_SLEEPER_M = 6.0, 6.6       # the middle pad (20 bays) and its neighbour
FEATURES = [{"kind": "pad", "positions_m": [SOFT_PAD_M], "stiffness_factor": 0.5},
            {"kind": "sleeper", "positions_m": [HEAVY_SLEEPER_M], "sleeper_mass_kg": 280.0}]


def model(features=FEATURES, bays=20, support=BALLASTED, **geometry):
    return TrackModel(geometry=Geometry(bays=bays, **geometry), support=support,
                      features=parse_features(features))


# -- the data ------------------------------------------------------------------------------
def test_features_change_only_their_positions():
    m, u = model(), model([])
    assert u.uniform and not m.uniform and isinstance(u.pad_laws, PadLaw)
    half = np.asarray(m.pad_laws.a1_kN_per_mm)
    assert half[10] == 10.0 and np.all(np.delete(half, 10) == 20.0)
    dm = m.mass_band - u.mass_band
    changed = np.argwhere(dm != 0)
    assert changed.tolist() == [[0, int(m.sleeper_dofs[11])]] and dm[0, m.sleeper_dofs[11]] == 140
    np.testing.assert_array_equal(m.beam_stiffness_band, u.beam_stiffness_band)
    np.testing.assert_array_equal(m.structure_damping_band, u.structure_damping_band)


def test_a_heavier_sleeper_leaves_the_static_state_bit_equal():
    only_mass = model(FEATURES[1:])
    np.testing.assert_array_equal(solve_static(only_mass, 100e3).u_m,
                                  solve_static(model([]), 100e3).u_m)


def _dense_static(m: TrackModel, P: float, laws: list[PadLaw], kb=None) -> np.ndarray:
    """An independent static solve: the track assembled densely here, Newton to rounding;
    ``kb`` the ballast stiffness per sleeper (default the model's, 0: no ballast)."""
    g = m.geometry
    L, q, nb = g.element_length_m, g.elements_per_bay, g.bays
    EI = m.rail.bending_stiffness_N_m2
    ke = EI / L ** 3 * np.array([[12, 6 * L, -12, 6 * L], [6 * L, 4 * L * L, -6 * L, 2 * L * L],
                                 [-12, -6 * L, 12, -6 * L], [6 * L, 2 * L * L, -6 * L, 4 * L * L]])
    nn = nb * q + 1
    n = 2 * nn + nb + 1          # rail (w, theta) per node, then one sleeper per pad
    K = np.zeros((n, n))
    for e in range(nb * q):
        K[2 * e:2 * e + 4, 2 * e:2 * e + 4] += ke
    rail = 2 * q * np.arange(nb + 1)            # w dofs over the pads
    sleeper = 2 * nn + np.arange(nb + 1)
    K[sleeper, sleeper] += m.support.ballast_stiffness_N_per_m if kb is None else kb
    keep = np.setdiff1d(np.arange(n), [0, 2 * (nn - 1), sleeper[0], sleeper[-1]])
    f = np.zeros(n)
    f[2 * (nn // 2)] = P

    def pad(x, j):     # force and tangent (N, N/m) of pad j by its polynomial (kN, mm)
        a = laws[j]
        xm = x * 1e3
        c = (a.a1_kN_per_mm, a.a3_kN_per_mm3, a.a5_kN_per_mm5, a.a7_kN_per_mm7)
        return (1e3 * sum(ci * xm ** (2 * i + 1) for i, ci in enumerate(c)),
                1e6 * sum((2 * i + 1) * ci * xm ** (2 * i) for i, ci in enumerate(c)))
    u = np.zeros(n)
    for _ in range(30):
        r, T = f - K @ u, K.copy()
        for j in range(1, nb):
            a, b = rail[j], sleeper[j]
            fp, kp = pad(u[a] - u[b], j)
            r[a] -= fp
            r[b] += fp
            T[np.ix_([a, b], [a, b])] += kp * np.array([[1, -1], [-1, 1]])
        du = np.zeros(n)
        du[keep] = np.linalg.solve(T[np.ix_(keep, keep)], r[keep])
        u += du
    return u, rail, sleeper


def test_static_state_equals_an_independent_dense_assembly():
    m = model()
    laws = [dataclasses.replace(PadLaw(), **{k: getattr(PadLaw(), k) * (0.5 if j == 10 else 1)
                                             for k in ("a1_kN_per_mm", "a3_kN_per_mm3",
                                                       "a5_kN_per_mm5", "a7_kN_per_mm7")})
            for j in range(21)]
    st = solve_static(m, 100e3)
    u, rail, sleeper = _dense_static(m, 100e3, laws)
    scale = np.max(np.abs(u))
    assert np.max(np.abs(m.pad_displacements_m(st.u_m) - u[rail])) <= TOL * scale
    assert np.max(np.abs(m.sleeper_displacements_m(st.u_m) - u[sleeper])) <= TOL * scale
    # and it is not the uniform one: the soft pad carries less, its neighbours more
    uni = solve_static(model([]), 100e3)
    assert st.preload_N[10] < uni.preload_N[10] - 5e3
    assert np.all(st.preload_N[[9, 11]] > uni.preload_N[[9, 11]] + 1e3)


# -- compiled backend = specification ---------------------------------------------------------
@needs_jit
def test_nonlinear_step_response_compiled_equals_the_spec():
    m = model()
    st = solve_static(m, 100e3)
    tr = nonlinear.build(m, st, PadDynamics().relaxation_time_s)
    load = ConstantLoad(100e3 * np.eye(m.n_dofs)[m.load_dof]) + \
        PointLoad(m.n_dofs, m.load_dof, Step(50e3))
    spec = BatheStepper(tr.system(), 2e-5, load, u0=st.u_m)
    fast = make_stepper(tr.system(), 2e-5, load, u0=st.u_m)
    assert isinstance(fast, compiled.CompiledBandStepper)
    dofs = np.arange(m.n_dofs)
    a, b = spec.advance(300, record_dofs=dofs), fast.advance(300, record_dofs=dofs)
    assert np.max(np.abs(a - b)) <= TOL * np.max(np.abs(a))
    pa, pb = tr.pad_forces_N(tr.pads(spec.system)), tr.pad_forces_N(tr.pads(fast.system))
    assert np.max(np.abs(pa - pb)) <= TOL * np.max(np.abs(pa))
    assert (spec.n_iterations, spec.n_factorizations) == (fast.n_iterations,
                                                          fast.n_factorizations)


@needs_jit
def test_moving_wheel_pass_compiled_equals_the_spec(monkeypatch):
    cfg = TrackConfig(geometry=Geometry(bays=60), support=BALLASTED,
                      pad_dynamics=PadDynamics(dynamic_model="nonlinear"),
                      features=parse_features([
                          {"kind": "pad", "positions_m": [12.0], "stiffness_factor": 0.5},
                          {"kind": "sleeper", "positions_m": [12.6], "sleeper_mass_kg": 280.0}]))
    # from the soft pad (12 m) over the heavy sleeper (12.6 m), 100 km/h: 1000 steps (longer
    # ballasted passes see a Newton decision flip on the uniform track too, ~1e-7)
    spec = vehicle_pass.PassSpec(WheelSet((0.0,), (100e3,), 12.0, SpeedProfile.constant(
        100 / 3.6)), end_m=12.7, output_every=5)
    made = {}

    def picked(system, dt, load, **kw):
        made["s"] = make_stepper(system, dt, load, **kw)
        return made["s"]
    monkeypatch.setattr(vehicle_pass, "make_stepper", lambda s, dt, load, **kw:
                        BatheStepper(s, dt, load, **kw))
    a = vehicle_pass.run(cfg, spec)
    monkeypatch.setattr(vehicle_pass, "make_stepper", picked)
    b = vehicle_pass.run(cfg, spec)
    assert isinstance(made["s"], compiled.CompiledBandStepper)
    for name in ("contact_force_N", "rail_displacement_m", "pad_force_N", "pad_peak_force_N"):
        x, y = getattr(a, name), getattr(b, name)
        assert np.nanmax(np.abs(x - y)) <= TOL * np.nanmax(np.abs(x)), name
    assert a.newton_iterations_per_substep == b.newton_iterations_per_substep


# -- validation ----------------------------------------------------------------------------
@pytest.mark.parametrize("features, field, text", [
    ([{"kind": "pad", "positions_m": [6.1]}], "features[0].positions_m", "a multiple of"),
    ([{"kind": "pad", "positions_m": [13.0]}], "features[0].positions_m", "<= 12"),
    ([{"kind": "pad", "positions_m": [6.0], "stiffnes_factor": 2}],
     "features[0].stiffnes_factor", "a key of a pad feature"),
    ([{"kind": "bump"}], "features[0].kind", "one of"),
    ([{"kind": "pad", "positions_m": [6.0]},
      {"kind": "transition", "layer": "pad", "start_m": 3.0, "length_m": 4.0,
       "stiffness_factor": 2}], "features[1]", "does not overlap"),
    ([{"kind": "pad", "positions_m": [6.0], "stiffness_factor": 0}],
     "features[0].stiffness_factor", "> 0"),
    ([{"kind": "pad", "positions_m": [6.0], "a1_kN_per_mm": -1}],
     "features[0].a1_kN_per_mm", "> 0"),
    ([{"kind": "transition", "layer": "pad", "start_m": 10.0, "length_m": 5.0}],
     "features[0].length_m", "<= 2"),
    ([{"kind": "random", "layer": "pad", "coefficient_of_variation": 2.0}],
     "features[0].coefficient_of_variation", "<= 1"),
])
def test_bad_features_are_one_line_errors(features, field, text):
    with pytest.raises(ConfigError) as e:
        model(features)
    assert e.value.field == field and text in str(e.value) and "\n" not in str(e.value)


def test_sleeper_features_need_a_ballasted_track():
    with pytest.raises(ConfigError, match="support.type: ballasted"):
        model(FEATURES[1:], support=Support())


def test_features_file(tmp_path):
    p = tmp_path / "f.yaml"
    p.write_text("features:\n  - kind: pad\n    positions_m: [6.0]\n    stiffness_factor: 0.5\n")
    assert load_features(str(p)) == parse_features(FEATURES[:1])
    p.write_text("feature: []\n")
    with pytest.raises(ConfigError, match="exactly one key, features"):
        load_features(str(p))


# -- transition and random ------------------------------------------------------------------
def test_transition_is_linear_between_its_ends():
    m = model([{"kind": "transition", "layer": "ballast", "start_m": 3.0, "length_m": 3.0,
                "stiffness_factor": 3.0, "damping_factor": 0.5}])
    kb = np.array([s.ballast_stiffness_N_per_m for s in m.layout.supports])
    cb = np.array([s.ballast_damping_N_s_per_m for s in m.layout.supports])
    t = np.clip((m.pad_x_m - 3.0) / 3.0, 0, 1)
    np.testing.assert_allclose(kb, 100e6 * (1 + 2 * t), rtol=1e-15)
    np.testing.assert_allclose(cb, 80e3 * (1 - 0.5 * t), rtol=1e-15)


def test_random_pads_have_the_requested_statistics_and_repeat_with_the_seed():
    cov, n = 0.2, 20000
    f = correlated_lognormal(n, 0.6, cov, 0.0, seed=7)
    # sampling errors of n independent draws: mean cov / sqrt(n), CoV ~ cov / sqrt(2 n) (x3)
    assert abs(f.mean() - 1) < 3 * cov / np.sqrt(n)
    assert abs(f.std() / f.mean() - cov) < 3 * cov / np.sqrt(2 * n) * 1.5
    g = correlated_lognormal(n, 0.6, cov, 3.0, seed=7)
    lg = np.log(g)
    rho = np.corrcoef(lg[:-1], lg[1:])[0, 1]
    assert abs(rho - np.exp(-0.6 / 3.0)) < 3 / np.sqrt(n)
    spec = [{"kind": "random", "layer": "pad", "coefficient_of_variation": 0.1,
             "correlation_length_m": 2.0, "seed": 3}]
    a, b = model(spec), model(spec)
    np.testing.assert_array_equal(a.pad_laws.a1_kN_per_mm, b.pad_laws.a1_kN_per_mm)
    spec[0]["seed"] = 4
    assert not np.array_equal(model(spec).pad_laws.a1_kN_per_mm, a.pad_laws.a1_kN_per_mm)


# -- the command line and the API ----------------------------------------------------------
def _write(tmp_path, text):
    p = tmp_path / "features.yaml"
    p.write_text(text)
    return str(p)


def test_static_and_receptance_take_features(tmp_path, capsys):
    import json

    from railpad_sim.api import Track
    from railpad_sim.cli import main as cli
    path = _write(tmp_path, "features:\n  - kind: pad\n    positions_m: [60.0]\n"
                            "    stiffness_factor: 0.5\n")
    assert cli.main(["static", "--load", "100000", "--json", "--features", path]) == 0
    soft = json.loads(capsys.readouterr().out)["results"][0]["pads"]
    assert cli.main(["static", "--load", "100000", "--json"]) == 0
    uni = json.loads(capsys.readouterr().out)["results"][0]["pads"]
    ref = Track(features=[{"kind": "pad", "positions_m": [60.0], "stiffness_factor": 0.5}])
    api = ref.static(100e3).preload_N
    at = [p for p in soft if p["x_m"] == 0.0][0]
    assert at["preload_N"] == pytest.approx(api[ref.config.model().middle_pad], rel=1e-12)
    assert at["preload_N"] < [p for p in uni if p["x_m"] == 0.0][0]["preload_N"] - 5e3
    assert cli.main(["receptance", "--freq", "100", "--load", "50000", "--features", path]) == 0
    h_soft = capsys.readouterr().out.splitlines()[1]
    assert cli.main(["receptance", "--freq", "100", "--load", "50000"]) == 0
    assert capsys.readouterr().out.splitlines()[1] != h_soft


@pytest.mark.parametrize("argv", [["static"], ["receptance", "--freq", "100"],
                                  ["pass", "--load", "1e5", "--speed", "20"]])
def test_bad_features_file_is_a_one_line_error(tmp_path, capsys, argv):
    from railpad_sim.cli import main as cli
    path = _write(tmp_path, "features:\n  - kind: pad\n    positions_m: [60.1]\n")
    assert cli.main(argv + ["--features", path]) != 0
    err = capsys.readouterr().err.strip().splitlines()[-1]      # after a mesh-rule note
    assert err.startswith("railpad-sim: error: features[0].positions_m = 60.1 is not allowed")


# -- hanging sleepers --------------------------------------------------------------------------
def _hanging(gap_m, at=SOFT_PAD_M):
    return model([{"kind": "hanging_sleeper", "positions_m": [at], "gap_m": gap_m}])


def test_a_sleeper_hanging_over_a_large_gap_carries_nothing():
    from railpad_sim.model.hanging import ballast_forces_N
    m = _hanging(5e-3)        # 5 mm: far more than the 1 mm or so the load deflects it
    st = solve_static(m, 100e3)
    kb = np.full(21, 100e6)
    kb[10] = 0.0
    u, rail, sleeper = _dense_static(m, 100e3, [PadLaw()] * 21, kb)
    scale = np.max(np.abs(u))
    assert np.max(np.abs(m.pad_displacements_m(st.u_m) - u[rail])) <= TOL * scale
    assert np.max(np.abs(m.sleeper_displacements_m(st.u_m) - u[sleeper])) <= TOL * scale
    assert ballast_forces_N(m, st.u_m)[10] == 0.0 and m.sleeper_displacements_m(st.u_m)[10] < 5e-3


def test_a_zero_gap_is_the_uniform_track():
    st, uni = solve_static(_hanging(0.0), 100e3), solve_static(model([]), 100e3)
    assert np.max(np.abs(st.u_m - uni.u_m)) <= TOL * np.max(np.abs(uni.u_m))
    from railpad_sim.solve.linear import linearise
    a = linearise(_hanging(0.0), st).system
    b = linearise(model([]), uni).system
    for x, y in ((a.stiffness_band, b.stiffness_band), (a.damping_band, b.damping_band)):
        assert np.max(np.abs(x - y)) <= 1e-12 * np.max(np.abs(y))


def test_gap_closure_load_matches_the_hand_calculation():
    from railpad_sim.verification.pages import track_features as page
    outcome = page.PAGE.case("gap_closure").run("tiny")
    assert outcome.passed, outcome.measured


@needs_jit
def test_a_hanging_sleeper_opens_compiled_as_in_the_spec():
    from railpad_sim.model.hanging import BallastGaps
    m = _hanging(0.2e-3)
    st = solve_static(m, 100e3)            # closed under 100 kN; -90 kN opens it
    tr = nonlinear.build(m, st, PadDynamics().relaxation_time_s)
    load = ConstantLoad(100e3 * np.eye(m.n_dofs)[m.load_dof]) + \
        PointLoad(m.n_dofs, m.load_dof, Step(-90e3))
    spec = BatheStepper(tr.system(), 2e-5, load, u0=st.u_m)
    fast = make_stepper(tr.system(), 2e-5, load, u0=st.u_m)
    assert isinstance(fast, compiled.CompiledBandStepper)
    gaps = [[f for f in s.system.internal_forces if isinstance(f, BallastGaps)][0]
            for s in (spec, fast)]
    assert all(g.contact.all() for g in gaps)
    dofs = np.arange(m.n_dofs)
    a, b = spec.advance(400, record_dofs=dofs), fast.advance(400, record_dofs=dofs)
    assert np.max(np.abs(a - b)) <= TOL * np.max(np.abs(a))
    for g in gaps:
        assert g.separations == 1 and not g.contact[0] and g.current_force()[0] == 0.0
    pads = [tr.pads(s.system) for s in (spec, fast)]
    assert pads[0].separations == pads[1].separations
    assert pads[0].min_elastic_N == pytest.approx(pads[1].min_elastic_N, rel=1e-9)
    assert (spec.n_iterations, spec.n_factorizations) == (fast.n_iterations,
                                                          fast.n_factorizations)
    _, _, _, fa = spec.advance_recording(3, [0], internal=True)
    _, _, _, fb = fast.advance_recording(3, [0], internal=True)
    assert fa.shape == fb.shape == (3, 20) and np.max(np.abs(fa - fb)) <= TOL * np.abs(fa).max()


def test_the_example_of_docs_cli_md_is_a_valid_features_file(tmp_path):
    import os
    import re
    doc = open(os.path.join(os.path.dirname(__file__), "..", "docs", "cli.md")).read()
    block = re.search(r"```yaml\n(features:.*?)```", doc, flags=re.S).group(1)
    p = tmp_path / "f.yaml"
    p.write_text(block)
    m = TrackModel(features=load_features(str(p)))
    assert np.asarray(m.pad_laws.a1_kN_per_mm)[100] == 10.0 and not m.uniform
