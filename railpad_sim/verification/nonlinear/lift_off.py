"""Nonlinear pads, case 5: lift-off (the pad's potential with its contact kink, long flights)."""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from railpad_sim.model.banded import matvec
from railpad_sim.model.pad import PadLaw
from railpad_sim.model.pad_dynamics import NonlinearPads
from railpad_sim.solve.bathe import BatheStepper
from railpad_sim.solve.loads import PointLoad
from railpad_sim.solve.system import DynamicSystem
from railpad_sim.verification.nonlinear.common import (
    EPISODE_GAIN_MAX,
    FLIGHT_GAIN_MAX,
    LAW_ATOL_N,
    LIFT_OFF_IMBALANCE_DAMPED,
    LIFT_OFF_IMBALANCE_ELASTIC,
    LIFT_OFF_MIN_SEPARATED,
    law_excess,
    nonlinear_stepper,
    paper_law,
    pulse,
    track,
)

from .. import nonlinear_reference as ref
from ..case import Outcome, Table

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
        "damped large harmonic": (paper_law(), 5e-3, 50e3,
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
        excess = max(excess, law_excess(law, pads, F))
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


