"""Nonlinear pads, cases 6-8: the small-amplitude and static limits, the Newton criterion's
relative part."""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from railpad_sim.model.pad_dynamics import PadDynamics, incremental_stiffness
from railpad_sim.model.track import Geometry
from railpad_sim.solve import nonlinear
from railpad_sim.solve.bathe import NewtonStepSettings
from railpad_sim.solve.frequency import fe_receptance
from railpad_sim.solve.linear import linearise
from railpad_sim.solve.loads import HarmonicPointLoad, Ramp
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.steady import fit_harmonic
from railpad_sim.solve.stepper import make_stepper
from railpad_sim.solve.track_config import TrackConfig
from railpad_sim.sweep.simulation import LoadCommand, TrackSimulation
from railpad_sim.verification.nonlinear.common import (
    PAPER_AMPLITUDE_MAX,
    PAPER_LAG_MIN_DEG,
    PAPER_LOADS_N,
    PAPER_PHASE_DEG_MAX,
    RAMP_LAG_RANGE,
    SLS_EFFECT_RANGE,
    SLS_MATCH,
    SMALL_AMPLITUDE_RTOL,
    STATIC_RTOL,
    nonlinear_stepper,
    track,
    within,
)

from ..case import Outcome, Table

# -- 6. small-amplitude limit -----------------------------------------------------------------

def _sim(model_name, tau, bays, dt, cmd):
    cfg = TrackConfig(geometry=Geometry(bays=bays),
                      pad_dynamics=PadDynamics(dynamic_model=model_name, relaxation_time_s=tau))
    return TrackSimulation(cfg, dt, command=cmd)


def sls_diagonal(lin, tau):
    """The relaxation's change of the pads' complex stiffness alone, on the pad dofs:
    incremental_stiffness(k_t, c, w, gamma, tau) - (gamma k_t + i w c). The linearised system
    already holds gamma k_t and i w c, so the damping is passed as 0 here (with c the damping
    would be counted twice)."""
    m = lin.model
    pads = m.supported_pads
    kt = lin.static.stiffness_N_per_m[pads]
    gamma = m.pad.dynamic_factor_gamma
    return m.pad_dofs[pads], lambda w: incremental_stiffness(kt, 0.0, w, gamma, tau) - gamma * kt


@dataclasses.dataclass(frozen=True)
class SmallAmplitude:
    amplitude_m: float           # the linearised dynamic displacement's largest value
    off_deviation: float         # max |nonlinear (tau off) - linearised| / amplitude
    off_ratio_error: float       # |H_off / H_lin - 1| (time domain fits)
    effect: complex              # H_sls / H_lin - 1, frequency domain
    measured: complex            # the same from the time domain
    sls_error: float             # |H_nl / H_sls - 1|
    own_accuracy: float          # |H_lin(time) / H_lin(frequency) - 1|
    separations: int


def small_amplitude(bays=40, dt=2.5e-5, f0=200.0, n=2000):
    """P0 = 50 kN, P1 = 1 N at f0: TrackSimulation 'linearised' against 'nonlinear' with
    relaxation off (tau = 1e12 s) and with the default tau, from the same static state."""
    cmd = LoadCommand(50e3, 1.0, f0)
    tau0 = PadDynamics().relaxation_time_s
    runs, seps = {}, 0
    for name, model_name, tau in (("linearised", "linearised", 20.0),
                                  ("off", "nonlinear", 1e12), ("sls", "nonlinear", tau0)):
        sim = _sim(model_name, tau, bays, dt, cmd)
        runs[name] = sim.advance(n) - sim.linear.static.u_m[sim.model.load_dof]
        if sim.pads is not None:
            seps += sim.pads.separations
    lin = sim.linear
    amplitude = float(np.max(np.abs(runs["linearised"])))
    t = dt * np.arange(1, n + 1)
    window = 2 * round(1 / (f0 * dt))
    H = {k: fit_harmonic(t[-window:], y[-window:], f0)[0] for k, y in runs.items()}
    H_lin = fe_receptance(lin.system, lin.load_dof, [f0])[0]
    H_sls = fe_receptance(lin.system, lin.load_dof, [f0], diagonal=sls_diagonal(lin, tau0))[0]
    return SmallAmplitude(amplitude,
                          float(np.max(np.abs(runs["off"] - runs["linearised"])) / amplitude),
                          abs(H["off"] / H["linearised"] - 1), H_sls / H_lin - 1,
                          H["sls"] / H["linearised"] - 1, abs(H["sls"] / H_sls - 1),
                          abs(H["linearised"] / H_lin - 1), seps)


@dataclasses.dataclass(frozen=True)
class RelaxationEffect:
    frequency_Hz: np.ndarray
    ratios: dict                 # {static load (N): H_sls / H_lin on frequency_Hz}
    worst_amplitude: float
    worst_phase_deg: float
    least_lag_deg: float         # -phase at the lowest frequency, least over the loads
    short_tau_phase_deg: float   # |phase| at the lowest frequency, 50 kN, tau / 100


def relaxation_effect(loads=PAPER_LOADS_N, frequencies_Hz=None, bays=200):
    """The paper's model at its static loads, 10-1000 Hz (60 points by default): the SLS
    relaxation of the default tau against the linearised receptance."""
    freqs = np.geomspace(10.0, 1000.0, 60) if frequencies_Hz is None else frequencies_Hz
    m = track(bays)
    tau = PadDynamics().relaxation_time_s
    ratios, short = {}, math.nan
    for P0 in loads:
        lin = linearise(m, solve_static(m, P0))
        H0 = fe_receptance(lin.system, lin.load_dof, freqs)
        ratios[P0] = fe_receptance(lin.system, lin.load_dof, freqs,
                                   diagonal=sls_diagonal(lin, tau)) / H0
        if P0 == 50e3:
            s = fe_receptance(lin.system, lin.load_dof, freqs[:1],
                              diagonal=sls_diagonal(lin, tau / 100))[0] / H0[0]
            short = abs(float(np.degrees(np.angle(s))))
    allr = np.array(list(ratios.values()))
    return RelaxationEffect(freqs, ratios, float(np.max(np.abs(np.abs(allr) - 1))),
                            float(np.max(np.abs(np.degrees(np.angle(allr))))),
                            float(min(-np.degrees(np.angle(r[0])) for r in ratios.values())),
                            short)


def small_amplitude_passes(r: SmallAmplitude) -> bool:
    return bool(r.amplitude_m > 1e-9 and r.off_deviation < SMALL_AMPLITUDE_RTOL
                and r.off_ratio_error < SMALL_AMPLITUDE_RTOL
                and within(abs(r.effect), SLS_EFFECT_RANGE)
                and abs(r.measured - r.effect) < SLS_MATCH
                and r.sls_error < r.own_accuracy + SLS_MATCH and r.separations == 0)


def relaxation_passes(r: RelaxationEffect) -> bool:
    return bool(r.worst_amplitude < PAPER_AMPLITUDE_MAX and r.worst_phase_deg < PAPER_PHASE_DEG_MAX
                and r.least_lag_deg > PAPER_LAG_MIN_DEG
                and r.short_tau_phase_deg > PAPER_PHASE_DEG_MAX)


def run_small_amplitude(size: str) -> Outcome:
    s = small_amplitude()
    r = relaxation_effect(frequencies_Hz=np.geomspace(10.0, 1000.0, 20 if size == "tiny" else 60))
    rows = [["relaxation off: nonlinear - linearised, of the amplitude",
             f"{s.off_deviation:.1e}", f"< {SMALL_AMPLITUDE_RTOL:g}"],
            ["default tau at 200 Hz: H_nl / H_lin - 1 (time) against H_sls / H_lin - 1 "
             "(frequency)", f"{abs(s.measured - s.effect):.1e} on an effect of "
             f"{abs(s.effect):.1e}", f"< {SLS_MATCH:g}"],
            ["paper's receptances, 0-100 kN, 10-1000 Hz: amplitude change",
             f"{100 * r.worst_amplitude:.4f} %", f"< {100 * PAPER_AMPLITUDE_MAX:g} %"],
            ["the same: phase change (deg)", f"{r.worst_phase_deg:.4f}",
             f"< {PAPER_PHASE_DEG_MAX:g}"],
            ["lag at 10 Hz, least over the loads (deg)", f"{r.least_lag_deg:.4f}",
             f"> {PAPER_LAG_MIN_DEG:g}"],
            ["tau / 100 at 10 Hz, 50 kN: phase change (deg)", f"{r.short_tau_phase_deg:.3f}",
             f"> {PAPER_PHASE_DEG_MAX:g} (the check can fail)"]]

    def figure(fig):
        ax_a, ax_p = fig.subplots(2, 1, sharex=True)
        for i, (P0, q) in enumerate(r.ratios.items()):
            ax_a.semilogx(r.frequency_Hz, 100 * (np.abs(q) - 1), color=f"C{i}",
                          label=f"{P0 / 1e3:g} kN")
            ax_p.semilogx(r.frequency_Hz, np.degrees(np.angle(q)), color=f"C{i}")
        ax_a.set_ylabel("|H_sls / H_lin| - 1 (%)")
        ax_p.set_ylabel("phase of H_sls / H_lin (deg)")
        ax_p.set_xlabel("frequency (Hz)")
        ax_a.set_title("the default relaxation time's effect on the paper's receptances")
        for ax in (ax_a, ax_p):
            ax.grid(True, which="both", alpha=0.3)
        ax_a.legend(fontsize="small")
    return Outcome(small_amplitude_passes(s) and relaxation_passes(r),
                   f"relaxation off: nonlinear = linearised to {s.off_deviation:.1e}; default "
                   f"tau: time against frequency domain {abs(s.measured - s.effect):.1e}; "
                   f"paper's receptances moved by {100 * r.worst_amplitude:.4f} % and "
                   f"{r.worst_phase_deg:.4f} deg", Table(["check", "measured", "allowed"], rows),
                   figure, {"off_deviation": float(s.off_deviation),
                            "paper_amplitude_change_pct": float(100 * r.worst_amplitude),
                            "paper_phase_change_deg": float(r.worst_phase_deg)})


# -- 7. static limit --------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class SlowRamp:
    fractions: tuple
    lag_ratios: tuple          # lag / ((gamma - 1) tau) at each fraction of the ramp
    u_error: float             # after the hold: max |u - u_static| / max |u_static|
    force_error: float
    separations: int
    t_s: np.ndarray
    u_load_m: np.ndarray       # load-point displacement every step
    static_t_s: np.ndarray
    static_u_m: np.ndarray     # solve_static of the present load at static_t_s


def slow_ramp(bays=40, hold_s=0.04):
    """0 -> 100 kN ramped over 100 ms = 100 tau (tau = 1 ms), then held ``hold_s``; dt = 0.2 ms.
    The lag behind solve_static of the present load at 25, 50, 75 and 100 % of the ramp."""
    m = track(bays)
    P, Tr, dt, tau = 100e3, 0.1, 2e-4, 1e-3
    gamma = m.pad.dynamic_factor_gamma
    st, tr, _ = nonlinear_stepper(m, 0.0, tau, dt, Ramp(P, Tr))
    fracs, lags, u, t_st, u_st = (0.25, 0.5, 0.75, 1.0), [], [], [0.0], [0.0]
    for frac in fracs:
        u.extend(st.advance(round(frac * Tr / dt) - st.n_steps, record_dofs=m.load_dof))
        s = solve_static(m, frac * P)
        deficit = 1 - st.u[m.load_dof] / s.u_m[m.load_dof]
        lags.append(deficit * frac * Tr / ((gamma - 1) * tau))  # deficit ~ lag / t, u ~ t
        t_st.append(frac * Tr)
        u_st.append(s.u_m[m.load_dof])
    u.extend(st.advance(round(hold_s / dt), record_dofs=m.load_dof))
    s = solve_static(m, P)
    t_st.append(Tr + hold_s)
    u_st.append(s.u_m[m.load_dof])
    F = tr.pad_forces_N(st.system.internal)
    return SlowRamp(fracs, tuple(lags), float(np.max(np.abs(st.u - s.u_m)) / np.max(np.abs(s.u_m))),
                    float(np.max(np.abs(F - s.preload_N)) / s.preload_N.max()),
                    st.system.internal.separations, dt * np.arange(1, len(u) + 1),
                    np.asarray(u).ravel(), np.array(t_st), np.array(u_st))


def slow_ramp_passes(r: SlowRamp) -> bool:
    return bool(all(within(q, RAMP_LAG_RANGE) for q in r.lag_ratios)
                and r.u_error < STATIC_RTOL and r.force_error < STATIC_RTOL
                and r.separations == 0)


def run_slow_ramp(size: str) -> Outcome:
    r = slow_ramp()
    rows = [[f"{100 * f:g} % of the ramp", f"{q:.3f}",
             f"{RAMP_LAG_RANGE[0]:g} to {RAMP_LAG_RANGE[1]:g}"]
            for f, q in zip(r.fractions, r.lag_ratios)]
    rows.append(["40 ms after the ramp: displacements, pad forces",
                 f"{r.u_error:.1e}, {r.force_error:.1e}", f"< {STATIC_RTOL:g}"])

    def figure(fig):
        ax = fig.subplots()
        ax.plot(1e3 * r.t_s, -1e3 * r.u_load_m, label="load point, nonlinear pads")
        ax.plot(1e3 * r.static_t_s, -1e3 * r.static_u_m, "ko",
                label="solve_static of the present load")
        ax.set_xlabel("t (ms)")
        ax.set_ylabel("downward deflection (mm)")
        ax.set_title("0 -> 100 kN over 100 ms (tau = 1 ms), then held")
        ax.grid(True, alpha=0.3)
        ax.legend()
    return Outcome(slow_ramp_passes(r),
                   f"lag {min(r.lag_ratios):.2f} to {max(r.lag_ratios):.2f} of (gamma - 1) tau "
                   f"during the ramp; settled to {max(r.u_error, r.force_error):.1e} of "
                   f"solve_static", Table(["when", "lag / ((gamma - 1) tau), or error",
                                           "allowed"], rows), figure,
                   {"settled_error": max(r.u_error, r.force_error)})


# -- 8. the Newton criterion's relative part ---------------------------------------------------

#: (P1 (N), f0 (Hz)) about P0 = 100 kN; the largest change it may make, relative to the
#: dynamic amplitude (history) and to the steady fundamental
NEWTON_STATIC_N = 100e3
NEWTON_CASES = ((10e3, 100.0), (10e3, 250.0), (30e3, 100.0), (30e3, 250.0))
NEWTON_EFFECT_MAX = 1e-4


@dataclasses.dataclass(frozen=True)
class NewtonEffect:
    """Per (P1, f0) of ``cases``: the largest difference of the load-point displacement history
    with the default ``integration.relative_tolerance`` (1e-3) from the absolute criterion
    alone (0), over the history's dynamic amplitude (``history``), and the same for the
    fundamental fitted over the last period (``fundamental``)."""

    cases: tuple
    history: tuple
    fundamental: tuple


def newton_tolerance_effect(cases=NEWTON_CASES, periods=20, bays=200, tau_s=20.0):
    """The runs of :class:`NewtonEffect`: P0 + P1 sin(2 pi f0 t) from the static state of P0
    = :data:`NEWTON_STATIC_N` on the nonlinear track (default tau), 40 steps a period, on the
    stepper the CLI and track_node use (:func:`railpad_sim.solve.stepper.make_stepper`)."""
    m = track(bays)
    s = solve_static(m, NEWTON_STATIC_N)
    default = NewtonStepSettings().relative_tolerance
    history, fundamental = [], []
    for P1, f0 in cases:
        dt, n = 1.0 / (40 * f0), 40 * periods
        y = {}
        for rel in (default, 0.0):
            st = make_stepper(nonlinear.build(m, s, tau_s).system(), dt,
                              HarmonicPointLoad(m.n_dofs, m.load_dof, P1, f0,
                                                static_N=NEWTON_STATIC_N),
                              u0=s.u_m, relative_tolerance=rel)
            y[rel] = np.asarray(st.advance(n, record_dofs=m.load_dof))
        t = dt * np.arange(1, n + 1)
        amp = float(np.max(np.abs(y[0.0] - s.u_m[m.load_dof])))
        history.append(float(np.max(np.abs(y[default] - y[0.0]))) / amp)
        z = [fit_harmonic(t[-40:], y[r][-40:], f0)[0] for r in (default, 0.0)]
        fundamental.append(abs(z[0] / z[1] - 1))
    return NewtonEffect(tuple(cases), tuple(history), tuple(fundamental))


def run_newton_tolerance(size: str) -> Outcome:
    r = newton_tolerance_effect(NEWTON_CASES[::3] if size == "tiny" else NEWTON_CASES,
                                5 if size == "tiny" else 20)
    ok = max(r.history) < NEWTON_EFFECT_MAX and max(r.fundamental) < NEWTON_EFFECT_MAX
    rows = [[f"{P1 / 1e3:g}", f"{f0:g}", f"{h:.2e}", f"{z:.2e}"]
            for (P1, f0), h, z in zip(r.cases, r.history, r.fundamental)]
    return Outcome(bool(ok), f"largest change of the history {max(r.history):.1e} of its dynamic "
                             f"amplitude, of the steady fundamental {max(r.fundamental):.1e} "
                             f"(allowed {NEWTON_EFFECT_MAX:g})",
                   Table(["P1 (kN)", "f0 (Hz)", "history change / amplitude",
                          "fundamental change"], rows), None,
                   {"history_max": max(r.history), "fundamental_max": max(r.fundamental)})


