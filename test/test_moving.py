"""Moving wheels: Hermite loads, static anywhere, wheel mass on Hertz contact, roughness, passes.

Each physics check is against an independent solution (closed form, or the static solve), with
its tolerance argued where it is set.
"""
import dataclasses
import math

import numpy as np
import pytest

from railpad_sim.bathe import BatheStepper
from railpad_sim.config import TrackConfig
from railpad_sim.errors import ConfigError
from railpad_sim.moving import RailPoints, SpeedProfile, WheelSet, hermite
from railpad_sim.pad_dynamics import PadDynamics
from railpad_sim.roughness import (
    RandomRoughness,
    Sinusoid,
    WheelFlat,
    check_spectrum,
    iso3095_limit,
    parse,
)
from railpad_sim.static import solve_static
from railpad_sim.track import Geometry, TrackModel
from railpad_sim.vehicle_pass import PassSpec, plan, run
from railpad_sim.verification.pages.moving_loads import BEAM, PEAK_TOL, beam_pass
from railpad_sim.wheels import DEFAULT_HERTZ_CONSTANT, HertzWheels, hertz_constant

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
    assert DEFAULT_HERTZ_CONSTANT == pytest.approx(9.41e10, rel=2e-3)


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
    # 0.5 m/s over 1.2 bays with nonlinear pads relaxing fast (tau = 1 ms: the static law holds
    # to tau * rate, ~0.1 %), pad damping c x' ~ 40 N and inertia negligible: the pad forces at
    # every wheel position, on pads and between them, are the static solve's with the load
    # there. 1 % is the bound; the error measured is ~0.1 %.
    cfg = config(dynamic_model="nonlinear", relaxation_time_s=1e-3)
    model = cfg.model()
    start = model.pad_x_m[20] - 0.1
    wheels = WheelSet((0.0,), (90e3,), start, SpeedProfile.constant(0.5))
    spec = PassSpec(wheels, pad_model="nonlinear", wheel_model=wheel_model, dt_s=1e-3,
                    end_m=start + 0.72, output_every=120)
    res = run(cfg, spec)
    near = slice(16, 26)
    worst = 0.0
    for r in range(res.time_s.size):
        x = res.wheel_x_m[r, 0]
        st = solve_static(model, 90e3, load_vector=RailPoints(model).load_vector([x], [90e3]))
        rel = np.abs(res.pad_force_N[r, near] / st.preload_N[near] - 1)
        worst = max(worst, float(rel.max()))
    assert res.time_s.size == 12
    assert worst < 0.01, worst
    if wheel_model == "hertz":
        assert np.allclose(res.contact_force_N, 90e3, rtol=1e-3)
        assert res.losses_of_contact.sum() == 0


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
    # The profile sampled at 1 mm over 60 m (Nyquist 2 mm, below the shortest band's lower
    # edge), band powers from the Hann-windowed periodogram: every band's level within 0.1 dB
    # of the target. The components sit at least 1.4 % of k inside their band edges, more than
    # the window's main lobe (4 bins of 1/60 m^-1) for all but the two longest bands, where the
    # leakage measured is < 0.01 dB; a wrong amplitude, band placement or dB convention fails.
    lam, lev = iso3095_limit()
    rough = RandomRoughness(lam, lev, seed=3)
    x = np.arange(0, 60.0, 1e-3)
    r = rough(x, 0.0)
    win = np.hanning(x.size)
    spec = np.abs(np.fft.rfft(r * win)) ** 2 * 2 / x.size ** 2 / np.mean(win ** 2)
    k = np.fft.rfftfreq(x.size, 1e-3)                       # 1/m
    for lam_c, level in zip(lam, lev):
        band = (k >= 10 ** -0.05 / lam_c) & (k < 10 ** 0.05 / lam_c)
        got = 10 * np.log10(spec[band].sum() / 1e-12)     # mean square re (1 um)^2
        assert abs(got - level) < 0.1, (lam_c, got, level)
    np.testing.assert_allclose(RandomRoughness(lam, lev, seed=3)(x[:50], 0), r[:50], rtol=1e-12,
                               atol=1e-18)
    assert not np.array_equal(RandomRoughness(lam, lev, seed=4)(x[:50], 0), r[:50])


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
    # Linearised pads, wheel 600 kg on Hertz contact under 80 kN, 2 um x 12 mm roughness at
    # 6 m/s (f = 500 Hz): the force is r / |alpha_rail + alpha_wheel + alpha_contact| with
    # alpha_wheel = -1 / (m w^2), alpha_contact = 1 / k_H (Hertz linearised at the static
    # compression) and alpha_rail the rail's point receptance at the contact point. alpha_rail
    # varies over a bay (on a pad vs mid-span): the amplitude measured over each half bay must
    # lie within the range the formula gives over that stretch, widened by 5 %.
    from scipy.linalg import solve_banded

    from railpad_sim import banded
    from railpad_sim.linear import linearise
    from railpad_sim.steady import fit_harmonic
    cfg = config()
    model = cfg.model()
    v, lam, amp, P, mass = 6.0, 0.012, 2e-6, 80e3, 600.0
    f = v / lam
    start = model.pad_x_m[20] - 0.3
    wheels = WheelSet((0.0,), (P,), start, SpeedProfile.constant(v))
    spec = PassSpec(wheels, pad_model="linearised", wheel_model="hertz", wheel_mass_kg=mass,
                    roughness=Sinusoid(lam, amp), dt_s=5e-5, end_m=start + 0.6 + 0.3)
    res = run(cfg, spec)
    # receptance model, the same linearised system the pass runs on
    points = RailPoints(model)
    lin = linearise(model, solve_static(model, P, load_vector=points.load_vector([start], [P])))
    bw = lin.system.bandwidth
    w = 2 * np.pi * f
    A = banded.to_general(lin.system.stiffness_band) - w * w * banded.to_general(
        lin.system.mass_band)
    C = np.zeros_like(A)
    C[bw] = lin.system.damping_band[0]
    A = A + 1j * w * C
    kH = 1.5 * DEFAULT_HERTZ_CONSTANT * (P / DEFAULT_HERTZ_CONSTANT) ** (1 / 3)

    def predicted(x):
        dofs, wts = points.rows([x])
        rhs = np.zeros(model.n_dofs, dtype=complex)
        rhs[dofs[0][dofs[0] >= 0]] = wts[0][dofs[0] >= 0]
        a_rail = rhs.real @ solve_banded((bw, bw), A, rhs)
        return amp / abs(a_rail - 1 / (mass * w * w) + 1 / kH)

    t, F, x = res.time_s, res.contact_force_N[:, 0], res.wheel_x_m[:, 0]
    checked = 0
    for lo in start + 0.3 + 0.3 * np.arange(2):            # two half bays after settling
        sel = (x >= lo) & (x < lo + 0.3)
        z, _ = fit_harmonic(t[sel], F[sel], f)
        pred = [predicted(xx) for xx in np.linspace(lo, lo + 0.3, 7)]
        assert min(pred) * 0.95 <= abs(z) <= max(pred) * 1.05, (abs(z), min(pred), max(pred))
        checked += 1
    assert checked == 2 and res.losses_of_contact.sum() == 0


def test_smooth_pass_contact_force_spectrum_peaks_at_sleeper_passing():
    # A smooth rail on discrete pads: the support stiffness under the wheel varies with period
    # d / v, so the contact force's spectrum (mean removed, after the start) peaks at v / d.
    cfg = config(dynamic_model="nonlinear")
    model = cfg.model()
    v = 30.0
    start = 7.0
    wheels = WheelSet((0.0,), (100e3,), start, SpeedProfile.constant(v))
    spec = PassSpec(wheels, pad_model="nonlinear", wheel_model="hertz", dt_s=1e-4,
                    end_m=start + 9.6)
    res = run(cfg, spec)
    keep = res.wheel_x_m[:, 0] > start + 2.4
    F = res.contact_force_N[keep, 0]
    F = (F - F.mean()) * np.hanning(F.size)
    spectrum = np.abs(np.fft.rfft(F, 8 * F.size))
    freq = np.fft.rfftfreq(8 * F.size, 1e-4)
    peak = freq[5:][np.argmax(spectrum[5:])]
    assert peak == pytest.approx(v / model.geometry.pad_spacing_m, rel=0.03)


def test_wheel_flat_loses_contact_and_gains_no_energy():
    # Linearised pads (damped) and a 1 mm x 60 mm flat at 25 m/s: the wheel leaves the rail and
    # lands again. Energy: E = 1/2 v'Mv + 1/2 w'Kw + f0'w + 1/2 m y'^2 + 2/5 C_H delta^2.5 - P y
    # changes only by the power the rolling contact feeds in, F v (r'(x) - w_rail'(x)), and
    # what the pads dissipate (<= 0): E(t) - E(0) - W_in(t) must stay <= 0 up to the
    # quadrature of W_in (trapezoidal, relative error ~ (dt / t_impact)^2 ~ 1e-3).
    from railpad_sim.linear import linearise
    cfg = config()
    model = cfg.model()
    points = RailPoints(model)
    v, P, mass = 25.0, 80e3, 600.0
    start = 9.0
    flat = WheelFlat(1e-3, 0.06, start + 0.5)
    wheels = WheelSet((0.0,), (P,), start, SpeedProfile.constant(v))
    f0 = points.load_vector([start], [P])
    lin = linearise(model, solve_static(model, P, load_vector=f0))
    u0 = solve_static(model, P, load_vector=f0).u_m
    W = HertzWheels(wheels, points, mass, DEFAULT_HERTZ_CONSTANT, flat, u0)
    system = dataclasses.replace(lin.system, attached=W)
    dt = 2e-5
    st = BatheStepper(system, dt, lambda t: -f0)
    K, M = lin.system.stiffness_band, lin.system.mass_band
    from railpad_sim.banded import matvec

    def energy():
        wv, vv = st.u, st.v
        return 0.5 * vv @ matvec(M, vv) + 0.5 * wv @ matvec(K, wv) + f0 @ wv \
            + 0.5 * mass * W.yd[0] ** 2 + 0.4 * W.C * max(W.delta_m[0], 0) ** 2.5 - P * W.y[0]

    def power():
        x = wheels.positions(st.t_s)
        h = 1e-6
        r_slope = (flat(x + h, 0)[0] - flat(x - h, 0)[0]) / (2 * h)
        w_slope = points.slope(st.u + u0, x)[0]
        return W.contact_force_N[0] * v * (r_slope - w_slope)

    E0, p_prev, W_in, worst, scale = energy(), power(), 0.0, -np.inf, 0.0
    for _ in range(int(0.04 / dt)):
        st.step()
        p = power()
        W_in += 0.5 * (p + p_prev) * dt
        p_prev = p
        worst = max(worst, energy() - E0 - W_in)
        scale = max(scale, abs(W_in))
    assert W.losses_of_contact[0] >= 1 and W.in_contact[0]          # left the rail, landed
    assert scale > 1.0                                               # the flat fed energy in
    assert worst <= 2e-3 * scale, (worst, scale)
