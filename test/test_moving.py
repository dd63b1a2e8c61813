"""Moving wheels: Hermite loads, static anywhere, wheel mass on Hertz contact, roughness, passes.

Each physics check is against an independent solution (closed form, or the static solve), with
its tolerance argued where it is set.
"""
import dataclasses
import math

import numpy as np
import pytest

from railpad_sim.errors import ConfigError
from railpad_sim.model.pad_dynamics import PadDynamics
from railpad_sim.model.roughness import (
    RandomRoughness,
    check_spectrum,
    iso3095_limit,
    parse,
)
from railpad_sim.model.track import Geometry, TrackModel
from railpad_sim.solve.moving import RailPoints, SpeedProfile, WheelSet, hermite
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.track_config import TrackConfig
from railpad_sim.solve.vehicle_pass import PassSpec, plan
from railpad_sim.solve.wheels import DEFAULT_HERTZ_CONSTANT, hertz_constant
from railpad_sim.verification.pages import moving_wheels as mw
from railpad_sim.verification.pages.moving_loads import BEAM, PEAK_TOL, beam_pass

SHORT = Geometry(bays=40)                       # 24 m: fast, and the checks are self-consistent


def config(geometry=SHORT, **pad_dynamics) -> TrackConfig:
    return TrackConfig(geometry=geometry, pad_dynamics=PadDynamics(**pad_dynamics))


# -- Hermite loads and the static solve anywhere ----------------------------------------------
def test_hermite_load_is_statically_equivalent_and_interpolates_cubics():
    L = 0.3
    xi = np.linspace(0, 1, 7)
    N, dN = hermite(xi, L)
    np.testing.assert_allclose(N[:, 0] + N[:, 2], 1.0, atol=1e-15)        # sum of forces = P
    np.testing.assert_allclose(N[:, 1] + N[:, 3] + L * N[:, 2], L * xi, atol=1e-15)  # moment
    # a cubic w(x) = x^3 - 2 x is reproduced exactly from its nodal values and slopes
    def w(x):
        return x ** 3 - 2 * x

    def dw(x):
        return 3 * x ** 2 - 2
    nodal = np.array([w(0), dw(0), w(L), dw(L)])
    np.testing.assert_allclose(N @ nodal, w(xi * L), atol=1e-15)
    np.testing.assert_allclose(dN @ nodal, dw(xi * L), atol=1e-14)


def test_static_load_vector_at_a_node_equals_the_point_load():
    model = TrackModel(geometry=SHORT)
    x = model.load_x_m
    a = solve_static(model, 80e3)
    b = solve_static(model, 80e3, load_vector=RailPoints(model).load_vector([x], [80e3]))
    np.testing.assert_allclose(b.u_m, a.u_m, rtol=0, atol=1e-15)


def test_static_load_between_nodes_converges_to_the_point_load_under_refinement():
    # A load at x between nodes of a coarse mesh (q = 2) against the same load on a node of a
    # mesh refined so that x is a node (q = 8): the consistent Hermite load gives the exact beam
    # deflection at the nodes for a cubic field inside the loaded element, so pad forces agree
    # to the mesh's own error (Hermite elements: < 1e-4 here).
    x_off = 0.6 * 3 / 8
    coarse = TrackModel(geometry=SHORT)
    fine = TrackModel(geometry=dataclasses.replace(SHORT, elements_per_bay=8,
                                                   load_offset_m=x_off))
    xc = coarse.load_x_m + x_off
    a = solve_static(coarse, 90e3, load_vector=RailPoints(coarse).load_vector([xc], [90e3]))
    b = solve_static(fine, 90e3)
    np.testing.assert_allclose(a.preload_N, b.preload_N, rtol=1e-4)


def test_static_load_vector_of_the_wrong_shape_is_refused():
    model = TrackModel(geometry=SHORT)
    with pytest.raises(ValueError, match="load_vector"):
        solve_static(model, 1.0, load_vector=np.ones(3))


# -- the speed table, the wheel set and bad input --------------------------------------------
def test_speed_table_integrates_exactly():
    sp = SpeedProfile((0.0, 1.0, 3.0), (10.0, 20.0, 20.0))
    assert sp.distance(1.0) == pytest.approx(15.0)
    assert sp.distance(3.0) == pytest.approx(55.0)
    assert sp.distance(4.0) == pytest.approx(75.0)
    for s in (0.0, 7.0, 15.0, 40.0, 80.0):
        assert sp.distance(sp.time_to(s)) == pytest.approx(s, abs=1e-12)


@pytest.mark.parametrize("times, speeds, field", [
    ((0.0, 1.0), (10.0, 0.0), "speed[1]"),
    ((0.0, 1.0), (-3.0, 5.0), "speed[0]"),
    ((0.0, 0.0), (3.0, 5.0), "speed times"),
])
def test_bad_speed_tables_are_refused_naming_the_field(times, speeds, field):
    with pytest.raises(ConfigError) as e:
        SpeedProfile(times, speeds)
    assert e.value.field == field and "\n" not in str(e.value)


def test_axle_spacing_that_does_not_fit_is_refused():
    cfg = config()
    wheels = WheelSet((0.0, 2.5, 15.0), (1e3,) * 3, 12.0, SpeedProfile.constant(10.0))
    with pytest.raises(ConfigError) as e:
        plan(cfg, PassSpec(wheels))
    assert e.value.field == "--wheels/--start" and "bays kept free" in str(e.value)
    with pytest.raises(ConfigError, match="--distance"):
        plan(cfg, PassSpec(WheelSet((0.0,), (1e3,), 12.0, SpeedProfile.constant(1.0)),
                           end_m=23.0))


# -- Hertz constant ----------------------------------------------------------------------------
def test_hertz_constant_reduces_to_the_sphere_and_default_is_documented_value():
    # equal radii: crossed cylinders of radius R touch like a sphere of radius R on a plane,
    # C_H = 4/3 E* sqrt(R) exactly; a hair apart the elliptic-integral branch must agree (it is
    # continuous at e -> 0)
    Estar = 210e9 / (2 * (1 - 0.09))
    sphere = 4 / 3 * Estar * math.sqrt(0.46)
    assert hertz_constant(0.46, 0.46) == pytest.approx(sphere, rel=1e-12)
    assert hertz_constant(0.46, 0.46 * (1 + 1e-6)) == pytest.approx(sphere, rel=1e-5)
    # and the default against Hertz's integrals by quadrature (the verification case)
    assert DEFAULT_HERTZ_CONSTANT == pytest.approx(mw.hertz_by_quadrature(0.46, 0.30, 210e9, 0.3),
                                                   rel=mw.HERTZ_RTOL)
    assert hertz_constant(0.46, 0.2) == pytest.approx(mw.hertz_by_quadrature(0.46, 0.2, 210e9,
                                                                             0.3), rel=1e-8)


# -- moving force on a simply supported beam: the modal series --------------------------------
def test_moving_force_on_simply_supported_beam_matches_modal_series():
    # 25 m beam, EI 2.1e7 N m^2, 78.5 kg/m, 1 kN at 10 m/s (the case), no pads: the
    # track model's rail alone is a simply supported beam. The load enters at x = 0 on a beam
    # at rest (the series' initial condition). 50 Hermite elements represent the first modes
    # to < 1e-5, and dt = 1 ms resolves the first mode (0.77 s period) with Bathe's error
    # ~ (w dt)^2 / 12 < 1e-5, so the 1 % bound is loose against the discretisation; it fails
    # on any wrong shape function, sign, speed or time.
    t, fe, exact = beam_pass()
    P, L, EI = BEAM["P"], BEAM["L"], BEAM["EI"]
    peak_fe, peak_exact = fe.max(), exact.max()
    assert abs(peak_fe / peak_exact - 1) < PEAK_TOL, (peak_fe, peak_exact)
    assert peak_exact > 1.05 * P * L ** 3 / (48 * EI)       # a dynamic amplification exists
    assert np.max(np.abs(fe - exact)) < 0.01 * peak_exact


# -- quasi-static pass against the static solve ---------------------------------------------
@pytest.mark.parametrize("wheel_model", ["force", "hertz"])
def test_quasi_static_pass_equals_static_solve_anywhere(wheel_model):
    # the verification case's pass (moving_wheels.QUASI_STATIC_WHY has the argument)
    r = mw.quasi_static_pass(wheel_model)
    assert r.rows == 12
    assert r.worst < mw.QUASI_STATIC_RTOL, r.worst
    if wheel_model == "hertz":
        assert r.contact < 1e-3 and r.losses == 0


# -- roughness -------------------------------------------------------------------------------
def test_iso3095_spectrum_ships_and_missing_bands_are_refused():
    lam, lev = iso3095_limit()
    assert lam.size == 22 and lev[0] == 17.1 and lev[-1] == -11.0
    check_spectrum(lam, lev)
    keep = np.ones(lam.size, dtype=bool)
    keep[5] = False
    with pytest.raises(ConfigError) as e:
        check_spectrum(lam[keep], lev[keep], "iso")
    assert "bands" in e.value.field and "0.125" in str(e.value) and "\n" not in str(e.value)


def test_random_roughness_reproduces_its_band_levels_and_is_seeded():
    # every band's level within 0.1 dB of the target (moving_wheels.ISO_WHY)
    lam, lev, got = mw.random_roughness_levels(seed=3)
    assert np.max(np.abs(got - lev)) < mw.ISO_LEVEL_DB, (got, lev)
    x = np.arange(0, 0.05, 1e-3)
    r = RandomRoughness(lam, lev, seed=3)(x, 0.0)
    np.testing.assert_allclose(RandomRoughness(lam, lev, seed=3)(x, 0), r, rtol=1e-12,
                               atol=1e-18)
    assert not np.array_equal(RandomRoughness(lam, lev, seed=4)(x, 0), r)


@pytest.mark.parametrize("spec, field", [
    ("sine:0.05", "--roughness"), ("dip:-1:0.1:3", "--roughness dip depth_m"),
    ("flat:1e-3:5:10", "--roughness flat length_m"), ("bumpy", "--roughness"),
    ("random:/nonexistent.csv", "--roughness spectrum file"),
])
def test_bad_roughness_specs_are_one_line_errors(spec, field):
    with pytest.raises(ConfigError) as e:
        parse(spec)
    assert e.value.field == field and "\n" not in str(e.value)


def test_small_sinusoidal_roughness_force_equals_receptance_formula():
    # the fitted contact force of each half bay within the formula's range there, widened by
    # 5 % (moving_wheels.ROUGHNESS_WHY); the run itself asserts no loss of contact
    r = mw.roughness_response()
    assert len(r) == 2
    for z, lo, hi in r:
        assert lo * (1 - mw.ROUGHNESS_WIDEN) <= z <= hi * (1 + mw.ROUGHNESS_WIDEN), (z, lo, hi)


def test_smooth_pass_contact_force_spectrum_peaks_at_sleeper_passing():
    # A smooth rail on discrete pads: the support stiffness under the wheel varies with period
    # d / v, so the contact force's spectrum (mean removed, after the start) peaks at v / d.
    peak, vd = mw.sleeper_passing(30.0)
    assert peak == pytest.approx(vd, rel=mw.SLEEPER_RTOL)


def test_wheel_flat_loses_contact_and_gains_no_energy():
    # E(t) - E(0) - W_in(t) <= 0 up to W_in's quadrature (moving_wheels.FLAT_WHY)
    r = mw.wheel_flat_pass()
    assert r.losses >= 1 and r.in_contact                  # left the rail, landed
    assert r.fed_in_J > 1.0                                # the flat fed energy in
    assert r.gain_J <= mw.FLAT_GAIN_MAX * r.fed_in_J, r
