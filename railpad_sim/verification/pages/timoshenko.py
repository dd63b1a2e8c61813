"""Page: the Timoshenko rail against the exact continuous Timoshenko beam on discrete pads,
its convergence order, the pinned-pinned frequency and the continuous-foundation closed form."""
from __future__ import annotations

import functools

import numpy as np

from railpad_sim.model.components import Rail, Support
from railpad_sim.model.pad import PadLaw
from railpad_sim.model.track import Geometry, TrackModel
from railpad_sim.solve.frequency import (
    continuous_receptance,
    fe_receptance,
    fe_response,
    smeared_foundation,
)
from railpad_sim.solve.linear import linearise
from railpad_sim.solve.mesh import (
    PINNED_PINNED_FRACTION,
    pinned_pinned_Hz,
    required_elements_per_bay,
)
from railpad_sim.solve.static import solve_static

from ..case import Case, Outcome, Page, Table
from ..drawing import amplitude_phase
from ..timoshenko_reference import point_receptance
from .track_models import _receptance

#: the mesh rule's claim (README, railpad_sim/solve/mesh.py) against the exact solution
MESH_RULE_RTOL = 0.005
MESH_RULE_WHY = ("The mesh rule claims 0.5 % of a converged mesh up to the highest frequency "
                 "asked; the exact dynamic stiffness of the spans is that converged limit with no "
                 "mesh at all. Measured 0.42 % at q = 20 on the simply supported 40-bay track "
                 "(its end resonances are sharper than on the absorbing-end track the rule was "
                 "calibrated on, 0.28 %); an error in the element's stiffness or mass shows as "
                 "percent at 50 Hz already, a wrong rule as several percent near the "
                 "pinned-pinned peak.")
#: observed convergence order, each mesh doubling
ORDER_LOW, ORDER_HIGH = 1.8, 2.6
ORDER_WHY = ("On the supported track the element converges as O(L^2) (railpad_sim/solve/mesh.py): "
             "the observed order log2(e_q / e_2q) must be 2 within the pre-asymptotic spread; "
             "below 1.8 the element would converge more slowly than the rule assumes.")
#: an independent open-source model: 1063-1087 Hz for 60E1-like values
PINNED_PINNED_Hz = (1063.0, 1087.0)
PEAK_ABS_Hz = 2.0
PEAK_WHY = ("An independent open-source model puts the Timoshenko pinned-pinned peak at "
            "1063-1087 Hz for 60E1-like values; the exact solution and the FE (1 Hz grid) must "
            "both lie in that range and within 2 Hz of each other.")
CONTINUOUS_RTOL = 0.01
CONTINUOUS_WHY = ("Pads every 25 mm approximate a continuous foundation to O(d^2) (measured "
                  "0.56 % at 3 kHz); 1 % holds that, and both wavenumbers of the "
                  "closed form enter: a missing shear or rotary term is off by 30 % at 3 kHz.")
#: an independent open-source model for the Euler-Bernoulli rail
PINNED_PINNED_EB_Hz = (1420.0, 1475.0)
THEORIES_WHY = ("The same track with either rail: an independent open-source model puts the "
                "pinned-pinned peak at 1420-1475 Hz (Euler-Bernoulli) and 1063-1087 Hz "
                "(Timoshenko); the Timoshenko peak must not move with the mesh (q = 8 to 64, "
                "within 2 Hz: the mesh rule's claim that q = 8 is converged there). At 20 Hz "
                "the shear flexibility raises the receptance; a continuous foundation spreads "
                "the support evenly, so its closed forms' ratio must lie between the discrete "
                "track's over a pad (support right under the load) and at mid-span (none): "
                "a missing shear term gives 0 %, a wrong kappa G A moves all three.")
#: the mesh rule against a converged mesh (q = 32 Euler-Bernoulli, q = 64 Timoshenko)
MESH_RULE_WHY = ("The rule (railpad_sim/solve/mesh.py) promises 0.5 % of a converged mesh up to "
                 "the highest frequency asked. Checked where it was calibrated: 40 bays with "
                 "absorbing ends, slab and ballasted, 0 and 100 kN, load over a pad and at "
                 "mid-span (q rounded up to even there, as the CLI does), receptance at the load "
                 "and 1.35 m and 3 m away, against q = 32 "
                 "(Euler-Bernoulli: the rule's q for 500, 1000 and 2000 Hz) and q = 64 "
                 "(Timoshenko: q = 16 and the rule's q = 20 for 2000 Hz); the pinned-pinned peak "
                 "is where a coarse mesh misses first. Whole-hertz frequencies (2 Hz steps over "
                 "the peak): at the pinned-pinned frequency itself (1422.6 Hz) a mid-span load "
                 "drives an undamped mode (nodes at the pads), unbounded in every mesh.")
MESH_RULE_RTOL_ALL = 0.005
BAYS = 40


def _frequencies(size: str) -> np.ndarray:
    return np.unique(np.round(np.geomspace(50.0, 2000.0, 40 if size == "tiny" else 200)))


def _fe(q: int, f, offset_m: float = 0.0, rail=None):
    """(FE receptance on the simply supported 40-bay track at zero load, pad stiffness and
    damping the FE linearised to)."""
    rail = rail or Rail(theory="timoshenko")
    model = TrackModel(rail=rail, geometry=Geometry(bays=BAYS, elements_per_bay=q,
                                                    load_offset_m=offset_m))
    lin = linearise(model, solve_static(model, 0.0))
    i = model.middle_pad
    return (fe_receptance(lin.system, lin.load_dof, f), lin.pad_stiffness_N_per_m[i],
            lin.pad_damping_N_s_per_m[i])


def _exact(f, kp, cp, offset_m: float = 0.0):

    return point_receptance(Rail(theory="timoshenko"), 0.6, BAYS,
                            lambda w: kp + 1j * w * cp, f, offset_m)


def _rule_q() -> int:
    return required_elements_per_bay(Rail(theory="timoshenko"), 0.6, 2000.0)


def run_exact(size: str) -> Outcome:
    f = _frequencies(size)
    q = _rule_q()
    rows, ok, curves = [], True, []
    for off, where in ((0.0, "over a pad"), (0.3, "mid-span")):
        H, kp, cp = _fe(q, f, off)
        ref = _exact(f, kp, cp, off)
        dev = np.abs(H / ref - 1)
        ok &= bool(dev.max() <= MESH_RULE_RTOL)
        i = int(np.argmax(dev))
        rows.append([where, f"{q}", f"{100 * dev.max():.3f} %", f"{f[i]:g}"])
        if off:
            curves = [{"label": f"FE, q = {q}", "frequency_Hz": f, "receptance_m_per_N": H},
                      {"label": "exact spans", "frequency_Hz": f[::3],
                       "receptance_m_per_N": ref[::3],
                       "style": {"marker": "o", "linestyle": "none", "fillstyle": "none"}}]

    def figure(fig):
        amplitude_phase(fig, curves, title="Timoshenko rail, load at mid-span, P0 = 0")
    worst = max(float(r[2][:-2]) for r in rows)
    return Outcome(ok, f"largest deviation {worst:.3f} % at the mesh rule's q = {q} for "
                       f"2000 Hz (allowed {100 * MESH_RULE_RTOL:g} %)",
                   Table(["load", "elements per bay", "largest deviation 50-2000 Hz",
                          "at (Hz)"], rows), figure, {"max_deviation_pct": worst, "q": float(q)})


def run_order(size: str) -> Outcome:
    f = _frequencies("tiny")
    qs = (4, 8, 16) if size == "tiny" else (4, 8, 16, 32)
    errs = []
    for q in qs:
        H, kp, cp = _fe(q, f, 0.3)
        errs.append(float(np.max(np.abs(H / _exact(f, kp, cp, 0.3) - 1))))
    orders = [np.log2(a / b) for a, b in zip(errs, errs[1:])]
    ok = all(ORDER_LOW <= p <= ORDER_HIGH for p in orders)
    rows = [[f"{q}", f"{100 * e:.3f} %", f"{p:.2f}" if p is not None else ""]
            for q, e, p in zip(qs, errs, [None] + orders)]
    return Outcome(ok, "observed orders " + ", ".join(f"{p:.2f}" for p in orders)
                   + f" (allowed {ORDER_LOW:g}-{ORDER_HIGH:g})",
                   Table(["elements per bay", "largest deviation 50-2000 Hz (mid-span load)",
                          "order log2(e_q / e_2q)"], rows),
                   metrics={"order_min": float(min(orders)), "order_max": float(max(orders))})


def run_pinned_pinned(size: str) -> Outcome:
    f = np.arange(1000.0, 1150.0, 1.0 if size == "full" else 2.0)
    H, kp, cp = _fe(_rule_q(), f, 0.3)
    ref = _exact(f, kp, cp, 0.3)
    pf, pr = float(f[np.argmax(np.abs(H))]), float(f[np.argmax(np.abs(ref))])
    lo, hi = PINNED_PINNED_Hz
    ok = lo <= pr <= hi and lo <= pf <= hi and abs(pf - pr) <= PEAK_ABS_Hz
    return Outcome(ok, f"exact {pr:g} Hz, FE {pf:g} Hz (independent open-source model "
                       f"{lo:g}-{hi:g} Hz)",
                   Table(["solution", "pinned-pinned peak (Hz)"],
                         [["exact spans", f"{pr:g}"], [f"FE, q = {_rule_q()}", f"{pf:g}"],
                          ["independent open-source model", f"{lo:g}-{hi:g}"]]),
                   metrics={"exact_Hz": pr, "fe_Hz": pf})


def run_continuous(size: str) -> Outcome:
    kf, cf, d = 68e6 / 0.6, 5e5, 0.025
    rail = Rail(theory="timoshenko")
    pad = PadLaw(a1_kN_per_mm=kf * d / 1e6, a3_kN_per_mm3=0.0, a5_kN_per_mm5=0.0,
                 a7_kN_per_mm7=0.0, damping_c0_N_s_per_m=cf * d, dynamic_factor_gamma=1.0)
    model = TrackModel(rail=rail, pad=pad, geometry=Geometry(
        pad_spacing_m=d, elements_per_bay=1, bays=(1600 if size == "tiny" else 3200)))
    f = np.array([20.0, 100.0, 300.0, 1000.0, 2000.0, 3000.0])
    lin = linearise(model, solve_static(model, 0.0))
    H = fe_receptance(lin.system, lin.load_dof, f)
    ref = continuous_receptance(rail, lambda w: kf + 1j * w * cf, f)
    dev = np.abs(H / ref - 1)
    rows = [[f"{fi:g}", f"{abs(r):.4e}", f"{abs(h):.4e}", f"{100 * e:.3f} %"]
            for fi, r, h, e in zip(f, ref, H, dev)]
    return Outcome(bool(dev.max() <= CONTINUOUS_RTOL), f"largest deviation "
                   f"{100 * dev.max():.3f} % (allowed {100 * CONTINUOUS_RTOL:g} %)",
                   Table(["frequency (Hz)", "closed form |H| (m/N)", "FE |H| (m/N)",
                          "deviation"], rows),
                   metrics={"max_deviation_pct": float(100 * dev.max())})

def _mid_span_peak(rail, q: int, f) -> float:
    """Peak frequency (Hz) of the load-point receptance, load at mid-span, 80 bays with
    absorbing ends, zero load."""

    m = TrackModel(rail=rail, geometry=Geometry(elements_per_bay=q, bays=80, load_offset_m=0.3,
                                                ends="absorbing"))
    return float(f[np.argmax(np.abs(_receptance(m, f)))])


def run_theories(size: str) -> Outcome:

    eb, tim = Rail(), Rail(theory="timoshenko")
    step = 2.0 if size == "tiny" else 1.0
    f_eb, f_t = np.arange(1380.0, 1480.0, step), np.arange(1030.0, 1110.0, step)
    peak_eb = _mid_span_peak(eb, 8, f_eb)
    qs = (8, 20) if size == "tiny" else (8, 20, 64)
    peaks_t = {q: _mid_span_peak(tim, q, f_t) for q in qs}
    shear = {}
    for off, where in ((0.0, "over_pad"), (0.3, "mid_span")):
        h = [_receptance(TrackModel(rail=r, geometry=Geometry(bays=80, elements_per_bay=8,
                                                               load_offset_m=off,
                                                               ends="absorbing")), [20.0])[0]
             for r in (eb, tim)]
        shear[where] = 100 * (abs(h[1] / h[0]) - 1)
    k, c = smeared_foundation(PadLaw(), 0.6)
    ratio = continuous_receptance(tim, lambda w: k + 1j * w * c, [20.0])[0] / \
        continuous_receptance(eb, lambda w: k + 1j * w * c, [20.0])[0]
    shear["continuous"] = 100 * (abs(ratio) - 1)
    lo, hi = PINNED_PINNED_EB_Hz
    ok = (lo <= peak_eb <= hi and all(PINNED_PINNED_Hz[0] <= p <= PINNED_PINNED_Hz[1]
                                      for p in peaks_t.values())
          and max(peaks_t.values()) - min(peaks_t.values()) <= PEAK_ABS_Hz
          and shear["over_pad"] < shear["continuous"] < shear["mid_span"]
          and shear["over_pad"] > 0)
    rows = [["pinned-pinned peak, Euler-Bernoulli, q = 8 (Hz)", f"{peak_eb:g}", f"{lo:g}-{hi:g}"]]
    rows += [[f"pinned-pinned peak, Timoshenko, q = {q} (Hz)", f"{p:g}",
              f"{PINNED_PINNED_Hz[0]:g}-{PINNED_PINNED_Hz[1]:g}"] for q, p in peaks_t.items()]
    rows += [["shear's effect at 20 Hz, load over a pad", f"{shear['over_pad']:.2f} %",
              "below the continuous"],
             ["the same, continuous foundation (closed forms)", f"{shear['continuous']:.2f} %",
              "between"],
             ["the same, load at mid-span", f"{shear['mid_span']:.2f} %", "above the continuous"]]
    return Outcome(bool(ok), f"pinned-pinned {peak_eb:g} Hz (Euler-Bernoulli), "
                             f"{', '.join(f'{p:g}' for p in peaks_t.values())} Hz (Timoshenko, "
                             f"q = {', '.join(map(str, qs))}); shear at 20 Hz "
                             f"+{shear['over_pad']:.1f} % over a pad, +{shear['mid_span']:.1f} % "
                             f"at mid-span, +{shear['continuous']:.1f} % continuous",
                   Table(["quantity", "model", "reference"], rows),
                   metrics={"pinned_pinned_eb_Hz": peak_eb,
                            "pinned_pinned_timoshenko_min_Hz": min(peaks_t.values()),
                            "pinned_pinned_timoshenko_max_Hz": max(peaks_t.values()),
                            "shear_20Hz_over_pad_pct": shear["over_pad"],
                            "shear_20Hz_mid_span_pct": shear["mid_span"],
                            "shear_20Hz_continuous_pct": shear["continuous"]})


@functools.cache
def _mesh_responses(theory: str, q: int, f: tuple, size: str) -> list:
    """Receptances at the load and 1.35 m and 3 m away over the calibration set (see
    MESH_RULE_WHY; tiny: the slab at zero load only) on ``q`` elements per bay (rounded up to
    even for a mid-span load)."""
    out = []
    tiny = size == "tiny"
    for support in (Support(),) if tiny else (Support(), Support(type="ballasted")):
        for off in (0.0, 0.3):
            m = TrackModel(rail=Rail(theory=theory), support=support, geometry=Geometry(
                bays=BAYS, elements_per_bay=q + (q % 2 if off else 0), load_offset_m=off,
                ends="absorbing"))
            load = np.zeros(m.n_dofs)
            load[m.load_dof] = 1.0
            ops = m.displacement_operator(m.load_x_m + np.array([0.0, 1.35, 3.0]))
            for p0 in (0.0,) if tiny else (0.0, 100e3):
                lin = linearise(m, solve_static(m, p0))
                out.append(fe_response(lin.system, load, ops, f, ends=lin.end_band))
    return out


def _mesh_deviations(theory: str, q: int, q_ref: int, f: np.ndarray, size: str) -> np.ndarray:
    """Largest |H_q / H_ref - 1| over the calibration set, per frequency."""
    return np.max([np.max(np.abs(a / b - 1), axis=1) for a, b in zip(
        _mesh_responses(theory, q, tuple(f), size),
        _mesh_responses(theory, q_ref, tuple(f), size))], axis=0)


def run_mesh_rule(size: str) -> Outcome:
    # log-spaced, plus 2 Hz steps over the Euler-Bernoulli pinned-pinned peak (1422 Hz)
    f_pp = pinned_pinned_Hz(Rail(), 0.6)
    tiny = size == "tiny"
    f = np.unique(np.concatenate([np.round(np.geomspace(50.0, 2000.0, 20 if tiny else 100)),
                                  np.round(np.arange(f_pp - 30, f_pp + 30, 6.0 if tiny
                                                     else 2.0))]))
    t_ref = 32 if tiny else 64
    rows, metrics, ok = [], {}, True
    for fmax in (500.0, 1000.0, 2000.0):
        q = required_elements_per_bay(Rail(), 0.6, fmax)
        dev = float(_mesh_deviations("euler_bernoulli", q, 32, f, size)[f <= fmax].max())
        ok &= dev <= MESH_RULE_RTOL_ALL
        metrics[f"eb_{fmax:g}Hz_max_deviation_pct"] = 100 * dev
        rows.append(["Euler-Bernoulli", f"{fmax:g}", f"{q} (rule)", "32", f"{100 * dev:.3f} %"])
    for q in (2, 8):            # where the configured meshes first miss 0.5 % (whole hertz)
        miss = f[_mesh_deviations("euler_bernoulli", q, 32, f, size) > MESH_RULE_RTOL_ALL]
        metrics[f"eb_q{q}_first_miss_Hz"] = float(miss[0]) if miss.size else float("inf")
        rows.append(["Euler-Bernoulli", f"first 0.5 % miss {metrics[f'eb_q{q}_first_miss_Hz']:g}",
                     f"{q}", "32", "-"])
    rule_t = required_elements_per_bay(Rail(theory="timoshenko"), 0.6, 2000.0)
    for q in (16, rule_t):
        dev = float(_mesh_deviations("timoshenko", q, t_ref, f, size).max())
        ok &= dev <= MESH_RULE_RTOL_ALL
        metrics[f"timoshenko_q{q}_max_deviation_pct"] = 100 * dev
        rows.append(["Timoshenko", "2000", f"{q}{' (rule)' if q == rule_t else ''}", f"{t_ref}",
                     f"{100 * dev:.3f} %"])
    metrics["eb_pinned_pinned_rule_from_Hz"] = PINNED_PINNED_FRACTION * f_pp
    metrics["eb_max_deviation_pct"] = max(v for k, v in metrics.items()
                                          if k.endswith("Hz_max_deviation_pct"))
    return Outcome(bool(ok), "largest deviation from the converged mesh: "
                             + ", ".join(f"{r[0]} q = {r[2]} to {r[1]} Hz {r[4]}" for r in rows
                                         if r[4] != "-")
                             + f" (allowed {100 * MESH_RULE_RTOL_ALL:g} %)",
                   Table(["rail", "up to (Hz)", "elements per bay", "converged q",
                          "largest deviation"], rows), metrics=metrics)


PAGE = Page(
    id="timoshenko",
    title=("Timoshenko rail: exact spans, convergence, pinned-pinned frequency, continuous "
           "foundation; Euler-Bernoulli against Timoshenko; the mesh rule"),
    intro=("The Timoshenko rail (60E1: kappa G A = 249 MN, rho I = 0.2385 kg m; interdependent-"
           "interpolation stiffness, mean of consistent and lumped mass) on the paper's pads at "
           "zero load, 40 bays, simply supported ends, against the exact solution of the "
           "continuous Timoshenko beam between the pads (span dynamic stiffness from the "
           "equations' matrix exponential, `verification/timoshenko_reference.py`, written "
           "without the element code), and against the closed form on a continuous foundation."),
    cases=(
        Case("exact_spans", "FE at the mesh rule's q against the exact spans, 50-2000 Hz",
             "independent solution: exact dynamic stiffness of the continuous Timoshenko spans "
             "between discrete pads", f"{100 * MESH_RULE_RTOL:g} % at every frequency",
             MESH_RULE_WHY, run_exact),
        Case("order", "Convergence order against the exact spans",
             "convergence order of the FE towards the exact solution",
             f"observed order {ORDER_LOW:g}-{ORDER_HIGH:g} at each doubling", ORDER_WHY,
             run_order),
        Case("pinned_pinned", "Pinned-pinned frequency",
             "an independent open-source model gives 1063-1087 Hz; the exact spans",
             f"in that range, FE within {PEAK_ABS_Hz:g} Hz of the exact", PEAK_WHY,
             run_pinned_pinned),
        Case("continuous", "Pads every 25 mm against the continuous-foundation closed form",
             "closed form: infinite Timoshenko beam on a Kelvin-Voigt foundation (both "
             "wavenumbers), 20-3000 Hz", f"{100 * CONTINUOUS_RTOL:g} % at every frequency",
             CONTINUOUS_WHY, run_continuous),
        Case("theories", "Euler-Bernoulli against Timoshenko: pinned-pinned peaks, shear at "
             "20 Hz", "independent open-source model (pinned-pinned ranges); the continuous-"
             "foundation closed forms of both theories (shear at 20 Hz)",
             f"peaks in those ranges, Timoshenko's within {PEAK_ABS_Hz:g} Hz for q = 8-64; "
             "the closed forms' shear effect between over-a-pad and mid-span", THEORIES_WHY,
             run_theories),
        Case("mesh_rule", "The mesh rule against a converged mesh",
             "independent solution: the same tracks at q = 32 (Euler-Bernoulli) and q = 64 "
             "(Timoshenko)", f"{100 * MESH_RULE_RTOL_ALL:g} % at every frequency and position",
             MESH_RULE_WHY, run_mesh_rule),
    ))
