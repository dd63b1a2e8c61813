"""Nonlinear pads, cases 1-2: one pad and one mass against solve_ivp; second-order convergence
of the nonlinear track."""
from __future__ import annotations

import dataclasses

import numpy as np
from scipy.optimize import brentq

from railpad_sim.model.pad_dynamics import NonlinearPads
from railpad_sim.solve.bathe import BatheStepper
from railpad_sim.solve.loads import PointLoad, Step
from railpad_sim.solve.system import DynamicSystem
from railpad_sim.verification.nonlinear.common import (
    OSC_ERROR_MAX,
    OSC_RATIO_RANGE,
    OSC_REFERENCE_RTOL,
    OSC_RICHARDSON_FRACTION,
    TRACK_ERROR_MAX,
    TRACK_RATIO_RANGE,
    error_vs_dt,
    nonlinear_stepper,
    paper_law,
    track,
    windowed_harmonic,
    within,
)

from .. import nonlinear_reference as ref
from ..case import Outcome, Table

# -- 1. one pad, one mass, against solve_ivp --------------------------------------------------

MASS, K_LIN, C_LIN, TAU_1 = 200.0, 2e6, 500.0, 4e-3   # kg, N/m, N s/m, s
T_1 = 0.04                                            # s: about four periods of ~93 Hz
OSC_STEPS_0 = 200                                     # steps over T_1 at the coarsest dt


def _x_static(load_N):
    law = paper_law()
    return brentq(lambda x: ref.p(law, x) + K_LIN * x - load_N, 0.0, 5e-3, xtol=1e-18)


def oscillator_cases():
    """{name: (load function of t (N), initial displacement (m))}."""
    return {
        # 0 -> 80 kN at t = 0: the pad overshoots to F_e = 136 kN, damping c(F_e) triples
        "step": (Step(80e3), 0.0),
        # from the static state of 50 kN, +-30 kN at 120 Hz (near resonance, no lift-off)
        "harmonic": (lambda t: 50e3 + 30e3 * np.sin(2 * np.pi * 120.0 * t), _x_static(50e3)),
    }


@dataclasses.dataclass(frozen=True)
class OscillatorResult:
    dt_s: tuple          # the three steps
    errors: tuple        # max |x - x_ref| / max |x_ref - x0| at each
    ratios: tuple        # errors[k] / errors[k + 1]
    richardson: float    # the error of (4 x_{dt/4} - x_{dt/2}) / 3, same scale
    reference_error: float | None   # the reference against the check method, same scale
    separations: int     # lift-offs in the three runs


def oscillator_against_solve_ivp(case, duration_s=T_1, reference="Radau", check="DOP853"):
    """One mass on one pad (with a linear spring and dashpot), stepped at dt = T_1 / 200 and its
    halves for ``duration_s``, against solve_ivp (``reference`` at rtol 1e-10; ``check``, if
    given, at rtol 1e-12 measures the reference's own error)."""
    law = paper_law()
    load, x0 = oscillator_cases()[case]
    dt0 = T_1 / OSC_STEPS_0
    n0 = round(duration_s / dt0)
    t = dt0 * np.arange(1, n0 + 1)
    rtol = 1e-10 if reference == "Radau" else 1e-12
    x_ref = ref.oscillator_reference(law, MASS, K_LIN, C_LIN, TAU_1, load, t, x0=x0, rtol=rtol,
                                     method=reference)
    scale = np.max(np.abs(x_ref - x0))
    ref_err = None
    if check:
        x_chk = ref.oscillator_reference(law, MASS, K_LIN, C_LIN, TAU_1, load, t, x0=x0,
                                         rtol=1e-12, method=check)
        ref_err = float(np.max(np.abs(x_chk - x_ref)) / scale)
    runs, errors, seps = [], [], 0
    for k in range(3):
        pads = NonlinearPads(law, [0], TAU_1)
        system = DynamicSystem(np.array([[MASS]]), np.array([[C_LIN]]), np.array([[K_LIN]]),
                               pads)
        st = BatheStepper(system, dt0 / 2 ** k, PointLoad(1, 0, load), u0=[x0])
        x = st.advance(n0 * 2 ** k, record_dofs=0)
        assert x is not None
        x = x[2 ** k - 1::2 ** k]
        seps += pads.separations
        runs.append(x)
        errors.append(float(np.max(np.abs(x - x_ref)) / scale))
    richardson = float(np.max(np.abs((4 * runs[2] - runs[1]) / 3 - x_ref)) / scale)
    return OscillatorResult((dt0, dt0 / 2, dt0 / 4), tuple(errors),
                            (errors[0] / errors[1], errors[1] / errors[2]), richardson, ref_err,
                            seps)


def oscillator_passes(r: OscillatorResult) -> bool:
    return bool(all(within(q, OSC_RATIO_RANGE) for q in r.ratios)
                and r.errors[0] < OSC_ERROR_MAX and r.separations == 0
                and r.richardson < OSC_RICHARDSON_FRACTION * r.errors[-1]
                and (r.reference_error is None or r.reference_error < OSC_REFERENCE_RTOL))


def run_oscillator(size: str) -> Outcome:
    tiny = size == "tiny"
    results = {c: oscillator_against_solve_ivp(c, T_1 / 2 if tiny else T_1,
                                               "DOP853" if tiny else "Radau",
                                               None if tiny else "DOP853")
               for c in ("step", "harmonic")}
    rows = [[c, f"{r.dt_s[k] * 1e6:g} -> {r.dt_s[k + 1] * 1e6:g}",
             f"{r.errors[k]:.3e} -> {r.errors[k + 1]:.3e}", f"{r.ratios[k]:.3f}",
             f"{r.richardson:.2e} ({r.richardson / r.errors[-1]:.1%} of the finest)" if k else "",
             "-" if r.reference_error is None or k else f"{r.reference_error:.1e}"]
            for c, r in results.items() for k in range(2)]
    ratios = [q for r in results.values() for q in r.ratios]
    rich = max(r.richardson / r.errors[-1] for r in results.values())

    def richardson(ax):
        for i, (c, r) in enumerate(results.items()):
            ax.loglog(r.dt_s[-1:], [r.richardson], "x", color=f"C{i}", ms=10,
                      label=f"{c}: Richardson from the two finest")

    def figure(fig):
        error_vs_dt(fig, {c: (r.dt_s, r.errors) for c, r in results.items()},
                     "max |x - x_solve_ivp| / max |x - x0|",
                     "one mass on one nonlinear pad against solve_ivp", richardson)
    return Outcome(all(oscillator_passes(r) for r in results.values()),
                   f"error ratios {min(ratios):.3f} to {max(ratios):.3f} per halving of dt "
                   f"(allowed {OSC_RATIO_RANGE[0]:g} to {OSC_RATIO_RANGE[1]:g}); Richardson "
                   f"at most {rich:.1%} of the finest error (allowed "
                   f"{OSC_RICHARDSON_FRACTION:.0%})",
                   Table(["case", "dt (us)", "error", "ratio", "Richardson's error",
                          "reference's own error"], rows), figure,
                   {"ratio_min": min(ratios), "ratio_max": max(ratios),
                    "richardson_fraction_pct": 100 * rich})


# -- 2. second-order convergence of the nonlinear track ---------------------------------------

@dataclasses.dataclass(frozen=True)
class TrackConvergence:
    dt_s: tuple
    errors: dict         # {"displacement" | "middle pad force": (e_dt, e_dt/2, e_dt/4)}
    ratios: dict
    separations: int


def track_convergence(duration_s=0.01, bays=20, dt0_s=1e-4):
    """50 kN + 20 kN at 250 Hz (faded in over 2 ms) from the static state, tau = 2 ms, at dt0
    and its halves down to dt0 / 8; errors of the load-point displacement and of the middle
    pad's force history against Richardson's ``(4 u_{dt/8} - u_{dt/4}) / 3``."""
    m = track(bays)
    mid = m.middle_pad
    hist, seps = [], 0
    for k in range(4):
        st, tr, s = nonlinear_stepper(m, 50e3, 2e-3, dt0_s / 2 ** k,
                                      windowed_harmonic(50e3, 20e3, 250.0, 2e-3))
        y, f = [], []
        for _ in range(round(duration_s / dt0_s)):
            st.advance(2 ** k)
            y.append(st.u[m.load_dof])
            f.append(tr.pad_forces_N(st.system.internal)[mid])
        seps += st.system.internal.separations
        hist.append((np.array(y), np.array(f)))
    errors, ratios = {}, {}
    for q, name in enumerate(("displacement", "middle pad force")):
        reference = (4 * hist[3][q] - hist[2][q]) / 3
        scale = np.max(np.abs(reference - reference[0]))
        e = [float(np.max(np.abs(h[q] - reference)) / scale) for h in hist[:3]]
        errors[name], ratios[name] = tuple(e), (e[0] / e[1], e[1] / e[2])
    return TrackConvergence((dt0_s, dt0_s / 2, dt0_s / 4), errors, ratios, seps)


def run_track_order(size: str) -> Outcome:
    r = track_convergence(0.005 if size == "tiny" else 0.01)
    ok = r.separations == 0
    rows = []
    for name, e in r.errors.items():
        ok &= all(within(q, TRACK_RATIO_RANGE) for q in r.ratios[name]) and e[0] < TRACK_ERROR_MAX
        rows += [[name, f"{r.dt_s[k] * 1e6:g} -> {r.dt_s[k + 1] * 1e6:g}",
                  f"{e[k]:.3e} -> {e[k + 1]:.3e}", f"{r.ratios[name][k]:.3f}",
                  f"{np.log2(r.ratios[name][k]):.3f}"] for k in range(2)]
    ratios = [q for v in r.ratios.values() for q in v]

    def figure(fig):
        error_vs_dt(fig, {q: (r.dt_s, e) for q, e in r.errors.items()},
                     "max error / max change (Richardson reference)",
                     "20 bays, 50 kN + 20 kN at 250 Hz, tau = 2 ms")
    return Outcome(bool(ok), f"error ratios {min(ratios):.3f} to {max(ratios):.3f} (order "
                             f"{np.log2(min(ratios)):.2f} to {np.log2(max(ratios)):.2f}); "
                             f"{max(e[0] for e in r.errors.values()):.1e} at 40 steps a period",
                   Table(["history", "dt (us)", "error", "ratio", "order"], rows), figure,
                   {"order_min": float(np.log2(min(ratios))),
                    "order_max": float(np.log2(max(ratios))),
                    "error_40_steps": max(e[0] for e in r.errors.values())})


