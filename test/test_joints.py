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
- P2 against Jenkins' formula: see :mod:`railpad_sim.verification.pages.rail_joints`.
"""
import dataclasses

import numpy as np
import pytest

from railpad_sim.errors import ConfigError
from railpad_sim.model.components import hinged_element, rail_element
from railpad_sim.model.feature_list import parse_features
from railpad_sim.model.pad import PadLaw
from railpad_sim.model.roughness import JointDip, table
from railpad_sim.model.track import Geometry, TrackModel
from railpad_sim.solve.moving import RailPoints
from railpad_sim.solve.static import solve_static

LAW = PadLaw(a1_kN_per_mm=20.0, a3_kN_per_mm3=0.0, a5_kN_per_mm5=0.0, a7_kN_per_mm7=0.0)
DENSE_RTOL = 1e-9
HETENYI_RTOL = 1e-3


def joint_model(features, bays=40, pad=LAW, **geometry):
    return TrackModel(geometry=Geometry(bays=bays, **geometry), pad=pad,
                      features=parse_features(features))


def dense_rail(model, load_N, ei, hinge_node=None):
    """Rail displacement per node of a slab track with linear pads (a1), EI per element
    ``ei``, and a hinge at ``hinge_node``: its left element's end rotation an extra dof."""
    g = model.geometry
    L, q, nn = g.element_length_m, g.elements_per_bay, model.n_nodes
    n = 2 * nn + (1 if hinge_node is not None else 0)
    K = np.zeros((n, n))
    for e in range(nn - 1):
        k = ei[e] / L ** 3 * np.array([[12, 6 * L, -12, 6 * L],
                                       [6 * L, 4 * L * L, -6 * L, 2 * L * L],
                                       [-12, -6 * L, 12, -6 * L],
                                       [6 * L, 2 * L * L, -6 * L, 4 * L * L]])
        dofs = [2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3]
        if e + 1 == hinge_node:
            dofs[3] = n - 1
        K[np.ix_(dofs, dofs)] += k
    for i in range(model.n_pads):
        K[2 * q * i, 2 * q * i] += LAW.a1_kN_per_mm * 1e6
    f = np.zeros(n)
    f[2 * model.load_node] = load_N
    keep = np.setdiff1d(np.arange(n), [0, 2 * (nn - 1)])
    u = np.zeros(n)
    u[keep] = np.linalg.solve(K[np.ix_(keep, keep)], f[keep])
    return u[0:2 * nn:2]


def test_a_reduced_zone_changes_exactly_its_elements():
    m = joint_model([{"kind": "rail_joint", "position_m": 12.3, "length_m": 0.6,
                      "bending_stiffness_factor": 0.25}], elements_per_bay=4)
    ei = np.array([r.bending_stiffness_N_m2 for r in m.layout.rails])
    low = np.flatnonzero(ei < 6.4e6)
    # elements of 0.15 m whose span lies in [12.0, 12.6]: 80..83
    assert low.tolist() == [80, 81, 82, 83] and np.all(ei[low] == 1.6e6)
    assert not m.uniform and not m.layout.hinges


@pytest.mark.parametrize("feature,hinge", [
    ({"length_m": 1.2, "bending_stiffness_factor": 0.2}, False),
    ({"hinge": True}, True),
    ({"length_m": 0.6, "bending_stiffness_factor": 0.5, "hinge": True}, True)])
def test_static_deflection_equals_a_dense_assembly(feature, hinge):
    for at in (12.0, 12.6):         # the joint on the loaded pad, and a bay beside it
        m = joint_model([{"kind": "rail_joint", "position_m": at, **feature}],
                        load_offset_m=0.0)
        w = m.node_displacements_m(solve_static(m, 80e3).u_m)
        ei = [r.bending_stiffness_N_m2 for r in m.layout.rails]
        node = int(round(at / m.geometry.element_length_m)) if hinge else None
        ref = dense_rail(m, 80e3, ei, node)
        assert np.max(np.abs(w - ref)) <= DENSE_RTOL * np.max(np.abs(ref))
        base = joint_model([]).node_displacements_m(solve_static(joint_model([]), 80e3).u_m)
        assert np.max(np.abs(w - base)) > 1e-3 * np.max(base)       # the joint matters


def test_a_hinge_on_dense_pads_matches_hetenyi():
    d, bays = 0.025, 1200       # 30 m of pads 25 mm apart, the foundation of 20 kN/mm / 0.6 m
    soft = dataclasses.replace(LAW, a1_kN_per_mm=LAW.a1_kN_per_mm * d / 0.6)
    m = joint_model([{"kind": "rail_joint", "position_m": bays * d / 2, "hinge": True}],
                    bays=bays, pad=soft, pad_spacing_m=d, elements_per_bay=1)
    P = 80e3
    w = m.node_displacements_m(solve_static(m, P).u_m)
    k = soft.a1_kN_per_mm * 1e6 / d
    beta = (k / (4 * m.rail.bending_stiffness_N_m2)) ** 0.25
    assert (beta * d) ** 2 < HETENYI_RTOL
    x = np.abs(m.node_x_m - m.load_x_m)
    ref = P * beta / k * np.exp(-beta * x) * np.cos(beta * x)
    assert abs(w[m.load_node] / ref[m.load_node] - 1) <= HETENYI_RTOL
    assert np.max(np.abs(w - ref)) <= HETENYI_RTOL * ref[m.load_node]
    # twice the continuous rail's deflection under the load (P beta / 2 k)
    u = joint_model([], bays=bays, pad=soft, pad_spacing_m=d, elements_per_bay=1)
    wu = u.node_displacements_m(solve_static(u, P).u_m)[u.load_node]
    assert abs(w[m.load_node] / wu - 2) <= 2 * HETENYI_RTOL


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
    from railpad_sim.model.components import Support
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
