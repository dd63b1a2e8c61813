"""Page: Bathe time stepping against the frequency domain, and its order of convergence."""
from __future__ import annotations

import dataclasses
import functools

import numpy as np

from railpad_sim.model.track import Geometry, TrackModel
from railpad_sim.solve.bathe import BatheStepper
from railpad_sim.solve.frequency import bending_wave, fe_receptance
from railpad_sim.solve.linear import linearise
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.steady import (
    SettlingCriteria,
    batched_steady_state,
    reflection_wait_periods,
    time_domain_steady_state,
)
from railpad_sim.solve.system import DynamicSystem

from ...api import Track
from ..case import Case, Outcome, Page, Table
from ..drawing import amplitude_phase, percent

#: time against frequency domain at 40 steps per period
TIME_AMPLITUDE_RTOL = 0.005
TIME_PHASE_DEG = 0.5
TIME_WHY = ("At 40 steps per period the scheme's period error is of order (w dt)^2 / 12-sized "
            "terms, a few tenths of a percent; 0.5 % and 0.5 degrees bound it and fail on any "
            "error of the integrator's coefficients, of the load timing or of the fit.")
HARMONIC_POINTS = ((0.0, 100e3), (100.0, 218.0, 500.0))
HARMONIC_TOLERANCE = 1e-5
#: error ratio under dt halving: 4 for a second-order scheme
ORDER_RATIO_RANGE = (3.3, 4.8)
ORDER_WHY = ("Bathe & Irfan-Baig's composite scheme is second order: halving dt divides the "
             "error by 4 (order 2). The ratio is taken from steady states settled to 1e-8; "
             "3.3 to 4.8 (order 1.72 to 2.26) leaves room for the settling residue at the "
             "finest step, and a first-order error (ratio 2) or a third-order one (8) fails.")
ORDER_STEPS_PER_PERIOD = {"tiny": (20, 40, 80), "full": (20, 40, 80, 160)}
ORDER_FREQUENCIES_Hz = {"tiny": (218.0,), "full": (218.0, 500.0)}
#: a one-mass oscillator released from rest against its exact free vibration
SDOF_ERROR_REL = 2e-3
SDOF_WHY = ("At 200 steps per period the second-order phase error over two periods is about "
            "(2 pi / 200)^2 / 12 x 4 pi = 1e-3 of the amplitude; 2e-3 allows it and fails on a "
            "wrong sub-step or a wrong damping term.")


@functools.cache
def _linear(static_load_N: float):
    model = TrackModel()
    return linearise(model, solve_static(model, static_load_N))


def time_and_frequency(static_load_N: float, frequency_Hz: float, steps_per_period: int = 40,
                       tolerance: float = HARMONIC_TOLERANCE, max_periods: int = 400):
    """(time-domain steady state, frequency-domain receptance) at one point."""
    lin = _linear(static_load_N)
    ss = time_domain_steady_state(lin, frequency_Hz, SettlingCriteria(
        steps_per_period=steps_per_period, tolerance=tolerance, max_periods=max_periods))
    return ss, fe_receptance(lin.system, lin.load_dof, [frequency_Hz])[0]


def run_harmonic_points(size: str) -> Outcome:
    rows, ok, worst_a, worst_p = [], True, 0.0, 0.0
    for p0 in HARMONIC_POINTS[0]:
        for f in HARMONIC_POINTS[1]:
            ss, H = time_and_frequency(p0, f)
            a = ss.amplitude_m_per_N / abs(H) - 1
            p = float(np.degrees(np.angle(ss.receptance_m_per_N / H)))
            ok &= ss.settled and abs(a) <= TIME_AMPLITUDE_RTOL and abs(p) <= TIME_PHASE_DEG
            worst_a, worst_p = max(worst_a, abs(a)), max(worst_p, abs(p))
            rows.append([f"{p0 / 1e3:g}", f"{f:g}", f"{abs(H):.5e}", f"{ss.amplitude_m_per_N:.5e}",
                         percent(a), f"{p:+.3f}", f"{ss.periods}", "yes" if ss.settled else "no"])
    return Outcome(bool(ok), f"largest deviation {100 * worst_a:.3f} % in amplitude, "
                             f"{worst_p:.3f} deg in phase",
                   Table(["static load (kN)", "frequency (Hz)", "frequency domain |H| (m/N)",
                          "time domain |H| (m/N)", "amplitude deviation",
                          "phase difference (deg)", "periods", "settled"], rows),
                   metrics={"max_amplitude_deviation_pct": 100 * worst_a,
                            "max_phase_difference_deg": worst_p})


def figure5_time_grid_Hz(size: str) -> np.ndarray:
    return np.arange(10.0, 1000.01, 90.0 if size == "tiny" else 10.0)


def figure5_loads_N(size: str) -> tuple:
    return (0.0, 100e3) if size == "tiny" else (0.0, 25e3, 50e3, 75e3, 100e3)


def run_figure5_time(size: str) -> Outcome:
    track, f, loads = Track(), figure5_time_grid_Hz(size), list(figure5_loads_N(size))
    ht = track.receptance(f, static_load_N=loads, method="time")
    hf = track.receptance(f, static_load_N=loads, method="frequency")
    ratio = ht.receptance_m_per_N / hf.receptance_m_per_N
    amp, ph = np.abs(ratio) - 1, np.degrees(np.angle(ratio))
    ok = bool(ht.settled.all() and np.all(np.abs(amp) <= TIME_AMPLITUDE_RTOL)
              and np.all(np.abs(ph) <= TIME_PHASE_DEG))
    rows = [[f"{p / 1e3:g}", f"{100 * np.max(np.abs(amp[sel])):.3f} %",
             f"{np.max(np.abs(ph[sel])):.3f}", f"{int((~ht.settled[sel]).sum())}"]
            for p in loads for sel in [ht.static_load_N == p]]

    def figure(fig):
        curves = []
        for i, p in enumerate(loads):
            curves.append({"label": f"{p / 1e3:g} kN, frequency domain", "frequency_Hz": f,
                           "receptance_m_per_N": hf.at_load(p).receptance_m_per_N,
                           "style": {"color": f"C{i}"}})
            curves.append({"label": f"{p / 1e3:g} kN, time domain", "frequency_Hz": f,
                           "receptance_m_per_N": ht.at_load(p).receptance_m_per_N,
                           "style": {"color": f"C{i}", "marker": "x", "linestyle": "none"}})
        amplitude_phase(fig, curves, title="time domain (x) on the frequency domain (lines)")
    return Outcome(ok, f"{ht.frequency_Hz.size} points: largest deviation "
                       f"{100 * np.max(np.abs(amp)):.3f} % in amplitude, "
                       f"{np.max(np.abs(ph)):.3f} deg in phase",
                   Table(["static load (kN)", "largest amplitude deviation",
                          "largest phase difference (deg)", "unsettled points"], rows), figure,
                   {"max_amplitude_deviation_pct": float(100 * np.max(np.abs(amp))),
                    "max_phase_difference_deg": float(np.max(np.abs(ph))),
                    "points": float(ht.frequency_Hz.size)})


def convergence(frequency_Hz: float, steps_per_period) -> list[float]:
    """|H_time / H_frequency - 1| at each number of steps per period (zero static load),
    steady states settled to 1e-8."""
    errors = []
    for spp in steps_per_period:
        ss, H = time_and_frequency(0.0, frequency_Hz, spp, tolerance=1e-8, max_periods=2000)
        errors.append(abs(ss.receptance_m_per_N / H - 1))
    return errors


def run_order(size: str) -> Outcome:
    spp = ORDER_STEPS_PER_PERIOD[size]
    lo, hi = ORDER_RATIO_RANGE
    rows, ok, series = [], True, {}
    for f in ORDER_FREQUENCIES_Hz[size]:
        e = convergence(f, spp)
        series[f] = e
        for k in range(1, len(spp)):
            r = e[k - 1] / e[k]
            ok &= lo < r < hi
            rows.append([f"{f:g}", f"{spp[k - 1]} -> {spp[k]}", f"{e[k - 1]:.3e} -> {e[k]:.3e}",
                         f"{r:.3f}", f"{np.log2(r):.3f}"])
    orders = [float(np.log2(e[k - 1] / e[k])) for e in series.values() for k in range(1, len(spp))]

    def figure(fig):
        ax = fig.subplots()
        for f, e in series.items():
            ax.loglog([1.0 / s for s in spp], e, "o-", label=f"{f:g} Hz")
        ref = np.array([1.0 / s for s in spp])
        first = list(series.values())[0][0]
        ax.loglog(ref, first * (ref / ref[0]) ** 2, "k--", label="slope 2")
        ax.set_xlabel("dt / load period")
        ax.set_ylabel("|H_time / H_frequency - 1|")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    return Outcome(bool(ok), f"measured order {min(orders):.3f} to {max(orders):.3f} "
                             f"(error ratio {lo:g} to {hi:g} allowed, i.e. order "
                             f"{np.log2(lo):.2f} to {np.log2(hi):.2f})",
                   Table(["frequency (Hz)", "steps per period", "error", "ratio", "order"],
                         rows), figure, {"order_min": min(orders), "order_max": max(orders)})


def sdof_free_vibration():
    """(largest error over two periods, relative to 1 mm; the stepper) of a mass-spring-damper
    (M = 2 kg, K = 800 N/m, C = 4 N s/m, released from 1 mm) against its exact solution."""
    system = DynamicSystem.with_diagonal_damping(np.array([[2.0]]), np.array([[800.0]]),
                                                 np.array([4.0]))
    wn, zeta = 20.0, 4.0 / (2 * np.sqrt(800 * 2))
    wd = wn * np.sqrt(1 - zeta ** 2)
    dt = 2 * np.pi / wn / 200
    st = BatheStepper(system, dt, lambda t: np.zeros(1), u0=[1e-3])
    u = st.advance(400, record_dofs=0)
    t = dt * np.arange(1, 401)
    exact = 1e-3 * np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t))
    return float(np.max(np.abs(u - exact)) / 1e-3), st


def run_sdof(size: str) -> Outcome:
    err, _ = sdof_free_vibration()
    return Outcome(err < SDOF_ERROR_REL, f"largest error {err:.2e} of the initial displacement "
                                         f"(allowed {SDOF_ERROR_REL:g})",
                   metrics={"max_error_rel": err})


#: the end reflections of a short track: 100 bays, 100 kN, 950 Hz (docs/cli.md)
REFLECTION_BAYS, REFLECTION_LOAD_N, REFLECTION_Hz = 100, 100e3, 950.0
REFLECTION_SETTLED_RTOL = 1e-3
REFLECTION_EARLY_MIN = 5e-3
REFLECTION_WHY = ("The successive-fit test alone (settling.tolerance 1e-4) decides this point "
                  "before the bending waves sent to the ends (30 m away) are back; the "
                  "reflection wait (steady.reflection_wait_periods) must keep the decision until"
                  " they are. Reference: the same run settled to 1e-9 (up to 5000 periods). The "
                  "decided point must lie within 1e-3 of it (ten times the settling tolerance: "
                  "the residue of the later, smaller reflections), the early one more than "
                  "5e-3 off (else the wait would not be needed), and the wait must cover at "
                  "least one round trip.")


@dataclasses.dataclass(frozen=True)
class EndReflections:
    """The point (REFLECTION_BAYS, REFLECTION_LOAD_N, REFLECTION_Hz) decided without the
    reflection wait (``early``) and with it (``waited``): periods and relative amplitude
    deviation from the converged steady state; ``wait_periods`` the rule's wait,
    ``round_trip_periods`` the first reflection's return (twice the distance to the nearer end
    at the group velocity), and ``first_wait_Hz``: the lowest whole-hertz frequency at which
    the default track (200 bays, 0 kN, the default criteria) waits at all."""

    early_periods: int
    early_deviation: float
    waited_periods: int
    waited_deviation: float
    wait_periods: float
    round_trip_periods: float
    first_wait_Hz: float


def end_reflections() -> EndReflections:
    model = TrackModel(geometry=Geometry(bays=REFLECTION_BAYS))
    lin = linearise(model, solve_static(model, REFLECTION_LOAD_N))
    f = REFLECTION_Hz
    dt = 1.0 / (40 * f)
    crit = SettlingCriteria()
    (exact,) = batched_steady_state(lin, [f], dt, SettlingCriteria(tolerance=1e-9,
                                                                   max_periods=5000))
    (early,) = batched_steady_state(lin, [f], dt, crit, reflection_wait=False)
    (waited,) = batched_steady_state(lin, [f], dt, crit)
    wave = bending_wave(model, f)
    assert wave is not None         # 950 Hz is above the cut-on
    group_velocity = wave[0]
    nearer = min(model.load_x_m, model.node_x_m[-1] - model.load_x_m)
    default = TrackModel()
    first = next((float(fi) for fi in range(200, 2001)
                  if reflection_wait_periods(default, float(fi), crit) > 0), float("nan"))

    def dev(s):
        return abs(s.amplitude_m_per_N / abs(exact.receptance_m_per_N) - 1)
    return EndReflections(early.periods, dev(early), waited.periods, dev(waited),
                          reflection_wait_periods(model, f, crit),
                          2 * nearer / group_velocity * f, first)


def run_end_reflections(size: str) -> Outcome:
    r = end_reflections()
    ok = (r.waited_deviation < REFLECTION_SETTLED_RTOL and r.early_deviation > REFLECTION_EARLY_MIN
          and r.wait_periods >= r.round_trip_periods and r.waited_periods >= r.wait_periods)
    rows = [["successive fits alone", str(r.early_periods), percent(r.early_deviation)],
            [f"with the reflection wait ({r.wait_periods:g} periods)", str(r.waited_periods),
             percent(r.waited_deviation)]]
    return Outcome(bool(ok), f"decided after {r.early_periods} periods "
                             f"{100 * r.early_deviation:.2f} % off without the wait (round "
                             f"trip {r.round_trip_periods:.1f} periods); after "
                             f"{r.waited_periods} periods "
                             f"{100 * r.waited_deviation:.3f} % off with it; the default track "
                             f"waits from {r.first_wait_Hz:g} Hz",
                   Table(["decision", "periods", "amplitude off the steady state"], rows), None,
                   {"early_periods": r.early_periods,
                    "early_deviation_pct": 100 * float(r.early_deviation),
                    "waited_deviation_pct": 100 * float(r.waited_deviation),
                    "wait_periods": r.wait_periods,
                    "round_trip_periods": r.round_trip_periods,
                    "default_track_first_wait_Hz": r.first_wait_Hz})


PAGE = Page(
    id="time_domain",
    title="Time domain: Bathe stepping against the frequency domain",
    intro=("The linearised track stepped from rest with the Bathe & Irfan-Baig (2005) composite "
           "scheme under P1 sin(w t) until the load-point response is steady (successive fits "
           "one period apart, no decision before the end reflections are back), against the "
           "direct frequency-domain solution of the same linear system."),
    cases=(
        Case("sdof", "A one-mass oscillator against its exact free vibration",
             "closed form: damped free vibration u0 exp(-zeta wn t)(cos wd t + zeta wn / wd "
             "sin wd t)", f"{SDOF_ERROR_REL:g} of u0 at 200 steps per period", SDOF_WHY,
             run_sdof),
        Case("harmonic_points", "Steady states at 0 and 100 kN against the frequency domain",
             "independent solution: the direct frequency-domain solve of the same system",
             f"{TIME_AMPLITUDE_RTOL:.1%} in amplitude, {TIME_PHASE_DEG:g} degrees in phase; "
             f"settled to {HARMONIC_TOLERANCE:g}", TIME_WHY, run_harmonic_points),
        Case("figure5_time", "Figure 5 in the time domain",
             "independent solution: the frequency domain on the same grid (each octave a batch "
             "at 40 steps per period of its highest frequency, the default settling.*)",
             f"{TIME_AMPLITUDE_RTOL:.1%} in amplitude, {TIME_PHASE_DEG:g} degrees in phase, "
             "every point settled", TIME_WHY, run_figure5_time),
        Case("order", "Order of convergence under dt halving",
             "convergence order: 2 (error ratio 4 per halving of dt)",
             f"error ratio {ORDER_RATIO_RANGE[0]:g} to {ORDER_RATIO_RANGE[1]:g}", ORDER_WHY,
             run_order),
        Case("end_reflections", "End reflections of a short track: the wait before a decision",
             "the same point settled to 1e-9 (up to 5000 periods)",
             f"decided within {REFLECTION_SETTLED_RTOL:g} with the wait, more than "
             f"{REFLECTION_EARLY_MIN:g} off without it", REFLECTION_WHY, run_end_reflections),
    ))
