"""Passes over a track that is not uniform: the computations of the dynamic cases of the page
``track_features`` (:mod:`railpad_sim.verification.pages.track_features`) and of
``test/test_feature_passes.py``.

- :func:`hanging_energy`: a Hertz wheel rolls over a hanging sleeper on an undamped track
  (elastic pads, no ballast damping) on the specification (:class:`BatheStepper`), the energy
  of every part summed at every step against the work the rolling contact feeds in;
- :func:`transition_pass`: a wheel at constant speed over a ballast stiffness transition, the
  low-passed rail deflection and contact force under it against the quasi-static ones
  (:func:`solve_static` with the wheel standing at positions along the transition);
- :func:`hanging_trend`: the neighbours' peak ballast force over a pass with a 1 mm gap under
  one sleeper against the uniform track, at several speeds.
"""
from __future__ import annotations

import dataclasses
import functools

import numpy as np

from railpad_sim.model.banded import matvec
from railpad_sim.model.components import Support
from railpad_sim.model.feature_list import parse_features
from railpad_sim.model.hanging import BallastGaps, ballast_forces_N
from railpad_sim.model.pad import PadLaw
from railpad_sim.model.pad_dynamics import NonlinearPads, PadDynamics
from railpad_sim.model.track import Geometry
from railpad_sim.solve import vehicle_pass
from railpad_sim.solve.bathe import BatheStepper
from railpad_sim.solve.moving import RailPoints, SpeedProfile, WheelSet
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.track_config import TrackConfig
from railpad_sim.solve.wheels import HertzWheels

from . import nonlinear_reference as ref

PAD_M = 0.6                       # the default pad spacing (m)
LOAD_N, WHEEL_KG = 100e3, 600.0   # the wheel of every case here

# -- energy over a pass across a hanging sleeper --------------------------------------------
ENERGY_BAYS, ENERGY_GAP_M, ENERGY_AT_M = 30, 1e-3, 9.0
ENERGY_SPEED_M_S, ENERGY_DT_S = 40.0, 2.5e-5
ENERGY_FROM_M, ENERGY_TO_M = 7.2, 10.8


@dataclasses.dataclass(frozen=True)
class EnergyPass:
    imbalance_J: float          # largest |E(t) - E(0) - W_in(t)|
    work_J: float               # largest |W_in(t)|
    closures: tuple             # per closure: (step, gain (J), allowed gain (J))
    openings: int
    pad_separations: int
    wheel_losses: int
    peak_gap_force_N: float
    t_s: np.ndarray
    imbalance: np.ndarray       # E - E0 - W_in (J) at every step
    gap_force_N: np.ndarray


def energy_config(gap_m: float = ENERGY_GAP_M) -> TrackConfig:
    """A ballasted track without any damping: pads elastic (c0 = 0, relaxation off: tau =
    1e12 s), ballast dashpots 0, simply supported ends (no absorbing dashpots); one sleeper
    hanging ``gap_m`` over its ballast."""
    return TrackConfig(
        geometry=Geometry(bays=ENERGY_BAYS),
        support=Support(type="ballasted", ballast_damping_N_s_per_m=0.0),
        pad=PadLaw(damping_c0_N_s_per_m=0.0),
        pad_dynamics=PadDynamics(dynamic_model="nonlinear", relaxation_time_s=1e12),
        features=parse_features([{"kind": "hanging_sleeper", "positions_m": [ENERGY_AT_M],
                                  "gap_m": gap_m}]))


@functools.cache
def hanging_energy(gap_m: float = ENERGY_GAP_M, speed_m_s: float = ENERGY_SPEED_M_S,
                   dt_s: float = ENERGY_DT_S) -> EnergyPass:
    """The pass of :func:`energy_config`'s track on :class:`BatheStepper`, a 600 kg, 100 kN
    Hertz wheel on a smooth rail from ENERGY_FROM_M to ENERGY_TO_M. Energy (J):

        E = 1/2 v'Mv + 1/2 u'K_B u + sum_pads psi(x, z) + sum_gaps 1/2 k_b max(x - g, 0)^2
            + 1/2 m y'^2 + 2/5 C_H delta^2.5 - P y,

    psi the pad's free energy (:mod:`railpad_sim.verification.nonlinear_reference`, z held:
    tau = 1e12 s), the gap's potential that of its force ``k_b max(x - g, 0)`` (c_b = 0), the
    wheel's its mass, its Hertz spring and its load. The rolling contact feeds in
    ``W_in = int -F v w'(x_w) dt`` (trapezoidal); nothing dissipates but the scheme."""
    cfg = energy_config(gap_m)
    spec = vehicle_pass.PassSpec(WheelSet((0.0,), (LOAD_N,), ENERGY_FROM_M,
                                          SpeedProfile.constant(speed_m_s)),
                                 end_m=ENERGY_TO_M, dt_s=dt_s, wheel_mass_kg=WHEEL_KG)
    wp = vehicle_pass.WheelPass(cfg, spec)
    s = wp.stepper.system
    st = BatheStepper(s, dt_s, lambda t: np.zeros(s.n_dofs), u0=wp.stepper.u,
                      **cfg.stepping.kwargs())
    assert float(np.abs(s.damping_band).max()) == 0.0
    pads = [f for f in st.system.internal_forces if isinstance(f, NonlinearPads)][0]
    gaps = [f for f in st.system.internal_forces if isinstance(f, BallastGaps)][0]
    M, K, law, points = s.mass_band, s.stiffness_band, cfg.pad, wp.points
    wheels = wp.W
    assert isinstance(wheels, HertzWheels)
    W: HertzWheels = wheels

    def local(F):
        return st.u[F.top] - np.where(F.bottom >= 0, st.u[np.maximum(F.bottom, 0)], 0.0)

    def energy():
        d = np.maximum(W.delta_m, 0.0)
        xs = local(gaps)
        return float(0.5 * st.v @ matvec(M, st.v) + 0.5 * st.u @ matvec(K, st.u)
                     + np.sum(ref.psi(law, local(pads), pads.z))
                     + 0.5 * np.sum(gaps.k * np.maximum(xs - gaps.g, 0.0) ** 2)
                     + np.sum(0.5 * W.mass_kg * W.yd ** 2 + 0.4 * W.C * d * d * np.sqrt(d)
                              - W.P * W.y))

    def power():
        x = W.wheels.positions(st.t_s)
        return -float(np.sum(W.contact_force_N * speed_m_s * points.slope(st.u, x)))

    E0, p_prev, w_in, w_max = energy(), power(), 0.0, 0.0
    imb, t, fg, closures, openings = [0.0], [0.0], [float(gaps.f[0])], [], 0
    for i in range(wp.n_steps):
        was = gaps.contact.copy()
        st.step()
        p = power()
        w_in += 0.5 * (p + p_prev) * dt_s
        p_prev = p
        w_max = max(w_max, abs(w_in))
        imb.append(energy() - E0 - w_in)
        t.append(st.t_s)
        fg.append(float(gaps.f[0]))
        if gaps.contact[0] and not was[0]:
            # the gain over the closing step, against one step's penetration energy
            vs = float(st.v[gaps.top[0]])
            closures.append((i + 1, imb[-1] - imb[-2],
                             0.5 * float(gaps.k[0]) * (vs * dt_s) ** 2))
        elif was[0] and not gaps.contact[0]:
            openings += 1
    d = np.array(imb)
    return EnergyPass(float(np.max(np.abs(d))), w_max, tuple(closures), openings, pads.separations,
                      int(W.losses_of_contact.sum()), float(max(fg)), np.array(t), d,
                      np.array(fg))


# -- a wheel over a transition at constant speed ----------------------------------------------
TRANSITION_BAYS = 60
TRANSITION_START_M, TRANSITION_LENGTH_M, TRANSITION_FACTOR = 14.4, 6.0, 4.0
TRANSITION = {"kind": "transition", "layer": "ballast", "start_m": TRANSITION_START_M,
              "length_m": TRANSITION_LENGTH_M, "stiffness_factor": TRANSITION_FACTOR}
TRANSITION_SPEED_M_S, TRANSITION_DT_S = 20.0, 2.5e-5
TRANSITION_FROM_M, TRANSITION_TO_M = 6.6, 29.4
#: output spacing (m) and the moving average's window (bays: a whole number, so that the
#: sleeper-passing variation, periodic in the pad spacing, averages out exactly)
TRANSITION_DX_M, TRANSITION_WINDOW_BAYS = 0.06, 3


def transition_config() -> TrackConfig:
    """A ballasted track whose ballast stiffens 4x over 6 m (a bridge's approach); the pads
    nonlinear with gamma = 1 (no rate stiffening: the static law at every rate, so that the
    quasi-static reference is :func:`solve_static`'s), their damping and the ballast's as
    configured."""
    return TrackConfig(geometry=Geometry(bays=TRANSITION_BAYS),
                       support=Support(type="ballasted"),
                       pad=PadLaw(dynamic_factor_gamma=1.0),
                       pad_dynamics=PadDynamics(dynamic_model="nonlinear"),
                       features=parse_features([TRANSITION]))


@dataclasses.dataclass(frozen=True)
class TransitionPass:
    x_m: np.ndarray             # the moving average's centres (m)
    rail_m: np.ndarray          # low-passed rail deflection under the wheel (m): the pass
    static_m: np.ndarray        # the same of the quasi-static deflection P alpha(x)
    force_N: np.ndarray         # low-passed contact force: the pass
    static_force_N: np.ndarray  # the same of P - m v^2 d2(P alpha)/dx2
    change_m: float             # the quasi-static deflection's change across the transition
    pass_change_m: float        # the pass's
    max_deviation: float        # max |rail - static| / |change|
    max_force_deviation_N: float


def moving_average(a: np.ndarray, n: int) -> np.ndarray:
    return np.convolve(a, np.ones(n) / n, mode="valid")


@functools.cache
def transition_pass(speed_m_s: float = TRANSITION_SPEED_M_S) -> TransitionPass:
    """A 600 kg, 100 kN Hertz wheel at ``speed_m_s`` over :func:`transition_config`'s track
    (smooth rail, the compiled backend), against ``solve_static`` with the wheel's load standing
    at every output position (spread with the Hertz shapes, as the pass starts)."""
    cfg = transition_config()
    every = int(round(TRANSITION_DX_M / (speed_m_s * TRANSITION_DT_S)))
    spec = vehicle_pass.PassSpec(WheelSet((0.0,), (LOAD_N,), TRANSITION_FROM_M,
                                          SpeedProfile.constant(speed_m_s)),
                                 end_m=TRANSITION_TO_M, dt_s=TRANSITION_DT_S,
                                 wheel_mass_kg=WHEEL_KG, output_every=every)
    res = vehicle_pass.run(cfg, spec)
    x, w, F = (a[:, 0] for a in (res.wheel_x_m, res.rail_displacement_m, res.contact_force_N))
    model = cfg.model()
    pts = RailPoints(model)
    wq = np.empty_like(x)
    for i, xi in enumerate(x):
        at = np.array([xi])
        s = solve_static(model, LOAD_N, cfg.newton,
                         load_vector=pts.load_vector(at, np.array([LOAD_N])))
        wq[i] = pts.displacement(s.u_m, at)[0]
    # the wheel follows y = w_qs(x(t)) + const: its inertia takes m v^2 w_qs''(x) of the load
    fq = LOAD_N - WHEEL_KG * speed_m_s ** 2 * np.gradient(np.gradient(wq, x), x)
    n = TRANSITION_WINDOW_BAYS * int(round(PAD_M / TRANSITION_DX_M))
    xm, rail, stat, force, sforce = (moving_average(a, n) for a in (x, w, wq, F, fq))
    lo = xm < TRANSITION_START_M - TRANSITION_WINDOW_BAYS * PAD_M
    hi = xm > TRANSITION_START_M + TRANSITION_LENGTH_M + TRANSITION_WINDOW_BAYS * PAD_M
    change = float(stat[hi].mean() - stat[lo].mean())
    return TransitionPass(xm, rail, stat, force, sforce, change,
                          float(rail[hi].mean() - rail[lo].mean()),
                          float(np.max(np.abs(rail - stat)) / abs(change)),
                          float(np.max(np.abs(force - sforce))))


# -- a hanging sleeper's neighbours (Lundqvist and Dahlberg, 2005) ---------------------------
TREND_BAYS, TREND_AT_M, TREND_GAP_M = 40, 12.0, 1e-3
TREND_SPEEDS_M_S = {"tiny": (10.0, 40.0), "full": (10.0, 20.0, 30.0, 40.0, 50.0)}


@functools.cache
def neighbour_peaks_N(gap_m: float | None, speed_m_s: float) -> tuple[float, float]:
    """Peak ballast force (N) under the two sleepers beside TREND_AT_M over a pass of a 600 kg,
    100 kN Hertz wheel from 4.2 m before to 3 m after it, the track's defaults (ballasted,
    nonlinear pads), with (``gap_m``) or without (None) the hanging sleeper there."""
    f = [] if gap_m is None else [{"kind": "hanging_sleeper", "positions_m": [TREND_AT_M],
                                   "gap_m": gap_m}]
    cfg = TrackConfig(geometry=Geometry(bays=TREND_BAYS), support=Support(type="ballasted"),
                      pad_dynamics=PadDynamics(dynamic_model="nonlinear"),
                      features=parse_features(f))
    spec = vehicle_pass.PassSpec(WheelSet((0.0,), (LOAD_N,), TREND_AT_M - 4.2,
                                          SpeedProfile.constant(speed_m_s)),
                                 end_m=TREND_AT_M + 3.0, wheel_mass_kg=WHEEL_KG)
    wp = vehicle_pass.WheelPass(cfg, spec)
    m = wp.model
    i = int(round(TREND_AT_M / m.geometry.pad_spacing_m))
    U, V, _, _ = wp.stepper.advance_recording(wp.n_steps, m.sleeper_dofs[[i - 1, i + 1]])
    sup = m.layout.supports
    kb = np.array([sup[j].ballast_stiffness_N_per_m for j in (i - 1, i + 1)])
    cb = np.array([sup[j].ballast_damping_N_s_per_m for j in (i - 1, i + 1)])
    peak = (kb * U + cb * V).max(axis=0)
    return float(peak[0]), float(peak[1])


def hanging_trend(size: str) -> list[dict]:
    """Per speed: the neighbours' peak ballast forces (N) on the uniform and the hanging track,
    and the ratio of the larger of the two (hanging / uniform)."""
    rows = []
    for v in TREND_SPEEDS_M_S[size]:
        u, h = neighbour_peaks_N(None, v), neighbour_peaks_N(TREND_GAP_M, v)
        rows.append({"speed_m_s": v, "uniform_N": max(u), "hanging_N": max(h),
                     "ratio": max(h) / max(u), "ratios": (h[0] / u[0], h[1] / u[1])})
    return rows


@functools.cache
def static_neighbour_ratio() -> float:
    """The same ratio with the pads' static law: the larger neighbour's peak static ballast
    force over the wheel standing every 5 cm from 1.8 m before to 1.8 m after the hanging
    sleeper (``solve_static``), hanging over uniform."""
    peaks = []
    for f in ([], [{"kind": "hanging_sleeper", "positions_m": [TREND_AT_M],
                    "gap_m": TREND_GAP_M}]):
        cfg = TrackConfig(geometry=Geometry(bays=TREND_BAYS),
                          support=Support(type="ballasted"), features=parse_features(f))
        m = cfg.model()
        pts = RailPoints(m)
        i = int(round(TREND_AT_M / m.geometry.pad_spacing_m))
        best = 0.0
        for x in np.arange(TREND_AT_M - 1.8, TREND_AT_M + 1.8 + 1e-9, 0.05):
            s = solve_static(m, LOAD_N, cfg.newton, load_vector=pts.load_vector(
                np.array([x]), np.array([LOAD_N])))
            best = max(best, float(np.max(ballast_forces_N(m, s.u_m)[[i - 1, i + 1]])))
        peaks.append(best)
    return peaks[1] / peaks[0]
