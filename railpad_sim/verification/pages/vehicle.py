"""Page: a vehicle on the track: static wheel loads, rigid-track modes, a sprung mass crossing
a simply supported beam, a quasi-static pass.

The functions compute and return the measured numbers; the cases judge them and
``test/test_vehicle.py`` asserts the same numbers against the same tolerances. The passes run
on the stepper ``make_stepper`` picks (the compiled kernel, which ``test/test_vehicle.py``
checks equal to the specification), the energy balance on ``BatheStepper`` itself, on small
tracks: seconds, the same at both sizes.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.integrate import solve_ivp

from railpad_sim.io.vehicle_file import library, load_vehicle
from railpad_sim.model.banded import matvec
from railpad_sim.model.pad_dynamics import PadDynamics
from railpad_sim.model.track import Geometry
from railpad_sim.model.vehicle import GRAVITY_M_S2, Vehicle, VehicleModel, assemble
from railpad_sim.solve.bathe import BatheStepper
from railpad_sim.solve.linear import linearise
from railpad_sim.solve.moving import RailPoints, SpeedProfile
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.track_config import TrackConfig
from railpad_sim.solve.vehicle_pass import PassSpec, WheelPass, vehicle_wheel_set
from railpad_sim.solve.vehicle_wheels import VehicleWheels
from railpad_sim.solve.wheels import DEFAULT_HERTZ_CONSTANT

from ..case import Case, Outcome, Page, Table

STATIC_RTOL = 1e-12
STATIC_WHY = ("The vehicle is statically determinate (two bogies on the body, two wheelsets on "
              "each bogie): the code solves K_bb q_b = f_b with the wheelsets held and takes "
              "the reactions; the hand calculation is P = (M_body / 4 + M_bogie / 2 + M_ws) g "
              "of the one-rail masses, and the loads must sum to the weight on the rail. Both "
              "are exact: 1e-12 leaves the dense solve's rounding (condition ~1e4) and fails on "
              "any lost mass, lever or halving.")
MODES_RTOL = 1e-6
MODES_WHY = ("The symmetric vehicle's rigid-track eigenproblem splits by hand into body bounce "
             "with the bogies bouncing in phase (2 x 2: diag(m_c, 2 m_t), [[2k_s, -2k_s], "
             "[-2k_s, 2k_s + 4k_p]]), body pitch with the bogies bouncing in antiphase (2 x 2: "
             "diag(I_c, 2 m_t), [[2k_s l_c^2, -2k_s l_c], [-2k_s l_c, 2k_s + 4k_p]]) and the "
             "bogies' pitch (w^2 = 2 k_p l_t^2 / I_t, twice), solved in closed form (the "
             "quadratic's roots). The code assembles the full 6 x 6 and solves it with "
             "LAPACK: 1e-6 is far above both roundings and fails on any wrong lever, factor 2 "
             "or sign.")
BEAM_RTOL = 0.01
BEAM_WHY = ("A 1000 kg mass on a 700 kN/m spring over a 100 kg wheel on Hertz contact crosses "
            "the bare rail on its two end supports (12 m, EI 6.4 MN m^2, 60.21 kg/m: a simply "
            "supported beam, first mode 3.6 Hz) at 20 m/s from static equilibrium. Reference: "
            "the beam's first 20 modal coordinates (sin(n pi x / L)), the wheel and the mass, "
            "integrated with scipy's solve_ivp (DOP853, rtol 1e-8), independently of the code. "
            "Model: 40 Hermite elements, Bathe at 100 us (the contact mode, ~420 Hz, at 24 "
            "steps a period). Measured: 40 modes instead of 20 move the reference's peaks by "
            "0.003 % (deflection) and 0.13 % (acceleration, which sees the wheel's "
            "high-frequency motion through the spring); the model at 50 us instead of 100 us "
            "by 0.0002 % and 0.4 %. 1 % on the peak mid-span deflection and on the mass's peak "
            "acceleration sits above these and fails on a wrong condensation, a lost gravity "
            "or inertia term, or a wrong start (a start out of equilibrium swings the mass by "
            "its full static acceleration, 9.8 m/s^2).")
QUASI_RTOL = 0.01
QUASI_WHY = ("The Manchester vehicle rolls 0.6 m at 1 m/s on nonlinear pads relaxing fast (tau "
             "= 1 ms: the static law holds) from the coupled static equilibrium: inertia and "
             "damping forces are ~1e-4 of the loads, so every contact force must equal its "
             "static wheel load and the pad forces solve_static's with the four loads at the "
             "final positions. 1 % is the acceptance criterion; a vehicle that is not in "
             "equilibrium at the start swings at its 1 Hz modes by several % of the load.")
ENERGY_RTOL = 1e-4
ENERGY_WHY = ("The Manchester vehicle with its dampers removed rolls 1.4 m (50 ms at 27.78 m/s, "
              "dt 25 us) on a smooth rail over linearised pads without damping (elastic), from "
              "the coupled static equilibrium. Nothing dissipates, so E = track (1/2 v'Mv + "
              "1/2 u'Ku + f0'u) + vehicle (1/2 q'^T M q' + 1/2 q^T K q - f_g^T q) + contacts "
              "(2/5 C_H delta^2.5) changes only by the work the rolling contacts feed in, "
              "W_in = int sum F_j v (r'(x_j) - w'(x_j)) dt. E(t) - E(0) - W_in(t) is then the "
              "scheme's numerical dissipation of the resolved motion (~(w dt)^4) plus W_in's "
              "trapezoidal quadrature (~dt^2): 1e-4 of the work fed in bounds both with margin "
              "(measured 5e-7) and fails on a contact force that is not the gradient of its "
              "energy or a vehicle force left out of the condensation.")

#: the sprung-mass case (SI)
SPRUNG_MASS_KG, WHEEL_MASS_KG, SPRING_N_PER_M = 1000.0, 100.0, 7.0e5
BEAM_BAYS, BEAM_SPEED_M_S, BEAM_DT_S, BEAM_MODES = 20, 20.0, 1e-4, 20


def library_vehicles() -> list[Vehicle]:
    return [load_vehicle(n) for n in library()]


# -- static wheel loads -----------------------------------------------------------------------

def hand_wheel_load_N(v: Vehicle) -> float:
    r = v.one_rail()
    return (r.body_mass_kg / 4 + r.bogie_mass_kg / 2 + r.wheelset_mass_kg) * GRAVITY_M_S2


def static_loads() -> list[tuple[str, np.ndarray, float, float]]:
    """(name, the code's loads (N), the hand calculation (N), the weight on the rail (N)) of
    every library vehicle and of a train of all of them."""
    vs = library_vehicles()
    out = []
    for v in vs:
        out.append((v.name, assemble(v).static_wheel_loads_N(), hand_wheel_load_N(v),
                    v.weight_on_rail_N))
    train = assemble(vs)
    out.append((" + ".join(v.name for v in vs), train.static_wheel_loads_N(),
                math.nan, sum(v.weight_on_rail_N for v in vs)))
    return out


def static_errors() -> tuple[float, float]:
    """(largest |P / P_hand - 1|, largest |sum P / weight - 1|) over :func:`static_loads`."""
    hand, total = 0.0, 0.0
    vs = library_vehicles()
    rows = static_loads()
    for (_, P, h, W) in rows:
        total = max(total, abs(P.sum() / W - 1))
        if math.isfinite(h):
            hand = max(hand, float(np.max(np.abs(P / h - 1))))
    # the train: each vehicle's four loads its own hand value
    P = rows[-1][1]
    want = np.repeat([hand_wheel_load_N(v) for v in vs], 4)
    hand = max(hand, float(np.max(np.abs(P / want - 1))))
    return hand, total


def run_static(size: str) -> Outcome:
    hand, total = static_errors()
    rows = static_loads()
    ok = hand <= STATIC_RTOL and total <= STATIC_RTOL
    return Outcome(ok, f"largest deviation from the hand calculation {hand:.1e}, of the sum "
                       f"from the weight on the rail {total:.1e} (allowed {STATIC_RTOL:g})",
                   Table(["vehicle", "wheel loads (kN)", "hand (kN)", "weight on rail (kN)"],
                         [[n, " ".join(f"{p / 1e3:.4f}" for p in P),
                           "" if not math.isfinite(h) else f"{h / 1e3:.4f}", f"{W / 1e3:.4f}"]
                          for n, P, h, W in rows]),
                   metrics={"max_hand_deviation": hand, "max_sum_deviation": total})


# -- rigid-track modes ------------------------------------------------------------------------

def _pair(m1, m2, k11, k12, k22) -> list[float]:
    """The two w^2 of ``[[k11, k12], [k12, k22]] - w^2 diag(m1, m2)``: the quadratic's roots."""
    a, b, c = m1 * m2, -(k11 * m2 + k22 * m1), k11 * k22 - k12 * k12
    disc = math.sqrt(b * b - 4 * a * c)
    return [(-b - disc) / (2 * a), (-b + disc) / (2 * a)]


def closed_form_frequencies_Hz(v: Vehicle) -> np.ndarray:
    """The six rigid-track frequencies (Hz, ascending) by the hand split (MODES_WHY)."""
    r = v.one_rail()
    ks, kp = r.secondary_stiffness_N_per_m, r.primary_stiffness_N_per_m
    lc, lt = r.bogie_centre_spacing_m / 2, r.bogie_wheelbase_m / 2
    w2 = _pair(r.body_mass_kg, 2 * r.bogie_mass_kg, 2 * ks, -2 * ks, 2 * ks + 4 * kp)
    w2 += _pair(r.body_pitch_inertia_kg_m2, 2 * r.bogie_mass_kg, 2 * ks * lc * lc,
                -2 * ks * lc, 2 * ks + 4 * kp)
    w2 += [2 * kp * lt * lt / r.bogie_pitch_inertia_kg_m2] * 2
    return np.sort(np.sqrt(w2)) / (2 * math.pi)


def mode_errors() -> list[tuple[str, np.ndarray, np.ndarray, float]]:
    """(name, code's Hz, closed form's Hz, largest relative deviation) per library vehicle."""
    out = []
    for v in library_vehicles():
        f, _ = assemble(v).rigid_track_modes()
        ref = closed_form_frequencies_Hz(v)
        out.append((v.name, f, ref, float(np.max(np.abs(f / ref - 1)))))
    return out


def run_modes(size: str) -> Outcome:
    rows = mode_errors()
    worst = max(r[3] for r in rows)
    return Outcome(worst <= MODES_RTOL, f"largest deviation {worst:.1e} (allowed "
                                        f"{MODES_RTOL:g}) over {len(rows)} vehicles",
                   Table(["vehicle", "code (Hz)", "closed form (Hz)"],
                         [[n, " ".join(f"{x:.5f}" for x in f), " ".join(f"{x:.5f}" for x in g)]
                          for n, f, g, _ in rows]),
                   metrics={"max_relative_deviation": worst,
                            **{f"{n}_body_bounce_Hz": float(f[0]) for n, f, _, _ in rows}})


# -- a sprung mass crossing a simply supported beam -------------------------------------------

def sprung_mass() -> VehicleModel:
    """A mass on a spring over one wheel: dofs (mass z, wheel z), gravity on both."""
    k = SPRING_N_PER_M
    return VehicleModel(np.diag([SPRUNG_MASS_KG, WHEEL_MASS_KG]), np.zeros((2, 2)),
                        np.array([[k, -k], [-k, k]]),
                        GRAVITY_M_S2 * np.array([SPRUNG_MASS_KG, WHEEL_MASS_KG]),
                        np.array([[0.0, 1.0]]), np.zeros(1), ("mass z", "wheel z"),
                        ("sprung mass",))


@dataclasses.dataclass(frozen=True)
class Crossing:
    """Peak mid-span deflection (m) and peak |acceleration| of the sprung mass (m/s^2), the
    model's and the reference's, and the histories ``(t, mid, acc)`` of both."""

    peak_mid_m: float
    ref_peak_mid_m: float
    peak_acc_m_s2: float
    ref_peak_acc_m_s2: float
    model: tuple
    reference: tuple

    @property
    def errors(self) -> tuple[float, float]:
        return (abs(self.peak_mid_m / self.ref_peak_mid_m - 1),
                abs(self.peak_acc_m_s2 / self.ref_peak_acc_m_s2 - 1))


def beam_config() -> TrackConfig:
    return TrackConfig(geometry=Geometry(bays=BEAM_BAYS))


def crossing_model() -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float]:
    """The code's crossing: ``(t, mid-span deflection, mass acceleration, x0, x1)``."""
    cfg = beam_config()
    veh = sprung_mass()
    d = cfg.geometry.pad_spacing_m
    spec = PassSpec(vehicle_wheel_set(veh, d, SpeedProfile.constant(BEAM_SPEED_M_S)),
                    pad_model="none", vehicle=veh, margin_bays=1, dt_s=BEAM_DT_S)
    wp = WheelPass(cfg, spec)
    model = wp.model
    mid = int(model.node_displacement_dofs[np.argmin(np.abs(model.node_x_m
                                                            - model.node_x_m[-1] / 2))])
    st, W = wp.stepper, wp.W
    assert W is not None
    n = wp.n_steps
    t, w, acc = np.empty(n + 1), np.empty(n + 1), np.empty(n + 1)
    t[0], w[0], acc[0] = 0.0, st.u[mid], W.qdd[0]   # type: ignore[attr-defined]
    for i in range(1, n + 1):
        st.step()
        t[i], w[i], acc[i] = st.t_s, st.u[mid], W.qdd[0]   # type: ignore[attr-defined]
    return t, w, acc, d, wp.end_m


def crossing_reference(x0: float, x1: float, length_m: float, EI: float, m_rail: float):
    """The independent solution: ``(t, mid-span deflection, mass acceleration)`` from the
    beam's modes plus the wheel and the mass, by solve_ivp (see BEAM_WHY)."""
    L, N, v, g = length_m, BEAM_MODES, BEAM_SPEED_M_S, GRAVITY_M_S2
    n = np.arange(1, N + 1)
    kn = n * math.pi / L
    modal_mass = m_rail * L / 2
    w2 = EI * kn ** 4 / m_rail
    C, k = DEFAULT_HERTZ_CONSTANT, SPRING_N_PER_M
    ms, mw = SPRUNG_MASS_KG, WHEEL_MASS_KG

    def shapes(x):
        return np.sin(kn * x)

    P = (ms + mw) * g
    q0 = P * shapes(x0) / (modal_mass * w2)
    yw0 = q0 @ shapes(x0) + (P / C) ** (2 / 3)
    ys0 = yw0 + ms * g / k
    y0 = np.concatenate([q0, np.zeros(N), [yw0, ys0, 0.0, 0.0]])

    def rhs(t, y):       # y = (q, q', y_wheel, y_mass, y_wheel', y_mass')
        out = np.empty_like(y)
        phi = shapes(x0 + v * t)
        q = y[:N]
        d = y[2 * N] - q @ phi
        F = C * d * math.sqrt(d) if d > 0 else 0.0
        spring = k * (y[2 * N + 1] - y[2 * N])
        out[:N] = y[N:2 * N]
        out[N:2 * N] = F * phi / modal_mass - w2 * q
        out[2 * N], out[2 * N + 1] = y[2 * N + 2], y[2 * N + 3]
        out[2 * N + 2] = g - F / mw + spring / mw
        out[2 * N + 3] = g - spring / ms
        return out

    T = (x1 - x0) / v
    te = np.linspace(0.0, T, 4001)
    sol = solve_ivp(rhs, (0.0, T), y0, method="DOP853", t_eval=te, rtol=1e-8,
                    atol=np.concatenate([np.full(2 * N, 1e-11), [1e-12, 1e-12, 1e-9, 1e-9]]))
    if not sol.success:
        raise RuntimeError(sol.message)
    mid = shapes(L / 2) @ sol.y[:N]
    acc = g - k * (sol.y[2 * N + 1] - sol.y[2 * N]) / ms
    return sol.t, mid, acc


def crossing() -> Crossing:
    t, w, acc, x0, x1 = crossing_model()
    cfg = beam_config()
    L = cfg.geometry.bays * cfg.geometry.pad_spacing_m
    tr, wr, ar = crossing_reference(x0, x1, L, cfg.rail.bending_stiffness_N_m2,
                                    cfg.rail.mass_per_length_kg_per_m)
    return Crossing(float(np.max(w)), float(np.max(wr)), float(np.max(np.abs(acc))),
                    float(np.max(np.abs(ar))), (t, w, acc), (tr, wr, ar))


def run_crossing(size: str) -> Outcome:
    c = crossing()
    e_mid, e_acc = c.errors
    ok = e_mid <= BEAM_RTOL and e_acc <= BEAM_RTOL

    def figure(fig):
        ax1, ax2 = fig.subplots(2, 1, sharex=True)
        for (t, w, a), label, style in ((c.reference, "reference (modes + solve_ivp)", "-"),
                                        (c.model, "model", "--")):
            ax1.plot(t, 1e3 * w, style, label=label)
            ax2.plot(t, a, style, label=label)
        ax1.set_ylabel("mid-span deflection (mm)")
        ax2.set_ylabel("mass acceleration (m/s$^2$)")
        ax2.set_xlabel("time (s)")
        ax1.legend()
    return Outcome(ok, f"peak mid-span deflection {1e3 * c.peak_mid_m:.4f} mm against "
                       f"{1e3 * c.ref_peak_mid_m:.4f} mm ({100 * e_mid:.3f} %), the mass's peak "
                       f"acceleration {c.peak_acc_m_s2:.4f} against {c.ref_peak_acc_m_s2:.4f} "
                       f"m/s^2 ({100 * e_acc:.3f} %); allowed {100 * BEAM_RTOL:g} %",
                   figure=figure,
                   metrics={"peak_mid_error_pct": 100 * e_mid,
                            "peak_acceleration_error_pct": 100 * e_acc})


# -- a quasi-static pass ----------------------------------------------------------------------

QUASI_BAYS, QUASI_MARGIN = 44, 3


def quasi_static() -> tuple[float, float, int]:
    """The Manchester vehicle at 1 m/s (QUASI_WHY): (largest |F / P - 1| over every row and
    wheelset, largest |pad force - solve_static's| over the largest static pad force at the end,
    Newton iterations per sub-step x 1000)."""
    cfg = TrackConfig(geometry=Geometry(bays=QUASI_BAYS),
                      pad_dynamics=PadDynamics(dynamic_model="nonlinear",
                                               relaxation_time_s=1e-3))
    veh = assemble(load_vehicle("manchester_passenger"))
    start = QUASI_MARGIN * cfg.geometry.pad_spacing_m + float(veh.wheel_offsets_m[-1])
    spec = PassSpec(vehicle_wheel_set(veh, start, SpeedProfile.constant(1.0)),
                    pad_model="nonlinear", vehicle=veh, end_m=start + 0.6, dt_s=1e-3,
                    margin_bays=QUASI_MARGIN)
    wp = WheelPass(cfg, spec)
    out = wp.advance(wp.n_steps, pads=True)
    P = veh.static_wheel_loads_N()
    contact = float(np.max(np.abs(out["contact_force_N"] / P - 1)))
    model = wp.model
    st = solve_static(model, float(P.sum()), cfg.newton,
                      load_vector=RailPoints(model).load_vector(out["x_m"][-1], P))
    pads = float(np.max(np.abs(out["pad_force_N"][-1] - st.preload_N)) / np.max(st.preload_N))
    return contact, pads, int(round(1000 * wp.newton_iterations_per_substep))


def run_quasi_static(size: str) -> Outcome:
    contact, pads, it = quasi_static()
    ok = contact <= QUASI_RTOL and pads <= QUASI_RTOL
    return Outcome(ok, f"contact forces within {100 * contact:.3f} % of the static wheel loads, "
                       f"pad forces within {100 * pads:.3f} % of solve_static's (of the largest); "
                       f"{it / 1000:.3f} Newton iterations a sub-step; allowed "
                       f"{100 * QUASI_RTOL:g} %",
                   metrics={"contact_deviation_pct": 100 * contact,
                            "pad_deviation_pct": 100 * pads,
                            "newton_iterations_per_substep": it / 1000})


# -- energy balance ---------------------------------------------------------------------------

def energy_balance() -> tuple[float, float]:
    """ENERGY_WHY's pass: (largest |E(t) - E(0) - W_in(t)| (J), largest |W_in| (J))."""
    v0 = load_vehicle("manchester_passenger")
    v0 = dataclasses.replace(v0, params=dataclasses.replace(
        v0.params, primary_damping_N_s_per_m=0.0, secondary_damping_N_s_per_m=0.0))
    veh = assemble(v0)
    model = TrackConfig(geometry=Geometry(bays=QUASI_BAYS)).model()
    points = RailPoints(model)
    v = 27.78
    start = QUASI_MARGIN * model.geometry.pad_spacing_m + float(veh.wheel_offsets_m[-1])
    wheels = vehicle_wheel_set(veh, start, SpeedProfile.constant(v))
    f0 = points.load_vector(wheels.positions(0.0), wheels.loads)
    s = solve_static(model, float(wheels.loads.sum()), load_vector=f0)
    lin = linearise(model, s)
    W = VehicleWheels(veh, wheels, points, DEFAULT_HERTZ_CONSTANT, None, s.u_m)
    system = dataclasses.replace(lin.system, damping_band=np.zeros((1, model.n_dofs)),
                                 attached=W)
    dt = 2.5e-5
    st = BatheStepper(system, dt, lambda t: -f0)
    K, M = system.stiffness_band, system.mass_band

    def energy():
        d = np.maximum(W.delta_m, 0.0)
        return (0.5 * st.v @ matvec(M, st.v) + 0.5 * st.u @ matvec(K, st.u) + f0 @ st.u
                + 0.5 * W.qd @ W.M @ W.qd + 0.5 * W.q @ W.K @ W.q - W.f @ W.q
                + 0.4 * W.C * float(np.sum(d * d * np.sqrt(d))))

    def power():       # smooth rail: r' = 0
        x = wheels.positions(st.t_s)
        return -float(np.sum(W.contact_force_N * v * points.slope(st.u + s.u_m, x)))

    E0, p_prev, W_in, worst, scale = energy(), power(), 0.0, 0.0, 0.0
    for _ in range(int(round(0.05 / dt))):
        st.step()
        p = power()
        W_in += 0.5 * (p + p_prev) * dt
        p_prev = p
        worst = max(worst, abs(energy() - E0 - W_in))
        scale = max(scale, abs(W_in))
    return float(worst), float(scale)


def run_energy(size: str) -> Outcome:
    worst, scale = energy_balance()
    return Outcome(scale > 1.0 and worst <= ENERGY_RTOL * scale,
                   f"largest |E - E0 - W_in| {worst:.2e} J against {scale:.1f} J fed in "
                   f"({worst / scale:.1e}; allowed {ENERGY_RTOL:g})",
                   metrics={"imbalance_J": float(worst), "fed_in_J": float(scale),
                            "relative_imbalance": float(worst / scale)})


PAGE = Page(
    id="vehicle",
    title="A vehicle on the track: static loads, rigid-track modes, a sprung mass on a beam, "
          "a quasi-static pass, energy",
    intro=("A vertical multibody vehicle (car body bounce and pitch, bogies bounce and pitch, "
           "wheelsets on Hertz contacts, linear suspensions; `railpad-sim vehicle`, `pass "
           "--vehicle`), condensed onto its wheelsets in every sub-step "
           "(`solve/vehicle_wheels.py`). Library vehicles: " + ", ".join(library()) + "."),
    cases=(
        Case("static_loads", "Static wheel loads: hand calculation and weight",
             "P = (M_body / 4 + M_bogie / 2 + M_ws) g (one-rail masses); sum = the weight on "
             "the rail", f"{STATIC_RTOL:g} relative", STATIC_WHY, run_static),
        Case("rigid_modes", "Natural frequencies on a rigid track against the closed form",
             "the hand split into two 2 x 2 problems and the bogies' pitch, solved in closed "
             "form", f"{MODES_RTOL:g} relative", MODES_WHY, run_modes),
        Case("sprung_mass_beam", "A sprung mass crossing a simply supported beam",
             "the beam's modes plus the wheel and the mass by solve_ivp (independent of the "
             "code)", f"{100 * BEAM_RTOL:g} % on the peak mid-span deflection and the mass's "
                      "peak acceleration", BEAM_WHY, run_crossing),
        Case("quasi_static", "The Manchester vehicle at 1 m/s on nonlinear pads",
             "the static wheel loads; solve_static with them at the final positions",
             f"{100 * QUASI_RTOL:g} % of every contact force and of the largest pad force",
             QUASI_WHY, run_quasi_static),
        Case("energy", "Energy balance of an undamped vehicle on elastic pads",
             "E(t) - E(0) = W_in(t), the work of the rolling contacts (nothing dissipates)",
             f"{ENERGY_RTOL:g} of the work fed in", ENERGY_WHY, run_energy),
    ))
