"""Nonlinear pads, cases 3-4: energy (undamped drift, damped balance) and the 0 -> 100 kN step
in TrackSimulation."""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from railpad_sim.model.banded import matvec
from railpad_sim.model.pad import PadLaw
from railpad_sim.model.pad_dynamics import PadDynamics
from railpad_sim.model.track import Geometry
from railpad_sim.solve.bathe import BatheStepper
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.system import DynamicSystem
from railpad_sim.solve.track_config import TrackConfig
from railpad_sim.sweep.simulation import LoadCommand, TrackSimulation
from railpad_sim.verification.nonlinear.common import (
    BAYS_RTOL,
    DAMPED_IMBALANCE_MAX,
    DASHPOT_SHARE_MIN,
    LAW_ATOL_N,
    PULSE_WORK_RTOL,
    RELAXATION_SHARE_MIN,
    RINGING_MIN,
    STATIC_RTOL,
    UNDAMPED_DRIFT_MAX,
    Z_HELD_RTOL,
    law_excess,
    nonlinear_stepper,
    paper_law,
    pulse,
    track,
)

from .. import nonlinear_reference as ref
from ..case import Outcome, Table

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
    law = paper_law()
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
    law = paper_law()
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
        excess = max(excess, law_excess(law, pads, Fs))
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


