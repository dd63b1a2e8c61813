"""Rail joints (feature ``rail_joint``): a zone of reduced bending stiffness, a hinge, a dip.

Checks and tolerances:

- the static deflection with a reduced-EI zone and with a hinge against a dense assembly
  written here (Hermite elements, EI per element; the hinge as a node with *two* rotation
  dofs, one per side, an independent way of releasing the moment): 1e-9 of the largest
  displacement (the same discrete model; dense LU of a matrix of condition ~1e7: rounding);
- the hinge against Hetenyi's closed form (a load P on a hinge of an infinite beam on a
  Winkler foundation: each half a semi-infinite beam loaded by P/2 at its free end, ``w(x) =
  (P beta / k) exp(-beta x) cos(beta x)``, twice the continuous beam's deflection under the
  load) on pads 25 mm apart (beta = 1.07 /m): lumping the foundation into springs errs by
  O((beta d)^2) = 7e-4 (measured 3.3e-3 at beta d = 0.1, so ~0.33 (beta d)^2: 2.4e-4 here),
  the truncation at 15 m each side by exp(-beta 15) = 1e-7; tolerance 1e-3 of the load
  point's;
- the dipped joint's profile (two straight lines, total angle 2 alpha) and a pass over it on
  the compiled backend against the specification, 1e-10 of each output's range (as in
  test_compiled_wheels.py);
- P2 against Jenkins' formula with the track's equivalent stiffness, mass and damping: 15 % of
  the dynamic increment, its trend with speed 5 % (argued in
  :mod:`railpad_sim.verification.pages.rail_joints`, whose values the tests import).
"""
import dataclasses

import numpy as np
import pytest

from railpad_sim.errors import ConfigError
from railpad_sim.model.components import Support, hinged_element, rail_element
from railpad_sim.model.feature_list import parse_features
from railpad_sim.model.roughness import JointDip, table
from railpad_sim.model.track import Geometry, TrackModel
from railpad_sim.solve import vehicle_pass
from railpad_sim.solve.backends import compiled
from railpad_sim.solve.bathe import BatheStepper, NewtonStepSettings
from railpad_sim.solve.moving import RailPoints, SpeedProfile, WheelSet
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.stepper import make_stepper
from railpad_sim.verification.pages import rail_joints as rj
from railpad_sim.verification.pages.rail_joints import (
    DENSE_RTOL,
    HETENYI_RTOL,
    JOINTS,
    JOINTS_AT_M,
    LOAD_N,
    dense_rail,
    joint_model,
)

needs_jit = pytest.mark.skipif(not compiled.AVAILABLE, reason=compiled.REASON or "no numba")
TOL = 1e-10


def test_a_reduced_zone_changes_exactly_its_elements():
    m = joint_model([{"kind": "rail_joint", "position_m": 12.3, "length_m": 0.6,
                      "bending_stiffness_factor": 0.25}], elements_per_bay=4)
    ei = np.array([r.bending_stiffness_N_m2 for r in m.layout.rails])
    low = np.flatnonzero(ei < 6.4e6)
    # elements of 0.15 m whose span lies in [12.0, 12.6]: 80..83
    assert low.tolist() == [80, 81, 82, 83] and np.all(ei[low] == 1.6e6)
    assert not m.uniform and not m.layout.hinges


@pytest.mark.parametrize("feature,hinge", JOINTS)
def test_static_deflection_equals_a_dense_assembly(feature, hinge):
    base = joint_model([]).node_displacements_m(solve_static(joint_model([]), LOAD_N).u_m)
    for at in JOINTS_AT_M:         # the joint on the loaded pad, and a bay beside it
        m = joint_model([{"kind": "rail_joint", "position_m": at, **feature}])
        w = m.node_displacements_m(solve_static(m, LOAD_N).u_m)
        ei = [r.bending_stiffness_N_m2 for r in m.layout.rails]
        node = int(round(at / m.geometry.element_length_m)) if hinge else None
        ref = dense_rail(m, LOAD_N, ei, node)
        assert np.max(np.abs(w - ref)) <= DENSE_RTOL * np.max(np.abs(ref))
        assert np.max(np.abs(w - base)) > 1e-3 * np.max(base)       # the joint matters


def test_a_hinge_on_dense_pads_matches_hetenyi():
    h = rj.hetenyi()
    assert (h["beta"] * rj.HINGE_D_M) ** 2 < HETENYI_RTOL
    assert h["error"] <= HETENYI_RTOL
    # twice the continuous rail's deflection under the load (P beta / 2 k)
    assert abs(h["ratio"] - 2) <= 2 * HETENYI_RTOL


def test_dipped_joint_p2_matches_jenkins_and_grows_with_speed():
    rows = rj.p2_rows("tiny")
    for r in rows:
        assert abs(r["error"]) <= rj.P2_RTOL, r
        assert r["losses"] == 0
    lo, hi = rows[0], rows[-1]
    ratio = (hi["P2"] - rj.P2_LOAD_N) / (lo["P2"] - rj.P2_LOAD_N)
    assert abs(ratio / (hi["v"] / lo["v"]) - 1) <= rj.TREND_RTOL
    # P1, the high-frequency peak, comes first and above P2 at the higher speed
    assert hi["P1"] > hi["P2"] and hi["x1"] < hi["x2"]


@needs_jit
def test_pass_over_a_dipped_hinged_joint_compiled_equals_the_spec(monkeypatch):
    feat = parse_features([{"kind": "rail_joint", "position_m": 12.3, "length_m": 0.6,
                            "bending_stiffness_factor": 0.5, "hinge": True,
                            "dip_angle_rad": 0.005, "dip_half_length_m": 0.3}])
    # the absolute convergence test only: with the default relative one (1e-3 of the pads'
    # force change over the step) this pass meets a convergence decision that the two
    # backends take differently (a jump of 5 mN in 100 kN, 5e-8, at 12.03 m; before it they
    # agree to 1e-12), so the 1e-10 comparison is made where no threshold moves with the
    # state, and the default settings are held to the Newton tolerance's share (1e-6)
    base = dataclasses.replace(rj.p2_config(), features=feat)
    exact = dataclasses.replace(base, stepping=NewtonStepSettings(relative_tolerance=0.0))
    # from the dip's entry over the hinge, 30 m/s: 1000 steps
    spec = vehicle_pass.PassSpec(WheelSet((0.0,), (100e3,), 11.95, SpeedProfile.constant(
        30.0)), end_m=12.7, output_every=5)
    made = {}

    def picked(system, dt, load, **kw):
        made["s"] = make_stepper(system, dt, load, **kw)
        return made["s"]
    for cfg, tol in ((exact, TOL), (base, 1e-6)):
        monkeypatch.setattr(vehicle_pass, "make_stepper", lambda s, dt, load, **kw:
                            BatheStepper(s, dt, load, **kw))
        a = vehicle_pass.run(cfg, spec)
        monkeypatch.setattr(vehicle_pass, "make_stepper", picked)
        b = vehicle_pass.run(cfg, spec)
        assert isinstance(made["s"], compiled.CompiledBandStepper)
        for name in ("contact_force_N", "rail_displacement_m", "pad_force_N",
                     "pad_peak_force_N"):
            x, y = getattr(a, name), getattr(b, name)
            assert np.nanmax(np.abs(x - y)) <= tol * np.nanmax(np.abs(x)), (name, tol)
        if tol == TOL:
            assert a.newton_iterations_per_substep == b.newton_iterations_per_substep
    # the joint is felt: the contact force departs from the static load by > 10 %
    assert np.ptp(a.contact_force_N) > 0.1 * 100e3
    assert [f.description for f in a.features] == [
        "rail_joint(position_m=12.3, length_m=0.6, bending_stiffness_factor=0.5, hinge=True, "
        "dip_angle_rad=0.005, dip_half_length_m=0.3)"]
    assert "joint dip" in a.roughness


def test_hinged_element_has_no_end_moment_and_its_points_follow_it():
    rail = TrackModel().rail
    K, M = hinged_element(rail, 0.3)
    K0, _ = rail_element(rail, 0.3)
    assert np.all(K[3] == 0) and np.all(K[:, 3] == 0) and np.all(M[3] == 0)
    # the propped cantilever: a unit end deflection with the left end clamped needs 3 EI / L^3
    assert K[2, 2] == pytest.approx(3 * rail.bending_stiffness_N_m2 / 0.3 ** 3, rel=1e-12)
    assert np.linalg.eigvalsh(M[:3, :3]).min() > 0
    m = joint_model([{"kind": "rail_joint", "position_m": 12.0, "hinge": True}])
    u = solve_static(m, 80e3).u_m
    pts = RailPoints(m)
    x = np.linspace(11.4, 12.6, 25)
    np.testing.assert_allclose(pts.displacement(u, x), m.displacement_operator(x) @ u,
                               rtol=0, atol=1e-15)
    # the rail is continuous at the hinge and kinks there: slopes either side differ
    s = pts.slope(u, [12.0 - 1e-9, 12.0 + 1e-9])
    assert abs(s[0] - s[1]) > 1e-4 and abs(pts.displacement(u, [12.0 - 1e-9])[0]
                                            - pts.displacement(u, [12.0 + 1e-9])[0]) < 1e-12


def test_rail_points_on_a_ballasted_track_use_the_rail_dofs():
    """The sleeper dofs sit between the nodes' (w, theta): a point's rows must skip them."""
    m = TrackModel(geometry=Geometry(bays=4), support=Support(type="ballasted"))
    pts = RailPoints(m)
    w, th, _ = m.dof_map
    for e in range(m.n_elements):
        want = [m.free_index(int(g)) for g in (w[e], th[e], w[e + 1], th[e + 1])]
        assert pts.element_dofs[e].tolist() == want
    u = np.arange(m.n_dofs, dtype=float)
    np.testing.assert_allclose(pts.displacement(u, m.node_x_m[1:-1]),
                               m.node_displacements_m(u)[1:-1])


def test_the_dip_is_two_straight_lines_of_total_angle_two_alpha():
    dip = JointDip(0.005, 0.5, 12.3)
    x = np.array([11.0, 11.8, 12.05, 12.3, 12.55, 12.8, 13.5])
    np.testing.assert_allclose(dip(x, 0.0), [0, 0, -0.00125, -0.0025, -0.00125, 0, 0],
                               atol=1e-15)
    slopes = np.diff(dip(np.array([12.2, 12.3, 12.4]), 0.0)) / 0.1
    assert slopes[1] - slopes[0] == pytest.approx(2 * 0.005)          # the kink at the joint
    X = np.array([[12.3, 11.0], [12.05, 12.55]])
    np.testing.assert_allclose(table(dip, X, np.zeros(2)), dip(X, 0.0))
    m = joint_model([{"kind": "rail_joint", "position_m": 12.3, "dip_angle_rad": 0.005,
                      "dip_half_length_m": 0.5}])
    assert m.feature_roughness == (dip,)
    # the geometry leaves the statics as they are
    u = joint_model([])
    np.testing.assert_array_equal(solve_static(m, 80e3).u_m, solve_static(u, 80e3).u_m)


@pytest.mark.parametrize("feature,field,text", [
    ({"position_m": 30.0}, "features[0].position_m", "< 24"),
    ({"position_m": 12.0, "bending_stiffness_factor": 0.5, "length_m": 0.1},
     "features[0].length_m", "at least one rail element"),
    ({"position_m": 12.0, "bending_stiffness_factor": 1.5, "length_m": 1.0},
     "features[0].bending_stiffness_factor", "<= 1"),
    ({"position_m": 12.1, "hinge": True}, "features[0].position_m", "a rail node"),
    ({"position_m": 12.0, "hinge": "yes"}, "features[0].hinge", "true or false"),
    ({"position_m": 12.0, "dip_angle_rad": 0.01}, "features[0].dip_half_length_m", "> 0"),
    ({"position_m": 12.0, "dip_angle_rad": 0.5, "dip_half_length_m": 1},
     "features[0].dip_angle_rad", "<= 0.1"),
    ({"position_m": 12.0, "gap_m": 1}, "features[0].gap_m", "a key of a rail_joint"),
])
def test_bad_joints_are_one_line_errors(feature, field, text):
    with pytest.raises(ConfigError) as e:
        joint_model([{"kind": "rail_joint", **feature}])
    assert e.value.field == field and text in str(e.value) and "\n" not in str(e.value)


def test_two_joints_may_not_share_an_element():
    with pytest.raises(ConfigError, match="overlap"):
        joint_model([{"kind": "rail_joint", "position_m": 12.0, "length_m": 1.2,
                      "bending_stiffness_factor": 0.5},
                     {"kind": "rail_joint", "position_m": 12.6, "length_m": 0.6,
                      "bending_stiffness_factor": 0.5}])


def test_features_describe_themselves():
    f = parse_features([{"kind": "rail_joint", "position_m": 12.0, "hinge": True}])[0]
    assert f.describe() == "rail_joint(position_m=12.0, hinge=True)"
    assert dataclasses.replace(f, hinge=False).describe() == "rail_joint(position_m=12.0)"


def test_a_slow_pass_on_a_ballasted_track_loads_the_rail_not_the_sleepers():
    """The wheel's load at a node equals the track's own point load there (its load dof, not
    RailPoints): a 0.5 m/s pass (nonlinear pads, tau 1 ms, the wheel's force prescribed),
    rows where the wheel stands on a node, the pad forces near it against solve_static with
    the load offset to that node, within 1 % (the quasi-static tolerance of the
    moving_wheels page: inertia and the pads' relaxation at 0.5 m/s)."""
    from railpad_sim.model.pad_dynamics import PadDynamics
    from railpad_sim.solve.track_config import TrackConfig
    cfg = TrackConfig(geometry=Geometry(bays=40), support=Support(type="ballasted"),
                      pad_dynamics=PadDynamics(dynamic_model="nonlinear",
                                               relaxation_time_s=1e-3))
    start = 11.7                                     # a node; nodes every 0.3 m = 600 steps
    spec = vehicle_pass.PassSpec(WheelSet((0.0,), (90e3,), start, SpeedProfile.constant(0.5)),
                                 pad_model="nonlinear", wheel_model="force", dt_s=1e-3,
                                 end_m=start + 0.6, output_every=600)
    r = vehicle_pass.run(cfg, spec)
    near = slice(16, 25)
    assert r.time_s.size == 2
    for row in range(r.time_s.size):
        x = r.wheel_x_m[row, 0]
        at = TrackModel(geometry=Geometry(bays=40, load_offset_m=round(x - 12.0, 9)),
                        support=cfg.support)
        st = solve_static(at, 90e3)
        np.testing.assert_allclose(r.pad_force_N[row, near], st.preload_N[near], rtol=1e-2)
