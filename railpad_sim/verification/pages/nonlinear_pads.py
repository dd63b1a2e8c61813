"""Page: the nonlinear railpads (:mod:`railpad_sim.solve.pad_dynamics`) in the time domain.

Every reference here is independent of :class:`railpad_sim.solve.pad_dynamics.NonlinearPads`: the
pad law, its free energy and its dissipation are restated in
:mod:`railpad_sim.verification.nonlinear_reference` from the docstrings alone; solve_ivp,
solve_static, the linearised model and the frequency-domain solve are the other references.

The functions below compute and return the measured numbers (no judging); the cases judge them
with the module's tolerances, and ``test/test_nonlinear_pads.py`` asserts the same numbers
against the same tolerances at the full size's arguments (the defaults here). The pure-Python
stepper costs 0.5-1 ms a step, so the ``tiny`` size runs shorter histories.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.optimize import brentq

from railpad_sim.model.banded import matvec
from railpad_sim.model.pad import PadLaw
from railpad_sim.model.track import Geometry, TrackModel
from railpad_sim.solve import nonlinear
from railpad_sim.solve.bathe import BatheStepper, NewtonStepSettings
from railpad_sim.solve.frequency import fe_receptance
from railpad_sim.solve.linear import linearise
from railpad_sim.solve.loads import HarmonicPointLoad, PointLoad, Ramp, Step
from railpad_sim.solve.pad_dynamics import NonlinearPads, PadDynamics, incremental_stiffness
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.steady import fit_harmonic
from railpad_sim.solve.stepper import make_stepper
from railpad_sim.solve.system import DynamicSystem
from railpad_sim.solve.track_config import TrackConfig
from railpad_sim.sweep.simulation import LoadCommand, TrackSimulation

from ...api import Track
from .. import nonlinear_reference as ref
from ..case import Case, Outcome, Page, Table

# -- tolerances (each argued in its case's ``why``) --------------------------------------------

#: 1. the oscillator: error ratio per halving of dt, largest error at the coarsest step,
#: Richardson's error as a fraction of the finest one, the reference's own error
OSC_RATIO_RANGE = (3.6, 4.4)
OSC_ERROR_MAX = 0.01
OSC_RICHARDSON_FRACTION = 0.1
OSC_REFERENCE_RTOL = 1e-8
#: 2. the nonlinear track: error ratio per halving of dt, largest error at 40 steps a period
TRACK_RATIO_RANGE = (3.5, 4.5)
TRACK_ERROR_MAX = 0.01
#: 3. energy: undamped pulse work stored, drift while ringing, ringing kept; damped imbalance
#: and the least share of each dissipation
PULSE_WORK_RTOL = 3e-4
UNDAMPED_DRIFT_MAX = 1e-4
RINGING_MIN = 0.3
Z_HELD_RTOL = 1e-12
DAMPED_IMBALANCE_MAX = 1e-3
DASHPOT_SHARE_MIN = 0.3
RELAXATION_SHARE_MIN = 0.2
#: 4 and 7. settled to solve_static (relative to the largest displacement / preload); the bay
#: count's effect on the static state near the load
STATIC_RTOL = 1e-4
BAYS_RTOL = 1e-9
#: the pad force against the independent law at the pads' state: |F - F_ref| <= rtol F + atol
LAW_RTOL, LAW_ATOL_N = 1e-12, 1e-9
#: 5. lift-off: energy imbalance (elastic, damped), gain per episode (of the largest work),
#: pads off at once, the one-mass flight's gain (of its work)
LIFT_OFF_IMBALANCE_ELASTIC = 1e-4
LIFT_OFF_IMBALANCE_DAMPED = 1e-3
EPISODE_GAIN_MAX = 1e-4
LIFT_OFF_MIN_SEPARATED = 3
FLIGHT_GAIN_MAX = 0.01
#: 6. small amplitude: relaxation off, nonlinear against linearised; with the default tau, the
#: time-domain ratio against the frequency domain's; the effect's expected size; the paper's
#: receptances under the default tau; the lag it must show at 10 Hz; tau / 100 must move it
SMALL_AMPLITUDE_RTOL = 1e-4
SLS_MATCH = 3e-6
SLS_EFFECT_RANGE = (1e-5, 1e-3)
PAPER_AMPLITUDE_MAX = 1e-3
PAPER_PHASE_DEG_MAX = 0.1
PAPER_LAG_MIN_DEG = 1e-3
#: 7. the ramp's lag over (gamma - 1) tau
RAMP_LAG_RANGE = (0.5, 1.1)

PAPER_LOADS_N = (0.0, 25e3, 50e3, 75e3, 100e3)


def _law():
    return PadLaw()


def track(bays, law=None):
    return TrackModel(geometry=Geometry(bays=bays), pad=_law() if law is None else law)


def nonlinear_stepper(model, static_load_N, tau_s, dt_s, load):
    """A BatheStepper (the specification) on the nonlinear track, at rest in the static state
    of ``static_load_N`` with the pads relaxed there; ``load`` a scalar function of t (N) at the
    load dof (the whole load, static part included). Returns (stepper, nonlinear track, static
    state)."""
    s = solve_static(model, static_load_N)
    tr = nonlinear.build(model, s, tau_s)
    st = BatheStepper(tr.system(), dt_s, PointLoad(model.n_dofs, model.load_dof, load),
                      u0=s.u_m)
    return st, tr, s


def pulse(P0, P2, Tp):
    """P0 plus a sin^2 pulse of height P2 lasting Tp (s)."""
    return lambda t: P0 + (P2 * math.sin(math.pi * t / Tp) ** 2 if t < Tp else 0.0)


def windowed_harmonic(P0, P1, f0, t_on):
    """P0 + P1 sin(2 pi f0 t), the harmonic faded in by sin^2 over t_on (s)."""
    def load(t):
        w = math.sin(0.5 * math.pi * t / t_on) ** 2 if t < t_on else 1.0
        return P0 + P1 * w * math.sin(2 * math.pi * f0 * t)
    return load


def _law_excess(law, pads, F):
    """max(|F - F_ref| - LAW_RTOL F_ref) (N) over the pads: F against the independent law."""
    mine = ref.total(law, pads.x, pads.xd, pads.z)
    return float(np.max(np.abs(F - mine) - LAW_RTOL * mine))


def _error_vs_dt(fig, series, ylabel, title, extra=None):
    """Errors against dt on log axes, ``series`` {label: (dt, errors)}, with a slope-2 line
    through the first series' coarsest point; ``extra(ax)`` draws more."""
    ax = fig.subplots()
    for i, (label, (dts, e)) in enumerate(series.items()):
        ax.loglog(dts, e, "o-", color=f"C{i}", label=label)
    dts, e = next(iter(series.values()))
    dts = np.asarray(dts)
    ax.loglog(dts, e[0] * (dts / dts[0]) ** 2, "k--", label="slope 2")
    if extra:
        extra(ax)
    ax.set_xlabel("dt (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small")


def _within(x, bounds):
    return bounds[0] < x < bounds[1]


# -- 1. one pad, one mass, against solve_ivp --------------------------------------------------

MASS, K_LIN, C_LIN, TAU_1 = 200.0, 2e6, 500.0, 4e-3   # kg, N/m, N s/m, s
T_1 = 0.04                                            # s: about four periods of ~93 Hz
OSC_STEPS_0 = 200                                     # steps over T_1 at the coarsest dt


def _x_static(load_N):
    law = _law()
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
    law = _law()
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
    return bool(all(_within(q, OSC_RATIO_RANGE) for q in r.ratios)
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
        _error_vs_dt(fig, {c: (r.dt_s, r.errors) for c, r in results.items()},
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
        ok &= all(_within(q, TRACK_RATIO_RANGE) for q in r.ratios[name]) and e[0] < TRACK_ERROR_MAX
        rows += [[name, f"{r.dt_s[k] * 1e6:g} -> {r.dt_s[k + 1] * 1e6:g}",
                  f"{e[k]:.3e} -> {e[k + 1]:.3e}", f"{r.ratios[name][k]:.3f}",
                  f"{np.log2(r.ratios[name][k]):.3f}"] for k in range(2)]
    ratios = [q for v in r.ratios.values() for q in v]

    def figure(fig):
        _error_vs_dt(fig, {q: (r.dt_s, e) for q, e in r.errors.items()},
                     "max error / max change (Richardson reference)",
                     "20 bays, 50 kN + 20 kN at 250 Hz, tau = 2 ms")
    return Outcome(bool(ok), f"error ratios {min(ratios):.3f} to {max(ratios):.3f} (order "
                             f"{np.log2(min(ratios)):.2f} to {np.log2(max(ratios)):.2f}); "
                             f"{max(e[0] for e in r.errors.values()):.1e} at 40 steps a period",
                   Table(["history", "dt (us)", "error", "ratio", "order"], rows), figure,
                   {"order_min": float(np.log2(min(ratios))),
                    "order_max": float(np.log2(max(ratios))),
                    "error_40_steps": max(e[0] for e in r.errors.values())})


# -- 3. energy --------------------------------------------------------------------------------

def bathe_decay(w_dt):
    """1 - spectral radius of one Bathe step (gamma = 0.5) for an undamped oscillator."""
    system = DynamicSystem.with_diagonal_damping(np.array([[1.0]]), np.array([[1.0]]),
                                                 np.array([0.0]))
    A = np.zeros((2, 2))
    for j, (u0, v0) in enumerate(((1.0, 0.0), (0.0, 1.0))):
        st = BatheStepper(system, w_dt, lambda t: np.zeros(1), u0=[u0], v0=[v0])
        st.step()
        A[:, j] = st.u[0], st.v[0]
    return 1.0 - max(abs(np.linalg.eigvals(A)))


@dataclasses.dataclass(frozen=True)
class UndampedEnergy:
    work_J: float              # the pulse's work
    stored_error: float        # (H - H0) / W - 1 at the pulse's end
    drift: float               # max |H - H(pulse end)| / W while ringing
    ringing: float             # max kinetic energy over the last 1000 steps / W
    z_change: float            # max |z - z0| / z0 (z is never relaxed)
    separations: int
    t_s: np.ndarray            # sampled every 10 steps from the pulse's end
    stored_J: np.ndarray       # H - H0 there


def undamped_energy(n_free=10_000, bays=20):
    """No dissipation anywhere (c0 = 0, tau = inf, no rail damping): from the static state of
    50 kN a sin^2 pulse of +30 kN for 5 ms, steps of 10 us, then ``n_free`` steps ringing."""
    law = PadLaw(damping_c0_N_s_per_m=0.0)
    m = track(bays, law)
    P0, Tp, dt = 50e3, 5e-3, 1e-5
    load = pulse(P0, 30e3, Tp)
    st, tr, s = nonlinear_stepper(m, P0, math.inf, dt, load)
    pads, dof = st.system.internal, m.load_dof

    def H():
        return sum(ref.track_energy(m, st.u, st.v, pads.z, pads.top, law)) - P0 * st.u[dof]

    H0, W, u_prev, f_prev = H(), 0.0, st.u[dof], 0.0
    for _ in range(round(Tp / dt)):
        st.step()
        f = load(st.t_s) - P0
        W += 0.5 * (f + f_prev) * (st.u[dof] - u_prev)
        u_prev, f_prev = st.u[dof], f
    held, kinetic, t = [H() - H0], [], [st.t_s]
    for _ in range(n_free // 10):
        st.advance(10)
        held.append(H() - H0)
        kinetic.append(0.5 * st.v @ matvec(m.mass_band, st.v))
        t.append(st.t_s)
    stored = np.array(held)
    z0 = s.pad_compression_m[m.supported_pads]
    return UndampedEnergy(W, stored[0] / W - 1, float(np.max(np.abs(stored - stored[0])) / W),
                          max(kinetic[-100:]) / W, float(np.max(np.abs(pads.z - z0) / z0)),
                          pads.separations, np.array(t), stored)


@dataclasses.dataclass(frozen=True)
class DampedBalance:
    imbalance: float           # max |W - stored - dashpot - relaxation| / W_end
    dashpot_share: float       # dashpot dissipation / W at the end
    relaxation_share: float
    separations: int
    t_s: np.ndarray
    rows: np.ndarray           # (work, stored, dashpot, relaxation) (J) at every step


def damped_balance(n=3000, bays=20):
    """The paper's damping and tau = 5 ms, the same pulse from 50 kN, ``n`` steps of 20 us:
    input work against stored energy plus the dashpot and relaxation dissipations, each
    integrated from the independent law (trapezoidal)."""
    law = _law()
    m = track(bays)
    P0, Tp, dt, tau = 50e3, 5e-3, 2e-5, 5e-3
    load = pulse(P0, 30e3, Tp)
    st, tr, s = nonlinear_stepper(m, P0, tau, dt, load)
    pads, dof, pd = st.system.internal, m.load_dof, st.system.internal.top

    def H():
        return sum(ref.track_energy(m, st.u, st.v, pads.z, pd)) - P0 * st.u[dof]

    def rates():
        x, xd = st.u[pd], st.v[pd]
        return (np.sum(ref.dashpot_power(law, x, xd, pads.z)),
                np.sum(ref.relaxation_power(law, x, pads.z, tau)))

    H0, W, D = H(), 0.0, np.zeros(2)
    u_prev, f_prev, r_prev = st.u[dof], 0.0, np.array(rates())
    steps = []
    for _ in range(n):
        st.step()
        f = load(st.t_s) - P0
        W += 0.5 * (f + f_prev) * (st.u[dof] - u_prev)
        r = np.array(rates())
        D += 0.5 * dt * (r + r_prev)
        u_prev, f_prev, r_prev = st.u[dof], f, r
        steps.append((W, H() - H0, *D))
    rows = np.array(steps)
    W_end = rows[-1, 0]
    imbalance = np.max(np.abs(rows[:, 0] - rows[:, 1] - rows[:, 2] - rows[:, 3])) / W_end
    return DampedBalance(float(imbalance), rows[-1, 2] / W_end, rows[-1, 3] / W_end,
                         pads.separations, dt * np.arange(1, n + 1), rows)


def undamped_passes(r: UndampedEnergy) -> bool:
    return bool(abs(r.stored_error) < PULSE_WORK_RTOL and r.drift < UNDAMPED_DRIFT_MAX
                and r.ringing > RINGING_MIN and r.z_change <= Z_HELD_RTOL
                and r.separations == 0)


def damped_passes(r: DampedBalance) -> bool:
    return bool(r.imbalance < DAMPED_IMBALANCE_MAX and r.dashpot_share > DASHPOT_SHARE_MIN
                and r.relaxation_share > RELAXATION_SHARE_MIN and r.separations == 0)


def run_energy(size: str) -> Outcome:
    tiny = size == "tiny"
    u = undamped_energy(1000 if tiny else 10_000)
    d = damped_balance(1500 if tiny else 3000)
    rows = [["undamped elastic pads, tau = inf", f"{u.work_J:.3f}",
             f"stored at the pulse's end {u.stored_error:+.1e} of W; drift {u.drift:.1e} of W "
             f"over {u.t_s[-1] - u.t_s[0]:.3f} s of ringing (kinetic up to {u.ringing:.2f} W)",
             f"{PULSE_WORK_RTOL:g}; {UNDAMPED_DRIFT_MAX:g}"],
            ["paper's damping, tau = 5 ms", f"{d.rows[-1, 0]:.3f}",
             f"imbalance {d.imbalance:.1e} of W; dashpots {d.dashpot_share:.1%}, relaxation "
             f"{d.relaxation_share:.1%} of W", f"{DAMPED_IMBALANCE_MAX:g}; shares > "
             f"{DASHPOT_SHARE_MIN:.0%}, {RELAXATION_SHARE_MIN:.0%}"]]

    def figure(fig):
        ax_u, ax_d = fig.subplots(2, 1)
        ax_u.plot(1e3 * u.t_s, (u.stored_J - u.stored_J[0]) / u.work_J * 1e6)
        ax_u.set_ylabel("(H - H_pulse end) / W (ppm)")
        ax_u.set_xlabel("t (ms)")
        ax_u.set_title(f"undamped: drift while ringing (allowed {UNDAMPED_DRIFT_MAX * 1e6:g} ppm)")
        t = 1e3 * d.t_s
        for k, label in enumerate(("input work", "stored", "dashpots", "relaxation")):
            ax_d.plot(t, d.rows[:, k], label=label)
        ax_d.plot(t, d.rows[:, 1] + d.rows[:, 2] + d.rows[:, 3], "k:",
                  label="stored + dissipated")
        ax_d.set_xlabel("t (ms)")
        ax_d.set_ylabel("energy (J)")
        ax_d.set_title("damped, relaxing pads: the balance")
        for ax in (ax_u, ax_d):
            ax.grid(True, alpha=0.3)
        ax_d.legend(fontsize="small")
    return Outcome(undamped_passes(u) and damped_passes(d),
                   f"undamped drift {u.drift:.1e} of the work (allowed "
                   f"{UNDAMPED_DRIFT_MAX:g}); damped imbalance {d.imbalance:.1e} (allowed "
                   f"{DAMPED_IMBALANCE_MAX:g}) with dashpots {d.dashpot_share:.0%} and "
                   f"relaxation {d.relaxation_share:.0%} of the work",
                   Table(["run", "input work W (J)", "measured", "allowed"], rows), figure,
                   {"undamped_drift": float(u.drift), "damped_imbalance": float(d.imbalance)})


# -- 4. the 0 -> 100 kN step in TrackSimulation ------------------------------------------------

@dataclasses.dataclass(frozen=True)
class StaticStep:
    min_force_N: float               # least pad force over the run
    separated_force_max_N: float     # largest |force| of a separated pad (0 if none separated)
    contact_force_min_N: float       # least force of a pad in contact
    law_excess_N: float              # max over the run of |F - F_ref| - LAW_RTOL F_ref
    u_error: float                   # max |u - u_static| / max |u_static| at the end
    force_error: float               # max |F - preload| / max preload at the end
    t_end_s: float
    bays_u_error: float              # load-point static deflection: these bays against 200
    bays_preload_error: float        # pads within 6 m of the load: these bays against 200
    t_s: np.ndarray
    middle_force_N: np.ndarray
    middle_static_N: float


def static_step(bays=60, n=1000, dt=1e-4, tau=2e-3):
    """TrackSimulation with nonlinear pads at rest at 0 kN, then a command of 100 kN (the load
    steps, the track follows), ``n`` steps of ``dt``."""
    law = _law()
    cfg = TrackConfig(geometry=Geometry(bays=bays),
                      pad_dynamics=PadDynamics(dynamic_model="nonlinear", relaxation_time_s=tau))
    sim = TrackSimulation(cfg, dt)
    sim.apply(LoadCommand(100e3))
    s = solve_static(sim.model, 100e3)
    supported = sim.model.supported_pads
    mid = sim.model.middle_pad
    fmin, con_min, sep_max, excess, mids = math.inf, math.inf, 0.0, -math.inf, []
    for _ in range(n):
        sim.advance(1)
        F = sim.pad_force_N()
        pads = sim.pads
        assert pads is not None         # the nonlinear model
        Fs = F[supported]
        fmin = min(fmin, float(F.min()))
        if (~pads.contact).any():
            sep_max = max(sep_max, float(np.abs(Fs[~pads.contact]).max()))
        if pads.contact.any():
            con_min = min(con_min, float(Fs[pads.contact].min()))
        excess = max(excess, _law_excess(law, pads, Fs))
        mids.append(F[mid])
    u = sim.total_displacement()
    s200 = solve_static(track(200), 100e3)
    near = slice(bays // 2 - 10, bays // 2 + 11)
    near200 = slice(100 - 10, 100 + 11)
    return StaticStep(
        fmin, sep_max, con_min, excess,
        float(np.max(np.abs(u - s.u_m)) / np.max(np.abs(s.u_m))),
        float(np.max(np.abs(sim.pad_force_N() - s.preload_N)) / s.preload_N.max()),
        sim.stepper.t_s,
        abs(s.u_m[sim.model.load_dof] / s200.u_m[track(200).load_dof] - 1),
        float(np.max(np.abs(s.preload_N[near] / s200.preload_N[near200] - 1))),
        dt * np.arange(1, n + 1), np.array(mids), float(s.preload_N[mid]))


def static_step_passes(r: StaticStep) -> bool:
    return bool(r.min_force_N >= 0.0 and r.separated_force_max_N == 0.0
                and r.contact_force_min_N > 0.0 and r.law_excess_N <= LAW_ATOL_N
                and r.u_error < STATIC_RTOL and r.force_error < STATIC_RTOL
                and r.bays_u_error <= BAYS_RTOL and r.bays_preload_error <= BAYS_RTOL)


def run_static_step(size: str) -> Outcome:
    r = static_step()
    rows = [["least pad force (N)", f"{r.min_force_N:.1f}", ">= 0"],
            ["force of a separated pad (N)", f"{r.separated_force_max_N:g}", "0 exactly"],
            ["least force in contact (N)", f"{r.contact_force_min_N:.1f}", "> 0"],
            ["|F - F_law| - 1e-12 F_law (N)", f"{r.law_excess_N:.1e}", f"<= {LAW_ATOL_N:g}"],
            [f"displacements at {r.t_end_s * 1e3:.0f} ms, of the largest", f"{r.u_error:.1e}",
             f"< {STATIC_RTOL:g}"],
            [f"pad forces at {r.t_end_s * 1e3:.0f} ms, of the largest preload",
             f"{r.force_error:.1e}", f"< {STATIC_RTOL:g}"],
            ["static state near the load, 60 against 200 bays",
             f"{max(r.bays_u_error, r.bays_preload_error):.1e}", f"<= {BAYS_RTOL:g}"]]

    def figure(fig):
        ax = fig.subplots()
        ax.plot(1e3 * r.t_s, r.middle_force_N / 1e3, label="middle pad, TrackSimulation")
        ax.axhline(r.middle_static_N / 1e3, color="k", ls="--", label="solve_static, 100 kN")
        ax.set_xlabel("t (ms)")
        ax.set_ylabel("pad force (kN)")
        ax.set_title("0 -> 100 kN step, nonlinear pads, tau = 2 ms")
        ax.grid(True, alpha=0.3)
        ax.legend()
    return Outcome(static_step_passes(r),
                   f"settled at {r.t_end_s * 1e3:.0f} ms to {max(r.u_error, r.force_error):.1e} "
                   f"of solve_static (allowed {STATIC_RTOL:g}); least pad force "
                   f"{r.min_force_N / 1e3:.2f} kN",
                   Table(["quantity", "measured", "allowed"], rows), figure,
                   {"settled_error": max(r.u_error, r.force_error),
                    "min_pad_force_kN": r.min_force_N / 1e3})


# -- 5. lift-off ------------------------------------------------------------------------------

def lift_off_cases():
    """{name: (law, tau (s), P0 (N), load, dt (s), steps)}."""
    return {
        # elastic, undamped (c0 = 0, tau = inf): the rail, at rest at 0 kN, is pulled up by a
        # 120 kN sin^2 pulse of 5 ms; up to 11 pads fly off, the rail falls back and bounces
        # again (nothing damps it): two lift-off episodes in 14.5 ms
        "elastic upward pulse": (PadLaw(damping_c0_N_s_per_m=0.0), math.inf, 0.0,
                                 pulse(0.0, -120e3, 5e-3), 1e-5, 1450),
        # the paper's damping, tau = 5 ms: 50 kN + 120 kN sin at 50 Hz; the middle pads lift
        # off once a cycle (two episodes in 40 ms), z held while they are off
        "damped large harmonic": (_law(), 5e-3, 50e3,
                                  lambda t: 50e3 + 120e3 * math.sin(2 * math.pi * 50.0 * t),
                                  2e-5, 2000),
    }


@dataclasses.dataclass(frozen=True)
class LiftOff:
    separated_force_max_N: float
    contact_force_min_N: float
    law_excess_N: float
    contact_mismatches: int      # steps x pads where the contact flag is not F_e + c x' > 0
    min_dissipation: float       # least dissipation rate, of the largest (>= -1e-9: passive)
    separations: int             # counted by NonlinearPads
    transitions: int             # contact -> separated, seen step by step
    most_separated: int
    imbalance: float             # max |E + D - W| / max |W|
    episodes: int
    worst_gain: float            # largest (E after - E before - work between) / max |W|
    t_s: np.ndarray
    separated: np.ndarray        # pads off at each step
    balance: np.ndarray          # (E + D - W) / max |W| at each step


def lift_off(case, n=None, bays=20):
    """The rail lifting off its pads and landing again (``lift_off_cases``; ``n`` steps, default
    the case's): forces, contact and counts step by step, the energy E = KE + strain + sum psi_c
    against the work W and the integrated dissipation D, and the gain per episode."""
    law, tau, P0, load, dt, n_case = lift_off_cases()[case]
    n = n_case if n is None else n
    m = track(bays, law)
    st, tr, s = nonlinear_stepper(m, P0, tau, dt, load)
    pads, dof, pd = st.system.internal, m.load_dof, st.system.internal.top
    worst_d = [0.0]

    def mechanical():
        return (0.5 * st.v @ matvec(m.mass_band, st.v)
                + 0.5 * st.u @ matvec(m.beam_stiffness_band, st.u))

    def energy(xs):
        return mechanical() + np.sum(ref.psi_contact(law, st.u[pd], pads.z, xs))

    def dissipation_rate(xs):
        d = ref.dissipation_contact(law, st.u[pd], st.v[pd], pads.z, tau, xs)
        worst_d[0] = min(worst_d[0], d.min() / max(1.0, np.abs(d).max()))
        return d.sum()

    xs, z_xs = ref.contact_compression(law, pads.z), pads.z.copy()   # where pads touch the rail
    E0, W, D = energy(xs), 0.0, 0.0
    u_prev, f_prev, d_prev = st.u[dof], load(0.0), dissipation_rate(xs)
    contact_prev, transitions, steps = pads.contact.copy(), 0, []
    sep_max, con_min, excess, mismatches = 0.0, math.inf, -math.inf, 0
    for _ in range(n):
        st.step()
        f = load(st.t_s)
        W += 0.5 * (f + f_prev) * (st.u[dof] - u_prev)
        if not np.array_equal(pads.z, z_xs):     # z held (tau = inf): x* is too
            xs, z_xs = ref.contact_compression(law, pads.z), pads.z.copy()
        d = dissipation_rate(xs)
        D += 0.5 * dt * (d + d_prev)
        u_prev, f_prev, d_prev = st.u[dof], f, d
        F = pads.total_force_N()
        if (~pads.contact).any():
            sep_max = max(sep_max, float(np.abs(F[~pads.contact]).max()))
        con_min = min(con_min, float(F[pads.contact].min(initial=math.inf)))
        excess = max(excess, _law_excess(law, pads, F))
        fe = ref.elastic(law, pads.x, pads.z)
        mismatches += int(np.count_nonzero(pads.contact != (fe + ref.damping(law, fe) * pads.xd
                                                            > 0)))
        transitions += int(np.count_nonzero(contact_prev & ~pads.contact))
        contact_prev = pads.contact.copy()
        psi_all = np.sum(ref.psi(law, st.u[pd], pads.z))
        steps.append((energy(xs) - E0, W, D, pads.separated, mechanical() + psi_all))
    rows = np.array(steps)
    W_scale = np.max(np.abs(rows[:, 1]))
    balance = (rows[:, 0] + rows[:, 2] - rows[:, 1]) / W_scale
    separated = rows[:, 3] > 0
    edges = np.flatnonzero(np.diff(separated.astype(int)))
    starts = [i for i in edges if not separated[i]]           # last all-contact step before
    ends = [i + 1 for i in edges if separated[i]]             # first all-contact step after
    gains = [((rows[b, 4] - rows[a, 4]) - (rows[b, 1] - rows[a, 1])) / W_scale
             for a, b in zip(starts, ends)]
    episodes = len(starts) if len(ends) == len(starts) else -1   # -1: one never re-contacted
    return LiftOff(sep_max, con_min, excess, mismatches, worst_d[0], pads.separations,
                   transitions, int(rows[:, 3].max()), float(np.max(np.abs(balance))), episodes,
                   max(gains, default=-math.inf), dt * np.arange(1, n + 1), rows[:, 3], balance)


def lift_off_imbalance_max(case) -> float:
    """With relaxation, z is held while a pad is separated, so its rate (and the relaxation's
    dissipation) jumps at every lift-off and re-contact: a local error at each switching step
    that shrinks with dt (measured 3.4e-4 at dt = 20 us, 1.0e-4 at 10 us), hence the damped
    bound 1e-3; the elastic case has no such jump (1e-4)."""
    return (LIFT_OFF_IMBALANCE_ELASTIC if math.isinf(lift_off_cases()[case][1])
            else LIFT_OFF_IMBALANCE_DAMPED)


@dataclasses.dataclass(frozen=True)
class Flight:
    gain_J: float          # energy after re-contact - before lift-off - work in between
    work_J: float          # all the work put in
    separations: int
    re_contacted: bool


def long_flight(steps=5000):
    """One 30 kg mass on one elastic pad (c0 = 0), tau = 1 ms, pulled up by a 40 kN sin^2 pulse
    of 4 ms: the mass flies ~3 mm above the pad for ~5 tau. Stepped at 10 us until re-contact
    (at most ``steps``)."""
    law, tau, M = PadLaw(damping_c0_N_s_per_m=0.0), 1e-3, 30.0
    pads = NonlinearPads(law, [0], tau)
    system = DynamicSystem(np.array([[M]]), np.array([[0.0]]), np.array([[0.0]]), pads)
    load = pulse(0.0, -40e3, 4e-3)
    st = BatheStepper(system, 1e-5, PointLoad(1, 0, load))

    def energy():
        return 0.5 * M * st.v[0] ** 2 + float(ref.psi(law, st.u[0], pads.z[0]))

    W, u_prev, f_prev = 0.0, 0.0, 0.0
    before = None
    for _ in range(steps):
        was_in_contact, e_prev, w_prev = bool(pads.contact[0]), energy(), W
        st.step()
        f = load(st.t_s)
        W += 0.5 * (f + f_prev) * (st.u[0] - u_prev)
        u_prev, f_prev = st.u[0], f
        if was_in_contact and not pads.contact[0] and before is None:
            before = (e_prev, w_prev)
        if before is not None and not was_in_contact and pads.contact[0]:
            break
    gain = math.nan if before is None else energy() - before[0] - (W - before[1])
    return Flight(gain, W, pads.separations, bool(pads.contact[0]))


def lift_off_passes(case, r: LiftOff, min_episodes=2) -> bool:
    return bool(r.separated_force_max_N == 0.0 and r.contact_force_min_N > 0.0
                and r.law_excess_N <= LAW_ATOL_N and r.contact_mismatches == 0
                and r.min_dissipation >= -1e-9 and r.separations == r.transitions > 0
                and r.most_separated >= LIFT_OFF_MIN_SEPARATED
                and r.imbalance < lift_off_imbalance_max(case)
                and r.episodes >= min_episodes and r.worst_gain <= EPISODE_GAIN_MAX)


def flight_passes(r: Flight) -> bool:
    return bool(r.re_contacted and r.separations == 1 and r.gain_J <= FLIGHT_GAIN_MAX * r.work_J)


#: steps and least episodes at the tiny size (the damped case: one cycle of 50 Hz, one episode)
LIFT_OFF_TINY = {"elastic upward pulse": (1450, 2), "damped large harmonic": (1000, 1)}


def run_lift_off(size: str) -> Outcome:
    tiny = size == "tiny"
    results, ok, rows = {}, True, []
    for case in lift_off_cases():
        n, episodes = LIFT_OFF_TINY[case] if tiny else (None, 2)
        r = results[case] = lift_off(case, n)
        ok &= lift_off_passes(case, r, episodes)
        rows.append([case, f"{r.separations} ({r.transitions} seen)", f"{r.most_separated}",
                     f"{r.episodes}", f"{r.separated_force_max_N:g}",
                     f"{r.contact_force_min_N:.1f}", f"{r.imbalance:.1e} "
                     f"(< {lift_off_imbalance_max(case):g})",
                     f"{r.worst_gain:+.1e} (<= {EPISODE_GAIN_MAX:g})"])
    fl = long_flight()
    ok &= flight_passes(fl)
    rows.append(["one mass, 5 tau in flight", f"{fl.separations}", "1", "1", "0", "-", "-",
                 f"{fl.gain_J:+.2e} J on {fl.work_J:.1f} J (<= {FLIGHT_GAIN_MAX:.0%})"])

    def figure(fig):
        ax_s, ax_b = fig.subplots(2, 1, sharex=True)
        for i, (case, r) in enumerate(results.items()):
            ax_s.plot(1e3 * r.t_s, r.separated, color=f"C{i}", label=case)
            ax_b.plot(1e3 * r.t_s, 1e6 * r.balance, color=f"C{i}", label=case)
        ax_s.set_ylabel("pads separated")
        ax_b.set_ylabel("(E + D - W) / max |W| (ppm)")
        ax_b.set_xlabel("t (ms)")
        ax_s.set_title("lift-off episodes and the energy balance through them")
        for ax in (ax_s, ax_b):
            ax.grid(True, alpha=0.3)
        ax_s.legend(fontsize="small")
    worst = max(r.worst_gain for r in results.values())
    return Outcome(bool(ok), f"{sum(r.separations for r in results.values())} separations in "
                             f"{sum(r.episodes for r in results.values())} episodes; forces 0 "
                             f"while separated; largest gain per episode {worst:+.1e} of the "
                             f"work; one-mass flight {fl.gain_J:+.2e} J on {fl.work_J:.1f} J",
                   Table(["run", "separations", "most pads off", "episodes",
                          "separated force (N)", "least contact force (N)", "energy imbalance",
                          "largest gain per episode"], rows), figure)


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
                and _within(abs(r.effect), SLS_EFFECT_RANGE)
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
    return bool(all(_within(q, RAMP_LAG_RANGE) for q in r.lag_ratios)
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


# -- 9. the figure of make figure-nonlinear --------------------------------------------------

#: the figure's static load, the amplitudes recomputed here (of its 1, 10, 30 kN) and its
#: frequency grid (Hz; the Makefile's --freq 10:100:10 125:1000:25)
FIGURE_STATIC_N = 50e3
FIGURE_AMPLITUDES_N = (1e3, 30e3)
FIGURE_FREQUENCIES_Hz = tuple(float(f) for f in [*range(10, 101, 10), *range(125, 1001, 25)])
FIGURE_SMALL_FUNDAMENTAL_MAX = 0.005
FIGURE_SMALL_HARMONIC_MAX = 0.01
FIGURE_HARMONIC_GROWTH_MIN = 10.0


@dataclasses.dataclass(frozen=True)
class FigureNonlinear:
    """On ``frequency_Hz``: the linearised receptance (``linear``, m/N, frequency domain) and
    per amplitude of :data:`FIGURE_AMPLITUDES_N` the nonlinear fundamental's amplitude
    (``amplitude``, m/N), 2nd and 3rd harmonic ratios (``h2``, ``h3``)."""

    frequency_Hz: np.ndarray
    linear: np.ndarray
    amplitude: dict
    h2: dict
    h3: dict

    def peak_drop_dB(self, P1) -> float:
        return float(20 * np.log10(self.linear.max() / self.amplitude[P1].max()))

    def fundamental_deviation(self, P1) -> float:
        return float(np.max(np.abs(self.amplitude[P1] / self.linear - 1)))


def figure_nonlinear(frequencies_Hz=FIGURE_FREQUENCIES_Hz) -> FigureNonlinear:
    """The points of ``make figure-nonlinear`` at ``frequencies_Hz`` (the API's
    nonlinear_receptance, as the CLI computes them) and the linearised receptance there."""
    track = Track()
    f = np.asarray(frequencies_Hz, dtype=float)
    h = track.nonlinear_receptance(f, FIGURE_STATIC_N, list(FIGURE_AMPLITUDES_N))
    lin = np.abs(track.receptance(f, FIGURE_STATIC_N).receptance_m_per_N).ravel()
    by = {P1: h.amplitude_N == P1 for P1 in FIGURE_AMPLITUDES_N}
    return FigureNonlinear(f, lin, {P: h.amplitude_m_per_N[s] for P, s in by.items()},
                           {P: h.harmonic2_ratio[s] for P, s in by.items()},
                           {P: h.harmonic3_ratio[s] for P, s in by.items()})


def run_figure_nonlinear(size: str) -> Outcome:
    r = figure_nonlinear((125.0, 225.0) if size == "tiny" else FIGURE_FREQUENCIES_Hz)
    small, large = FIGURE_AMPLITUDES_N
    small_h = max(float(r.h2[small].max()), float(r.h3[small].max()))
    growth = float(r.h2[large].max() / r.h2[small].max())
    ok = (r.fundamental_deviation(small) < FIGURE_SMALL_FUNDAMENTAL_MAX
          and small_h < FIGURE_SMALL_HARMONIC_MAX and r.peak_drop_dB(large) > 0
          and growth > FIGURE_HARMONIC_GROWTH_MIN)
    at = int(np.argmax(r.h2[large]))
    rows = [[f"{f:g}", f"{20 * np.log10(lin):.2f}"]
            + [f"{20 * np.log10(r.amplitude[P][i]):.2f}" for P in FIGURE_AMPLITUDES_N]
            + [f"{100 * r.h2[P][i]:.2f}" for P in FIGURE_AMPLITUDES_N]
            for i, (f, lin) in enumerate(zip(r.frequency_Hz, r.linear))]

    def figure(fig):
        ax = fig.add_subplot(211)
        ax.plot(r.frequency_Hz, 20 * np.log10(r.linear), "k-", label="linearised")
        for P in FIGURE_AMPLITUDES_N:
            ax.plot(r.frequency_Hz, 20 * np.log10(r.amplitude[P]), "o--",
                    label=f"nonlinear, P1 = {P / 1e3:g} kN")
        ax.set_ylabel("dB re 1 m/N")
        ax.legend(loc="best")
        ax = fig.add_subplot(212)
        for P in FIGURE_AMPLITUDES_N:
            ax.plot(r.frequency_Hz, 100 * r.h2[P], "o--", label=f"2nd harmonic, {P / 1e3:g} kN")
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel("% of the fundamental")
        ax.legend(loc="best")
    return Outcome(bool(ok), f"P1 = 30 kN: peak {r.peak_drop_dB(large):.2f} dB below the "
                             f"linearised, 2nd harmonic up to {100 * r.h2[large][at]:.1f} % "
                             f"(at {r.frequency_Hz[at]:g} Hz); P1 = 1 kN: fundamental within "
                             f"{100 * r.fundamental_deviation(small):.2f} % of the linearised, "
                             f"harmonics at most {100 * small_h:.2f} %",
                   Table(["f (Hz)", "linearised (dB)", "1 kN (dB)", "30 kN (dB)",
                          "2nd harmonic 1 kN (%)", "2nd harmonic 30 kN (%)"], rows), figure,
                   {"peak_drop_30kN_dB": r.peak_drop_dB(large),
                    "peak_30kN_Hz": float(r.frequency_Hz[int(np.argmax(r.amplitude[large]))]),
                    "harmonic2_max_30kN_pct": 100 * float(r.h2[large][at]),
                    "harmonic2_max_30kN_Hz": float(r.frequency_Hz[at]),
                    "fundamental_1kN_deviation_pct": 100 * r.fundamental_deviation(small),
                    "harmonics_1kN_max_pct": 100 * small_h})


PAGE = Page(
    id="nonlinear_pads",
    title="Nonlinear pads in the time domain",
    intro=("The nonlinear railpads of railpad_sim.solve.pad_dynamics (the static law scaled by the "
           "dynamic factor gamma about a relaxed compression z with z' = (x - z) / tau, the "
           "load-dependent damping c(F_e), no tension: lift-off and re-contact) stepped with "
           "the Bathe scheme. The references are independent of the model's code: the pad law, "
           "its free energy and dissipation restated in "
           "railpad_sim/verification/nonlinear_reference.py from the docstrings, solve_ivp, "
           "solve_static, the linearised model and the frequency-domain solve. "
           "test/test_nonlinear_pads.py asserts the same numbers at the full size."),
    cases=(
        Case("oscillator", "One pad, one mass against solve_ivp (step and harmonic)",
             "independent solution: solve_ivp (Radau at rtol 1e-10, itself checked against "
             "DOP853 at rtol 1e-12) on the independent pad law; convergence order 2",
             f"error ratio {OSC_RATIO_RANGE[0]:g} to {OSC_RATIO_RANGE[1]:g} per halving of dt, "
             f"error < {OSC_ERROR_MAX:g} at 200 steps, Richardson below "
             f"{OSC_RICHARDSON_FRACTION:g} of the finest error, reference's own error < "
             f"{OSC_REFERENCE_RTOL:g}",
             "M x'' + C x' + K x + F_pad - P_clip = f(t), tau = 4 ms (comparable to the ~10 ms "
             "period, so z moves a lot); a 0 -> 80 kN step (F_e overshoots to 136 kN, c(F_e) "
             "triples) and 50 kN +- 30 kN at 120 Hz. The integrator is second order: 3.6-4.4 "
             "allows the O(dt^3) term at 50-200 steps a period, and Richardson's "
             "(4 u_{dt/4} - u_{dt/2}) / 3 far closer to the reference than u_{dt/4} shows that "
             "the whole difference is the integrator's O(dt^2) error, no model mismatch (a wrong "
             "gamma, damping at the total force, z advanced by another rule leave an O(1) floor: "
             "ratios -> 1). Tiny: 0.02 s instead of 0.04 s at the same steps, the DOP853 "
             "solution as the reference (no cross-check).", run_oscillator),
        Case("track_order", "Second-order convergence of the nonlinear track",
             "convergence order 2 against Richardson's (4 u_{dt/8} - u_{dt/4}) / 3",
             f"error ratio {TRACK_RATIO_RANGE[0]:g} to {TRACK_RATIO_RANGE[1]:g}, error < "
             f"{TRACK_ERROR_MAX:g} at dt = 0.1 ms (40 steps a period)",
             "20 bays, 50 kN + 20 kN at 250 Hz, tau = 2 ms (F_e of 18-51 kN: well nonlinear, the "
             "damping crossing its p_c kink on the far pads), dt = 0.1 ms to 12.5 us. 3.5-4.5 "
             "admits the max norm's sampling of an oscillating error and the next order. The "
             "harmonic is faded in over 2 ms: switched on at once, its jump in dP/dt excites the "
             "mesh's unresolved modes, whose velocity the dashpots feed into the pad forces "
             "(ratios 2.5-3.2 until dt resolves them). Tiny: 5 ms instead of 10 ms.",
             run_track_order),
        Case("energy", "Energy: conserved with elastic pads, balanced with damped relaxing pads",
             "energy conservation and the dissipation of pad_dynamics' docstring, from the "
             "independent free energy psi(x, z) and dissipation rates",
             f"undamped: pulse work stored to {PULSE_WORK_RTOL:g}, drift < "
             f"{UNDAMPED_DRIFT_MAX:g} of it; damped: |W - stored - dashpots - relaxation| < "
             f"{DAMPED_IMBALANCE_MAX:g} of W, each dissipation a real share",
             "Undamped (c0 = 0, tau = inf), 20 bays at 50 kN, a sin^2 pulse of 30 kN for 5 ms, "
             "then free ringing at 10 us: Bathe's numerical loss is N (w dt)^4 / 144 over N "
             "steps (spectral radius 1 - (w dt)^4 / 288), 1e-4 over 10^4 steps at 550 Hz; the "
             "ringing energy sits just above the cut-on (measured drift ~1e-5). A force not the "
             "gradient of psi, a first-order sub-step or dt = 20 us break it. Damped (c0 = "
             "14.66 kN s/m, tau = 5 ms, dt = 20 us): trapezoidal quadratures O((w dt)^2 / 12) ~ "
             "1e-4; both dissipations carry a third or more, so leaving either out fails by far. "
             "Tiny: 1000 ringing steps instead of 10^4 and 30 ms of the damped run instead of "
             "60 ms (the drift check then bites on a wrong force gradient, not on the scheme's "
             "small loss).", run_energy),
        Case("static_step", "The 0 -> 100 kN static-load step settles to solve_static",
             "solve_static of the same model; the independent pad law at every step",
             f"{STATIC_RTOL:g} of the largest displacement and preload after 100 ms; pad "
             "forces >= 0, exactly 0 where (and only where) a pad is separated",
             "TrackSimulation with nonlinear pads at rest at 0 kN, then a 100 kN command (the "
             "load steps, the track follows), 60 bays (the static state near the load is the "
             "200 bays' to 1e-9: checked), tau = 2 ms: settling to 1e-4 takes ~9 creep times "
             "(at most gamma tau = 6.8 ms) plus the ringing's decay; 100 ms is ~15 (bound "
             "e^-15 ~ 3e-7). The same at both sizes.", run_static_step),
        Case("lift_off", "Lift-off and re-contact",
             "the independent law's force and contact flag; the energy E = KE + strain + "
             "sum psi_c (psi with the lift-off kink) against the work and the dissipation",
             f"force 0 while separated, > 0 in contact; every separation counted; |E + D - W| "
             f"< {LIFT_OFF_IMBALANCE_ELASTIC:g} (elastic), {LIFT_OFF_IMBALANCE_DAMPED:g} "
             f"(damped) of the work; gain per episode <= {EPISODE_GAIN_MAX:g}; one-mass flight "
             f"gain <= {FLIGHT_GAIN_MAX:.0%} of its work",
             "Elastic: a 120 kN upward pulse lifts up to 11 pads, twice in 14.5 ms (the system is "
             "conservative: trapezoidal work O(dt^2) ~2e-5; the contact kink costs a local error "
             "at the switching steps only). Damped: 50 kN + 120 kN at 50 Hz, the middle pads off "
             "once a cycle; z is held while separated, so the relaxation's rate jumps at each "
             "switch (3.4e-4 at 20 us): 1e-3. A gain at re-contact (an impulse, a z or x reset, "
             "energy from the clip) shows as E + D > W. The one-mass flight (~5 tau off the pad) "
             "found the gain of 2369 J on 64 J when z relaxed while separated. Tiny: the damped "
             "run for one cycle (1 episode) instead of two.", run_lift_off),
        Case("small_amplitude", "Small-amplitude limit and the default relaxation's effect",
             "the linearised model in the time domain (the same static state and step); the "
             "frequency-domain receptance with the SLS pads (incremental_stiffness)",
             f"relaxation off: nonlinear = linearised to {SMALL_AMPLITUDE_RTOL:g}; default "
             f"tau: within {SLS_MATCH:g} of the frequency domain's effect; on the paper's "
             f"receptances < {PAPER_AMPLITUDE_MAX:.1%} and {PAPER_PHASE_DEG_MAX:g} deg",
             "50 kN + 1 N at 200 Hz, 40 bays, 2000 steps of 25 us: at 1 N the law's curvature "
             "and the Newton tolerance leave ~5e-6; a gamma off or damping at another preload "
             "move it by percents. With the default tau = 20 s the effect is ~5e-5 at 200 Hz; "
             "the start-up and dispersion are common and cancel in the ratio, leaving ~1e-6. On "
             "the paper's model (200 bays, 0-100 kN) the effect is (gamma - 1) / (gamma w tau) "
             "of the pad stiffness, ~6e-4 at 10 Hz, partly carried by the rail; tau / 100 must "
             "break it. Tiny: 20 frequencies instead of 60.", run_small_amplitude),
        Case("slow_ramp", "The slow-ramp static limit",
             "solve_static of the present load; the creep lag (gamma - 1) tau of an SLS pad",
             f"lag {RAMP_LAG_RANGE[0]:g} to {RAMP_LAG_RANGE[1]:g} of (gamma - 1) tau during the "
             f"ramp; {STATIC_RTOL:g} of solve_static 40 tau after it",
             "0 -> 100 kN over 100 ms = 100 tau (tau = 1 ms), 40 bays, dt = 0.2 ms: "
             "quasi-static. The rail in parallel shortens the lag, the dashpots lengthen it, the "
             "pads' stiffening shortens it (measured 0.98 to 0.58); pads that do not relax give "
             "6-21, pads relaxing at once 0.13-0.25, tau / 2 0.35-0.61. 40 tau after the ramp "
             "(~13 creep times) the error is ~3e-7. The same at both sizes.", run_slow_ramp),
        Case("newton_tolerance", "The Newton criterion's relative part",
             "the same runs with the absolute criterion alone (integration.relative_tolerance "
             "0, residual 1e-6 N)",
             f"{NEWTON_EFFECT_MAX:g} of the dynamic amplitude (history) and of the steady "
             "fundamental",
             "100 kN + 10 or 30 kN at 100 and 250 Hz on the default track (200 bays, tau = 20 s)"
             ", 40 steps a period for 20 periods from the static state, on the compiled stepper. "
             "The relative part stops a sub-step at a residual of 1e-3 of the largest change of "
             "a pad's force over the step, about 2 pi / 40 of its amplitude: each step's "
             "displacement error is then below ~1.6e-4 of the amplitude, and the consistent "
             "tangent makes it smaller; 1e-4 bounds it against the scheme's own error at 40 steps"
             " a period (~3e-3, track_order). Tiny: two of the four runs, 5 periods.",
             run_newton_tolerance),
        Case("figure_nonlinear", "The figure of make figure-nonlinear",
             "the linearised receptance (frequency domain) at the figure's frequencies; the "
             "nonlinear points are the CLI's (--method time --pad-model nonlinear)",
             f"P1 = 1 kN: fundamental within {FIGURE_SMALL_FUNDAMENTAL_MAX:.1%} of the "
             f"linearised, harmonics below {FIGURE_SMALL_HARMONIC_MAX:.0%}; P1 = 30 kN: the peak"
             f" lower and the 2nd harmonic more than {FIGURE_HARMONIC_GROWTH_MIN:g} times the "
             "1 kN one",
             "P0 = 50 kN, the figure's grid (10-1000 Hz, 46 frequencies) at 1 and 30 kN. At 1 "
             "kN the pads hardly leave their tangent: the "
             "fundamental is the linearised receptance up to the time domain's own error at 40 "
             "steps a period (0.34 % on Figure 5), and the harmonics are of order P1 times the "
             "law's curvature (0.4 %). The 2nd harmonic grows about as P1 (30 times from 1 to 30 "
             "kN in the weakly nonlinear limit); a factor above 10 fails on a law without its "
             "cubic term or a harmonic fit that leaks the fundamental. The numbers of the figure"
             " (docs/models.md) are this case's metrics. Tiny: 125 and 225 Hz.",
             run_figure_nonlinear),
    ))
