"""Page: wheels rolling on the rail: Hertz's constant, a quasi-static pass, roughness against
the receptance formula, the sleeper-passing frequency, a wheel flat's energy balance and the
random roughness's band levels.

The functions compute and return the measured numbers; the cases judge them and
``test/test_moving.py`` asserts the same numbers against the same tolerances. The passes run
on a 40-bay track (24 m) with the specification stepper (``BatheStepper``) or
``vehicle_pass.run``: a few seconds in all, the same at both sizes.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.integrate import quad
from scipy.linalg import solve_banded
from scipy.optimize import fsolve

from railpad_sim.model import banded
from railpad_sim.model.banded import matvec
from railpad_sim.model.pad_dynamics import PadDynamics
from railpad_sim.model.roughness import RandomRoughness, Sinusoid, WheelFlat, iso3095_limit
from railpad_sim.model.track import Geometry
from railpad_sim.solve.bathe import BatheStepper
from railpad_sim.solve.linear import linearise
from railpad_sim.solve.moving import RailPoints, SpeedProfile, WheelSet
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.steady import fit_harmonic
from railpad_sim.solve.track_config import TrackConfig
from railpad_sim.solve.vehicle_pass import PassSpec, run
from railpad_sim.solve.wheels import (
    DEFAULT_HERTZ_CONSTANT,
    DEFAULT_WHEEL_RADIUS_M,
    RAIL_60E1_CROWN_RADIUS_M,
    STEEL_E_PA,
    STEEL_NU,
    HertzWheels,
)

from ..case import Case, Outcome, Page, Table

#: the test track: 40 bays (24 m), the paper's pads
BAYS = 40
HERTZ_RTOL = 1e-8
HERTZ_WHY = ("Hertz's elliptical contact solved twice: the code reduces it to the complete "
             "elliptic integrals K(m), E(m) and an eccentricity equation (Johnson 1985, 4.2); "
             "the reference integrates the potential of the ellipsoidal pressure, delta = "
             "(3F / 4 pi E*) int dw / sqrt((a^2+w)(b^2+w)w) and the two curvatures likewise, by "
             "quadrature, solving for the semi-axes a, b numerically. Both are exact: 1e-8 "
             "leaves the quadratures' and root-finders' tolerances and fails on any slip of a "
             "factor, an exponent or the curvature assignment (percent).")
QUASI_STATIC_RTOL = 0.01
QUASI_STATIC_WHY = ("0.5 m/s over 1.2 bays with nonlinear pads relaxing fast (tau = 1 ms: the "
                    "static law holds to tau x rate, ~0.1 %), pad damping c x' ~ 40 N and inertia "
                    "negligible: the pad forces at every wheel position, on pads and between "
                    "them, are solve_static's with the load vector of that position. 1 % is "
                    "the acceptance criterion; a wrong moving-load vector (nodal moments left "
                    "out, a shape-function slip) is several % off between the pads.")
ROUGHNESS_WIDEN = 0.05
ROUGHNESS_WHY = ("Linearised pads, a 600 kg wheel on Hertz contact under 80 kN, 2 um x 12 mm "
                 "roughness at 6 m/s (500 Hz): the contact-force amplitude is r / |alpha_rail + "
                 "alpha_wheel + alpha_contact| (alpha_wheel = -1 / (m w^2), alpha_contact = 1 / "
                 "k_H at the static compression), alpha_rail the rail's receptance at the "
                 "contact point, which varies over a bay: the force fitted over each half bay "
                 "must lie within the formula's range over that stretch, widened by 5 % for the "
                 "wheel's motion across it during the fit.")
SLEEPER_RTOL = 0.03
SLEEPER_WHY = ("A smooth rail on discrete pads: the support stiffness under the wheel varies "
               "with period d / v, so the contact force's spectrum (mean removed, after the "
               "start, Hann window, zero-padded 8 times) peaks at v / d. 3 % is about half a "
               "1 / T bin of the 7.2 m analysed (4 % of 50 Hz at 30 m/s).")
FLAT_GAIN_MAX = 2e-3
FLAT_WHY = ("Linearised pads (damped) and a 1 mm x 60 mm flat at 25 m/s: the wheel leaves the "
            "rail and lands again. E = 1/2 v'Mv + 1/2 w'Kw + f0'w + 1/2 m y'^2 + 2/5 C_H "
            "delta^2.5 - P y changes only by the power the rolling contact feeds in, F v (r'(x) "
            "- w_rail'(x)), and what the pads dissipate (<= 0): E(t) - E(0) - W_in(t) must stay "
            "<= 0 up to W_in's trapezoidal quadrature (relative ~ (dt / t_impact)^2 ~ 1e-3): "
            "2e-3 of the work fed in. An impulse at landing or a wrong contact energy gains far "
            "more.")
ISO_LEVEL_DB = 0.1
ISO_WHY = ("The profile sampled at 1 mm over 60 m (Nyquist 2 mm, below the shortest band's lower "
           "edge), band powers from the Hann-windowed periodogram: every band's level within "
           "0.1 dB of the EN ISO 3095 limit spectrum it is drawn from. The components sit at "
           "least 1.4 % of k inside their band edges, more than the window's main lobe for all "
           "but the two longest bands, where the leakage measured is < 0.01 dB; a wrong "
           "amplitude, band placement or dB convention fails.")


def _config(**pad_dynamics):
    return TrackConfig(geometry=Geometry(bays=BAYS), pad_dynamics=PadDynamics(**pad_dynamics))


# -- Hertz's constant ------------------------------------------------------------------------

def hertz_by_quadrature(wheel_radius_m, rail_crown_radius_m, E_Pa, nu) -> float:
    """C_H (N/m^1.5) from Hertz's integrals by quadrature (F = 1 N): the semi-axes a, b of the
    contact ellipse solve ``A = (3F / 4 pi E*) int dw / ((a^2 + w) D)``, ``B`` likewise with
    b^2, ``D = sqrt((a^2+w)(b^2+w)w)``, for the relative curvatures A = 1 / 2 R_w, B = 1 / 2
    R_r, ``1 / E* = 2 (1 - nu^2) / E``; then ``delta = (3F / 4 pi E*) int dw / D``."""
    Estar = E_Pa / (2 * (1 - nu * nu))
    A, B = 0.5 / wheel_radius_m, 0.5 / rail_crown_radius_m
    c = 3.0 / (4 * math.pi * Estar)

    def integral(a, b, extra):        # w = s^2: no singularity at 0
        def g(s):
            w = s * s
            return 2.0 / (extra(w) * math.sqrt((a * a + w) * (b * b + w)))
        return quad(g, 0, np.inf, epsabs=0, epsrel=1e-13, limit=500)[0]

    def residual(log_ab):
        a, b = np.exp(log_ab)
        return [math.log(c * integral(a, b, lambda w: a * a + w) / A),
                math.log(c * integral(a, b, lambda w: b * b + w) / B)]
    guess = np.log([(c / A) ** (1 / 3), (c / B) ** (1 / 3)])
    a, b = np.exp(fsolve(residual, guess, xtol=1e-14))
    delta = c * integral(a, b, lambda w: 1.0)
    return 1.0 / delta ** 1.5


def run_hertz(size: str) -> Outcome:
    ref = hertz_by_quadrature(DEFAULT_WHEEL_RADIUS_M, RAIL_60E1_CROWN_RADIUS_M, STEEL_E_PA,
                              STEEL_NU)
    err = DEFAULT_HERTZ_CONSTANT / ref - 1
    return Outcome(abs(err) <= HERTZ_RTOL,
                   f"C_H = {DEFAULT_HERTZ_CONSTANT:.5e} N/m^1.5 against {ref:.5e} by quadrature "
                   f"({err:+.1e})",
                   metrics={"hertz_constant_N_per_m15": DEFAULT_HERTZ_CONSTANT,
                            "relative_deviation": abs(err)})


# -- a quasi-static pass ---------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class QuasiStatic:
    """``worst``: the largest |F_pad / F_static - 1| over the ten pads nearest the wheel and
    every output row; ``rows``; for the Hertz wheel the largest |F_contact / P - 1| and the
    losses of contact."""

    worst: float
    rows: int
    contact: float
    losses: int


def quasi_static_pass(wheel_model: str) -> QuasiStatic:
    cfg = _config(dynamic_model="nonlinear", relaxation_time_s=1e-3)
    model = cfg.model()
    start = model.pad_x_m[20] - 0.1
    wheels = WheelSet((0.0,), (90e3,), start, SpeedProfile.constant(0.5))
    res = run(cfg, PassSpec(wheels, pad_model="nonlinear", wheel_model=wheel_model, dt_s=1e-3,
                            end_m=start + 0.72, output_every=120))
    near = slice(16, 26)
    worst = 0.0
    for r in range(res.time_s.size):
        x = res.wheel_x_m[r, 0]
        st = solve_static(model, 90e3, load_vector=RailPoints(model).load_vector([x], [90e3]))
        worst = max(worst, float(np.max(np.abs(res.pad_force_N[r, near] / st.preload_N[near]
                                               - 1))))
    return QuasiStatic(worst, int(res.time_s.size),
                       float(np.max(np.abs(res.contact_force_N / 90e3 - 1))),
                       int(res.losses_of_contact.sum()))


def run_quasi_static(size: str) -> Outcome:
    r = {m: quasi_static_pass(m) for m in ("force", "hertz")}
    ok = all(q.worst < QUASI_STATIC_RTOL for q in r.values()) and r["hertz"].losses == 0
    return Outcome(bool(ok), "largest pad-force deviation from solve_static "
                   + ", ".join(f"{100 * q.worst:.3f} % ({m} wheel)" for m, q in r.items())
                   + f" (allowed {100 * QUASI_STATIC_RTOL:g} %)",
                   Table(["wheel model", "rows", "largest |F / F_static - 1|"],
                         [[m, str(q.rows), f"{100 * q.worst:.3f} %"] for m, q in r.items()]),
                   metrics={"max_deviation_pct": 100 * max(q.worst for q in r.values())})


# -- roughness against the receptance formula ------------------------------------------------

def roughness_response() -> list[tuple[float, float, float]]:
    """Per half bay after settling: (fitted contact-force amplitude, the formula's least and
    largest amplitude over that stretch) (N)."""

    cfg = _config()
    model = cfg.model()
    v, lam, amp, P, mass = 6.0, 0.012, 2e-6, 80e3, 600.0
    f = v / lam
    start = model.pad_x_m[20] - 0.3
    wheels = WheelSet((0.0,), (P,), start, SpeedProfile.constant(v))
    res = run(cfg, PassSpec(wheels, pad_model="linearised", wheel_model="hertz",
                            wheel_mass_kg=mass, roughness=Sinusoid(lam, amp), dt_s=5e-5,
                            end_m=start + 0.6 + 0.3))
    assert res.losses_of_contact.sum() == 0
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
    out = []
    for lo in start + 0.3 + 0.3 * np.arange(2):            # two half bays after settling
        sel = (x >= lo) & (x < lo + 0.3)
        z, _ = fit_harmonic(t[sel], F[sel], f)
        pred = [predicted(xx) for xx in np.linspace(lo, lo + 0.3, 7)]
        out.append((abs(z), min(pred), max(pred)))
    return out


def run_roughness(size: str) -> Outcome:
    r = roughness_response()
    ok = all(lo * (1 - ROUGHNESS_WIDEN) <= z <= hi * (1 + ROUGHNESS_WIDEN) for z, lo, hi in r)
    above = max(max(z / hi - 1, 0.0) for z, lo, hi in r)
    below = max(max(1 - z / lo, 0.0) for z, lo, hi in r)
    return Outcome(bool(ok), "contact-force amplitude against the formula's range per half bay: "
                   + ", ".join(f"{z:.1f} N in {lo:.1f}-{hi:.1f} N" for z, lo, hi in r)
                   + f" (allowed {100 * ROUGHNESS_WIDEN:g} % outside)",
                   Table(["half bay", "fitted (N)", "formula, least (N)", "formula, largest (N)"],
                         [[str(i + 1), f"{z:.2f}", f"{lo:.2f}", f"{hi:.2f}"]
                          for i, (z, lo, hi) in enumerate(r)]),
                   metrics={"above_range_max_pct": 100 * above,
                            "below_range_max_pct": 100 * below})


# -- the sleeper-passing frequency -----------------------------------------------------------

def sleeper_passing(v_m_s: float = 30.0) -> tuple[float, float]:
    """(the contact-force spectrum's peak (Hz), v / d (Hz)) of a smooth-rail pass at
    ``v_m_s``, nonlinear pads, Hertz wheel, 100 kN."""
    cfg = _config(dynamic_model="nonlinear")
    model = cfg.model()
    start = 7.0
    wheels = WheelSet((0.0,), (100e3,), start, SpeedProfile.constant(v_m_s))
    res = run(cfg, PassSpec(wheels, pad_model="nonlinear", wheel_model="hertz", dt_s=1e-4,
                            end_m=start + 9.6))
    keep = res.wheel_x_m[:, 0] > start + 2.4
    F = res.contact_force_N[keep, 0]
    F = (F - F.mean()) * np.hanning(F.size)
    spectrum = np.abs(np.fft.rfft(F, 8 * F.size))
    freq = np.fft.rfftfreq(8 * F.size, 1e-4)
    return float(freq[5:][np.argmax(spectrum[5:])]), v_m_s / model.geometry.pad_spacing_m


def run_sleeper_passing(size: str) -> Outcome:
    peak, vd = sleeper_passing()
    return Outcome(abs(peak / vd - 1) <= SLEEPER_RTOL,
                   f"spectrum peak {peak:.2f} Hz, v / d = {vd:.2f} Hz (allowed "
                   f"{100 * SLEEPER_RTOL:g} %)", metrics={"peak_Hz": peak, "v_over_d_Hz": vd})


# -- a wheel flat: loss of contact and the energy balance ------------------------------------

@dataclasses.dataclass(frozen=True)
class FlatPass:
    """``losses`` of contact, ``in_contact`` at the end, the largest ``E(t) - E(0) - W_in(t)``
    (``gain_J``) and the largest |W_in| (``fed_in_J``)."""

    losses: int
    in_contact: bool
    gain_J: float
    fed_in_J: float


def wheel_flat_pass() -> FlatPass:
    model = _config().model()
    points = RailPoints(model)
    v, P, mass = 25.0, 80e3, 600.0
    start = 9.0
    flat = WheelFlat(1e-3, 0.06, start + 0.5)
    wheels = WheelSet((0.0,), (P,), start, SpeedProfile.constant(v))
    f0 = points.load_vector([start], [P])
    s = solve_static(model, P, load_vector=f0)
    lin = linearise(model, s)
    W = HertzWheels(wheels, points, mass, DEFAULT_HERTZ_CONSTANT, flat, s.u_m)
    system = dataclasses.replace(lin.system, attached=W)
    dt = 2e-5
    st = BatheStepper(system, dt, lambda t: -f0)
    K, M = lin.system.stiffness_band, lin.system.mass_band

    def energy():
        wv, vv = st.u, st.v
        return 0.5 * vv @ matvec(M, vv) + 0.5 * wv @ matvec(K, wv) + f0 @ wv \
            + 0.5 * mass * W.yd[0] ** 2 + 0.4 * W.C * max(W.delta_m[0], 0) ** 2.5 - P * W.y[0]

    def power():
        x = wheels.positions(st.t_s)
        h = 1e-6
        r_slope = (flat(x + h, 0)[0] - flat(x - h, 0)[0]) / (2 * h)
        w_slope = points.slope(st.u + s.u_m, x)[0]
        return W.contact_force_N[0] * v * (r_slope - w_slope)

    E0, p_prev, W_in, worst, scale = energy(), power(), 0.0, -np.inf, 0.0
    for _ in range(int(0.04 / dt)):
        st.step()
        p = power()
        W_in += 0.5 * (p + p_prev) * dt
        p_prev = p
        worst = max(worst, energy() - E0 - W_in)
        scale = max(scale, abs(W_in))
    return FlatPass(int(W.losses_of_contact[0]), bool(W.in_contact[0]), float(worst),
                    float(scale))


def run_wheel_flat(size: str) -> Outcome:
    r = wheel_flat_pass()
    ok = r.losses >= 1 and r.in_contact and r.fed_in_J > 1.0 \
        and r.gain_J <= FLAT_GAIN_MAX * r.fed_in_J
    return Outcome(bool(ok), f"{r.losses} losses of contact, in contact at the end; largest "
                             f"E - E0 - W_in {r.gain_J:+.1e} J against {r.fed_in_J:.0f} J fed in "
                             f"(allowed {FLAT_GAIN_MAX:g} of it)",
                   metrics={"losses_of_contact": r.losses, "gain_J": r.gain_J,
                            "fed_in_J": r.fed_in_J})


# -- random roughness: band levels -----------------------------------------------------------

def random_roughness_levels(seed: int = 3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(band wavelengths (m), target levels, measured levels (dB re 1 um)) of the ISO 3095
    limit's random profile, sampled at 1 mm over 60 m."""
    lam, lev = iso3095_limit()
    x = np.arange(0, 60.0, 1e-3)
    r = RandomRoughness(lam, lev, seed=seed)(x, 0.0)
    win = np.hanning(x.size)
    spec = np.abs(np.fft.rfft(r * win)) ** 2 * 2 / x.size ** 2 / np.mean(win ** 2)
    k = np.fft.rfftfreq(x.size, 1e-3)                       # 1/m
    got = []
    for lam_c in lam:
        band = (k >= 10 ** -0.05 / lam_c) & (k < 10 ** 0.05 / lam_c)
        got.append(10 * np.log10(spec[band].sum() / 1e-12))     # mean square re (1 um)^2
    return np.asarray(lam), np.asarray(lev), np.array(got)


def run_iso3095(size: str) -> Outcome:
    lam, lev, got = random_roughness_levels()
    dev = float(np.max(np.abs(got - lev)))
    return Outcome(dev < ISO_LEVEL_DB, f"{lam.size} bands, largest level deviation {dev:.3f} dB "
                                       f"(allowed {ISO_LEVEL_DB:g} dB)",
                   Table(["wavelength (mm)", "target (dB re 1 um)", "profile (dB re 1 um)"],
                         [[f"{1e3 * a:g}", f"{b:.1f}", f"{c:.2f}"]
                          for a, b, c in zip(lam, lev, got)]),
                   metrics={"max_level_deviation_dB": dev})


PAGE = Page(
    id="moving_wheels",
    title=("Moving wheels: Hertz's constant, a quasi-static pass, roughness, sleeper passing, a "
           "wheel flat, random roughness"),
    intro=("Wheels on the rail (`railpad-sim pass`): the wheel an unsprung mass on a Hertz "
           "spring, loads spread with the Hermite shape functions, roughness under the contact. "
           "A 40-bay track (24 m), the paper's pads; each case against a closed form, an "
           "independent solution or an energy balance."),
    cases=(
        Case("hertz_constant", "Hertz's constant of the default wheel and rail",
             "Hertz's elliptical contact by quadrature of its integrals (a second evaluation, "
             "not through the elliptic-integral reduction)", f"{HERTZ_RTOL:g} relative",
             HERTZ_WHY, run_hertz),
        Case("quasi_static", "A 0.5 m/s pass against solve_static at every position",
             "solve_static with the load vector of each wheel position (on and between pads)",
             f"{100 * QUASI_STATIC_RTOL:g} % of every pad force near the wheel",
             QUASI_STATIC_WHY, run_quasi_static),
        Case("roughness", "2 um x 12 mm roughness at 6 m/s against the receptance formula",
             "closed form: r / |alpha_rail + alpha_wheel + alpha_contact|, alpha_rail from the "
             "frequency-domain solve at the contact point",
             f"within the formula's range over each half bay, widened by "
             f"{100 * ROUGHNESS_WIDEN:g} %", ROUGHNESS_WHY, run_roughness),
        Case("sleeper_passing", "Smooth-rail contact-force spectrum at 30 m/s",
             "the sleeper-passing frequency v / d",
             f"{100 * SLEEPER_RTOL:g} % of v / d (about half a 1 / T bin)", SLEEPER_WHY,
             run_sleeper_passing),
        Case("wheel_flat", "A 1 mm x 60 mm wheel flat at 25 m/s: loss of contact, energy",
             "the energy balance E(t) - E(0) - W_in(t) <= 0 (W_in the rolling contact's work)",
             f"at least one loss of contact and landing; gain <= {FLAT_GAIN_MAX:g} of W_in",
             FLAT_WHY, run_wheel_flat),
        Case("iso3095_levels", "Random roughness from the ISO 3095 limit: band levels",
             "the one-third-octave levels of the spectrum it is drawn from",
             f"{ISO_LEVEL_DB:g} dB per band", ISO_WHY, run_iso3095),
    ))
