"""Page: the Timoshenko rail against the exact continuous Timoshenko beam on discrete pads,
its convergence order, the pinned-pinned frequency and the continuous-foundation closed form."""
from __future__ import annotations

import numpy as np

from ..case import Case, Outcome, Page, Table
from ..drawing import amplitude_phase

#: the mesh rule's claim (README, railpad_sim/mesh.py) against the exact solution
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
ORDER_WHY = ("On the supported track the element converges as O(L^2) (railpad_sim/mesh.py): the "
             "observed order log2(e_q / e_2q) must be 2 within the pre-asymptotic spread; below "
             "1.8 the element would converge more slowly than the rule assumes.")
#: the issue's independent model: 1063-1087 Hz for 60E1-like values
PINNED_PINNED_Hz = (1063.0, 1087.0)
PEAK_ABS_Hz = 2.0
PEAK_WHY = ("The issue's independent open-source model puts the Timoshenko pinned-pinned peak at "
            "1063-1087 Hz for 60E1-like values; the exact solution and the FE (1 Hz grid) must "
            "both lie in that range and within 2 Hz of each other.")
CONTINUOUS_RTOL = 0.01
CONTINUOUS_WHY = ("Pads every 25 mm approximate a continuous foundation to O(d^2) (measured "
                  "0.56 % at 3 kHz); 1 % holds that, and both wavenumbers of the "
                  "closed form enter: a missing shear or rotary term is off by 30 % at 3 kHz.")
BAYS = 40


def _frequencies(size: str) -> np.ndarray:
    return np.unique(np.round(np.geomspace(50.0, 2000.0, 40 if size == "tiny" else 200)))


def _fe(q: int, f, offset_m: float = 0.0, rail=None):
    """(FE receptance on the simply supported 40-bay track at zero load, pad stiffness and
    damping the FE linearised to)."""
    from ...components import Rail
    from ...frequency import fe_receptance
    from ...linear import linearise
    from ...static import solve_static
    from ...track import Geometry, TrackModel
    rail = rail or Rail(theory="timoshenko")
    model = TrackModel(rail=rail, geometry=Geometry(bays=BAYS, elements_per_bay=q,
                                                    load_offset_m=offset_m))
    lin = linearise(model, solve_static(model, 0.0))
    i = model.middle_pad
    return (fe_receptance(lin.system, lin.load_dof, f), lin.pad_stiffness_N_per_m[i],
            lin.pad_damping_N_s_per_m[i])


def _exact(f, kp, cp, offset_m: float = 0.0):
    from ...components import Rail
    from ..timoshenko_reference import point_receptance
    return point_receptance(Rail(theory="timoshenko"), 0.6, BAYS,
                            lambda w: kp + 1j * w * cp, f, offset_m)


def _rule_q() -> int:
    from ...components import Rail
    from ...mesh import required_elements_per_bay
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
                          "at (Hz)"], rows), figure)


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
                          "order log2(e_q / e_2q)"], rows))


def run_pinned_pinned(size: str) -> Outcome:
    f = np.arange(1000.0, 1150.0, 1.0 if size == "full" else 2.0)
    H, kp, cp = _fe(_rule_q(), f, 0.3)
    ref = _exact(f, kp, cp, 0.3)
    pf, pr = float(f[np.argmax(np.abs(H))]), float(f[np.argmax(np.abs(ref))])
    lo, hi = PINNED_PINNED_Hz
    ok = lo <= pr <= hi and lo <= pf <= hi and abs(pf - pr) <= PEAK_ABS_Hz
    return Outcome(ok, f"exact {pr:g} Hz, FE {pf:g} Hz (issue's independent model "
                       f"{lo:g}-{hi:g} Hz)",
                   Table(["solution", "pinned-pinned peak (Hz)"],
                         [["exact spans", f"{pr:g}"], [f"FE, q = {_rule_q()}", f"{pf:g}"],
                          ["issue 14's independent model", f"{lo:g}-{hi:g}"]]))


def run_continuous(size: str) -> Outcome:
    from ...components import Rail
    from ...frequency import continuous_receptance, fe_receptance
    from ...linear import linearise
    from ...pad import PadLaw
    from ...static import solve_static
    from ...track import Geometry, TrackModel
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
                          "deviation"], rows))



PAGE = Page(
    id="timoshenko",
    title="Timoshenko rail: exact spans, convergence, pinned-pinned frequency",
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
             "issue 14: an independent model gives 1063-1087 Hz; the exact spans",
             f"in that range, FE within {PEAK_ABS_Hz:g} Hz of the exact", PEAK_WHY,
             run_pinned_pinned),
        Case("continuous", "Pads every 25 mm against the continuous-foundation closed form",
             "closed form: infinite Timoshenko beam on a Kelvin-Voigt foundation (both "
             "wavenumbers), 20-3000 Hz", f"{100 * CONTINUOUS_RTOL:g} % at every frequency",
             CONTINUOUS_WHY, run_continuous),
    ))
