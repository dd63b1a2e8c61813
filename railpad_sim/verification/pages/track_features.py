"""Page: a track that is not uniform (features), static states against independent solutions."""
from __future__ import annotations

import functools

import numpy as np

from railpad_sim.model.components import Support
from railpad_sim.model.feature_list import parse_features
from railpad_sim.model.hanging import ballast_forces_N
from railpad_sim.model.pad import PadLaw
from railpad_sim.model.track import Geometry, TrackModel
from railpad_sim.solve.static import solve_static

from .. import features_dynamics as fd
from ..case import Case, Outcome, Page, Table

#: the transition: pad stiffness x STIFFENING from START_M over LENGTH_M (slab, linear pads)
START_M, LENGTH_M, STIFFENING = 24.0, 6.0, 4.0
BAYS = 100
LOAD_N = 80e3
#: load positions (m from the left end): before, on and after the transition
LOADS_AT_M = (12.0, 24.0, 27.0, 30.0, 42.0)
DENSE_RTOL = 1e-9
DENSE_WHY = ("Both solve the same discrete model (Hermite elements, one spring per pad) "
             "assembled independently: the track's banded Newton solve against a dense "
             "numpy solve of a matrix assembled here element by element. They differ by "
             "rounding: a condition number of about 1e7 (12 EI / L^3 over the softest pad) "
             "times 1e-16, plus the Newton stop (1e-6 N out of balance on 80 kN): 1e-9.")
FAR_RTOL = 1e-5
FAR_WHY = ("12 m from the transition the rail's static deflection line has decayed by "
           "exp(-beta x) with beta = (k / 4 EI d)^(1/4) = 1.07 /m on the softer side: "
           "e^(-12.8) = 3e-6 of the load point's, so the transition's influence on the load "
           "point is below 1e-5 of it.")


def _law(a1_kN_per_mm: float = 20.0):
    return PadLaw(a1_kN_per_mm=a1_kN_per_mm, a3_kN_per_mm3=0.0, a5_kN_per_mm5=0.0,
                  a7_kN_per_mm7=0.0)


def _model(load_at_m: float, features: bool = True, a1: float = 20.0):
    mid = BAYS * 0.6 / 2
    f = [{"kind": "transition", "layer": "pad", "start_m": START_M, "length_m": LENGTH_M,
          "stiffness_factor": STIFFENING}] if features else []
    return TrackModel(geometry=Geometry(bays=BAYS, load_offset_m=load_at_m - mid),
                      pad=_law(a1), features=parse_features(f))


def dense_static(model, load_N: float, ballast_N_per_m=None
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Rail displacement (m) at every node of a track with linear pads (each its own a1),
    assembled densely here: Hermite elements, a spring under every pad, on a ballasted track
    a sleeper under it on a ballast spring (``ballast_N_per_m`` per pad: default the model's
    own; 0 removes one), the end rail displacements (and end sleepers) fixed, the load at the
    load node. Returns (rail w per node, sleeper w per pad: zeros on the slab)."""
    g = model.geometry
    L, q = g.element_length_m, g.elements_per_bay
    EI = model.rail.bending_stiffness_N_m2
    ke = EI / L ** 3 * np.array([[12, 6 * L, -12, 6 * L], [6 * L, 4 * L * L, -6 * L, 2 * L * L],
                                 [-12, -6 * L, 12, -6 * L], [6 * L, 2 * L * L, -6 * L, 4 * L * L]])
    nn, npad = model.n_nodes, model.n_pads
    ns = npad if model.ballasted else 0
    n = 2 * nn + ns
    K = np.zeros((n, n))
    for e in range(nn - 1):
        K[2 * e:2 * e + 4, 2 * e:2 * e + 4] += ke
    kpad = np.broadcast_to(np.asarray(model.pad_laws.a1_kN_per_mm) * 1e6, (npad,))
    fixed = [0, 2 * (nn - 1)]
    if ns:
        kb = np.array([s.ballast_stiffness_N_per_m for s in model.layout.supports]) \
            if ballast_N_per_m is None else np.asarray(ballast_N_per_m, dtype=float)
        for i in range(npad):
            r, sl = 2 * q * i, 2 * nn + i
            K[np.ix_([r, sl], [r, sl])] += kpad[i] * np.array([[1, -1], [-1, 1]])
            K[sl, sl] += kb[i]
        fixed += [2 * nn, 2 * nn + npad - 1]
    else:
        for i, k in enumerate(kpad):
            K[2 * q * i, 2 * q * i] += k
    f = np.zeros(n)
    f[2 * model.load_node] = load_N
    keep = np.setdiff1d(np.arange(n), fixed)
    u = np.zeros(n)
    u[keep] = np.linalg.solve(K[np.ix_(keep, keep)], f[keep])
    return u[0:2 * nn:2], (u[2 * nn:] if ns else np.zeros(npad))


@functools.cache
def _dense_rows():
    rows = []
    for x in LOADS_AT_M:
        m = _model(x)
        w = m.node_displacements_m(solve_static(m, LOAD_N).u_m)
        ref = dense_static(m, LOAD_N)[0]
        rows.append((x, float(np.max(np.abs(w - ref)) / np.max(np.abs(ref))),
                     float(w[m.load_node]), float(ref[m.load_node])))
    return rows


def run_dense(size: str) -> Outcome:
    rows = _dense_rows()
    worst = max(r[1] for r in rows)
    table = Table(["load at (m)", "load point: track / dense (mm)", "largest difference (rel.)"],
                  [[f"{x:g}", f"{w * 1e3:.6f} / {ref * 1e3:.6f}", f"{e:.1e}"]
                   for x, e, w, ref in rows])

    def figure(fig):
        m = _model(LOADS_AT_M[2])
        ax = fig.subplots()
        ax.plot(m.node_x_m, m.node_displacements_m(solve_static(m, LOAD_N).u_m) * 1e3,
                label="track (features)")
        ax.plot(m.node_x_m, dense_static(m, LOAD_N)[0] * 1e3, "--", label="dense, assembled here")
        ax.axvspan(START_M, START_M + LENGTH_M, alpha=0.15, label="transition")
        ax.set_xlabel("x from the left end (m)")
        ax.set_ylabel("rail displacement (mm)")
        ax.invert_yaxis()
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
    return Outcome(worst <= DENSE_RTOL, f"largest relative difference {worst:.1e} over "
                   f"{len(rows)} load positions, allowed {DENSE_RTOL:g}", table, figure,
                   {"max_relative_difference": worst})


def run_far(size: str) -> Outcome:
    rows, worst = [], 0.0
    for x, a1 in ((LOADS_AT_M[0], 20.0), (LOADS_AT_M[-1], 20.0 * STIFFENING)):
        m, u = _model(x), _model(x, features=False, a1=a1)
        w = float(m.node_displacements_m(solve_static(m, LOAD_N).u_m)[m.load_node])
        wu = float(u.node_displacements_m(solve_static(u, LOAD_N).u_m)[u.load_node])
        worst = max(worst, abs(w / wu - 1))
        rows.append([f"{x:g}", f"{a1:g}", f"{w * 1e3:.6f}", f"{wu * 1e3:.6f}",
                     f"{w / wu - 1:.1e}"])
    table = Table(["load at (m)", "uniform track's a1 (kN/mm)", "transition track (mm)",
                   "uniform track (mm)", "difference (rel.)"], rows)
    return Outcome(worst <= FAR_RTOL, f"largest relative difference {worst:.1e}, allowed "
                   f"{FAR_RTOL:g}", table, metrics={"max_relative_difference": worst})


#: the transition from a table: stiffening then softening (slab, linear pads)
TABLE = {"kind": "transition", "layer": "pad", "table_positions_m": [20.0, 24.0, 30.0, 36.0],
         "table_stiffness_factors": [1.0, 3.0, 4.0, 0.5]}
TABLE_LOADS_AT_M = (18.0, 24.0, 30.0, 33.0, 42.0)


def table_model(load_at_m: float):
    mid = BAYS * 0.6 / 2
    return TrackModel(geometry=Geometry(bays=BAYS, load_offset_m=load_at_m - mid),
                      pad=_law(), features=parse_features([TABLE]))


def run_table(size: str) -> Outcome:
    rows = []
    for x in TABLE_LOADS_AT_M:
        m = table_model(x)
        w = m.node_displacements_m(solve_static(m, LOAD_N).u_m)
        ref = dense_static(m, LOAD_N)[0]
        rows.append((x, float(np.max(np.abs(w - ref)) / np.max(np.abs(ref)))))
    worst = max(e for _, e in rows)
    table = Table(["load at (m)", "largest difference (rel.)"],
                  [[f"{x:g}", f"{e:.1e}"] for x, e in rows])
    return Outcome(worst <= DENSE_RTOL, f"largest relative difference {worst:.1e} over "
                   f"{len(rows)} load positions, allowed {DENSE_RTOL:g}", table,
                   metrics={"max_relative_difference": worst})


#: the hanging sleeper: under the load, ballasted track of GAP_BAYS bays, linear pads
GAP_M, GAP_BAYS = 0.3e-3, 40
GAP_RTOL = 1e-6
GAP_WHY = ("While the gap is open the track is linear (linear pads, the hanging sleeper's "
           "ballast absent), so the sleeper's deflection is P w1, w1 the open track's "
           "flexibility there, and the gap closes at P_c = g / w1 (the hand calculation, w1 "
           "from the dense assembly of the open track). The model must carry nothing on the "
           "gap at P_c (1 - 1e-6) and something at P_c (1 + 1e-6); between, the support force "
           "is continuous: at most the load's increase beyond P_c.")


def _gap_model(gap_m: float = GAP_M):
    return TrackModel(geometry=Geometry(bays=GAP_BAYS), support=Support(type="ballasted"),
                      pad=_law(), features=parse_features([{
                          "kind": "hanging_sleeper", "positions_m": [GAP_BAYS * 0.3],
                          "gap_m": gap_m}]))


def closure_load_N() -> float:
    """P_c (N): the load at which the open track's sleeper deflection reaches the gap."""
    m = _gap_model()
    kb = np.full(m.n_pads, m.support.ballast_stiffness_N_per_m)
    kb[m.middle_pad] = 0.0
    _, us = dense_static(m, 1.0, kb)
    return GAP_M / float(us[m.middle_pad])


def run_gap(size: str) -> Outcome:
    m, pc = _gap_model(), closure_load_N()
    rows, ok = [], True
    for f in (0.5, 1 - GAP_RTOL, 1 + GAP_RTOL, 1.5):
        st = solve_static(m, pc * f)
        fb = float(ballast_forces_N(m, st.u_m)[m.middle_pad])
        want_open = f < 1
        ok &= (fb == 0.0) if want_open else (0.0 < fb <= pc * (f - 1))
        rows.append([f"{f:.6f}", f"{pc * f / 1e3:.4f}", f"{fb:.4g}",
                     "open" if fb == 0 else "closed"])
    table = Table(["P / P_c", "load (kN)", "ballast force under the sleeper (N)", "gap"], rows)
    return Outcome(bool(ok), f"the {GAP_M * 1e3:g} mm gap closes between P_c (1 -+ "
                   f"{GAP_RTOL:g}), P_c = {pc / 1e3:.3f} kN by the hand calculation", table,
                   metrics={"closure_load_kN": pc / 1e3})


#: the energy balance over a pass across a hanging sleeper
ENERGY_RTOL = 1e-4
ENERGY_WHY = (f"A 600 kg, 100 kN Hertz wheel rolls {fd.ENERGY_TO_M - fd.ENERGY_FROM_M:g} m at "
              f"{fd.ENERGY_SPEED_M_S:g} m/s (dt {fd.ENERGY_DT_S * 1e6:g} us, BatheStepper) on a "
              "smooth rail over a ballasted track with nothing that dissipates (pads elastic: "
              "c0 = 0, relaxation off; ballast dashpots 0; simply supported ends) across a "
              f"sleeper hanging {fd.ENERGY_GAP_M * 1e3:g} mm over its ballast, from the static "
              "equilibrium. E = 1/2 v'Mv + 1/2 u'K_B u + the pads' free energy psi + the gap's "
              "1/2 k_b max(x - g, 0)^2 + the wheel's 1/2 m y'^2 + 2/5 C_H delta^2.5 - P y "
              "changes only by the work the rolling contact feeds in, W_in = int -F v w'(x_w) "
              "dt; E - E0 - W_in is the scheme's numerical dissipation (~(w dt)^4) and W_in's "
              "trapezoidal quadrature (~dt^2): 1e-4 of the work bounds both (measured ~1e-6) "
              "and fails on a gap force that is not the gradient of its potential (a closure "
              "at k_b x instead of k_b (x - g) puts k_b g times one step's travel into the "
              "track, ~1e-3 of W). At each closure the gain over the closing step, E - W_in "
              "after minus before, may not exceed one step's penetration energy 1/2 k_b (x' "
              "dt)^2 (x' the sleeper's speed then): the first-order error of a contact that "
              "switches inside a step; an injection (an impulse, a force jump) is larger.")


def run_energy(size: str) -> Outcome:
    r = fd.hanging_energy()
    rel = r.imbalance_J / r.work_J
    gains_ok = all(g <= bound for _, g, bound in r.closures)
    ok = (rel <= ENERGY_RTOL and len(r.closures) >= 1 and gains_ok and r.work_J > 1.0
          and r.pad_separations == 0 and r.wheel_losses == 0)
    table = Table(["closure at step", "gain over the step (J)", "allowed (J)"],
                  [[str(i), f"{g:.2e}", f"{b:.2e}"] for i, g, b in r.closures])

    def figure(fig):
        ax = fig.subplots()
        ax.plot(r.t_s * 1e3, r.imbalance / r.work_J, label="(E - E0 - W_in) / W")
        for i, _, _ in r.closures:
            ax.axvline(r.t_s[i] * 1e3, color="k", alpha=0.3, lw=0.8)
        ax.set_xlabel("time (ms); vertical lines: the gap closes")
        ax.set_ylabel("energy imbalance / work fed in")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
    return Outcome(bool(ok), f"largest |E - E0 - W_in| {r.imbalance_J:.2e} J against "
                   f"{r.work_J:.1f} J fed in ({rel:.1e}; allowed {ENERGY_RTOL:g}); "
                   f"{len(r.closures)} closure(s) (peak gap force {r.peak_gap_force_N / 1e3:.1f} "
                   f"kN), largest gain over a closing step "
                   f"{max(g for _, g, _ in r.closures):.1e} J", table, figure,
                   {"relative_imbalance": rel, "closures": float(len(r.closures)),
                    "worst_closure_gain_J": max(g for _, g, _ in r.closures)})


#: the transition passed at constant speed
TRANSITION_RTOL = 0.01
TRANSITION_FORCE_RTOL = 1e-4
TRANSITION_WHY = (
    f"A 600 kg, 100 kN Hertz wheel at {fd.TRANSITION_SPEED_M_S:g} m/s over the ballast "
    f"stiffening {fd.TRANSITION_FACTOR:g}x over {fd.TRANSITION_LENGTH_M:g} m "
    "(pads nonlinear with gamma = 1, so that their law does not stiffen with rate and the "
    "quasi-static deflection is solve_static's). Low-passed by a moving average over "
    f"{fd.TRANSITION_WINDOW_BAYS} sleeper spacings (a whole number: the sleeper-passing "
    "variation averages out), the rail deflection under the wheel must follow P alpha(x), the "
    "static deflection with the wheel's load standing at x (filtered alike), within 1 % of its "
    "change across the transition. What separates them is the lag of the dashpots: ballast "
    "and pads resist with c v w'(x), i.e. the profile is read c v / k behind (c_b v / k_b = 16 "
    "mm for the ballast, c0 v / k_pad ~ 5 mm for the pads at this speed), an error of w' "
    "times ~2 cm, ~0.4 % of the change here; the track's inertia m v^2 w'' is ~1e-5 of the "
    "load. 1 % holds that with margin and fails on a transition the dynamic track does not "
    "see (a layer or position mixed up) or on a pass that is not quasi-static. The contact "
    "force itself changes only by the wheel's inertia following that profile, "
    "P - m v^2 w_qs''(x) (~10 N, 1e-4 of P, at this speed): the low-passed force must equal it "
    "within 1e-4 of P, above the contact's own ringing that the filter leaves (a few N).")


def run_transition(size: str) -> Outcome:
    r = fd.transition_pass()
    fdev = r.max_force_deviation_N / fd.LOAD_N
    ok = r.max_deviation <= TRANSITION_RTOL and fdev <= TRANSITION_FORCE_RTOL

    def figure(fig):
        ax, bx = fig.subplots(2, 1, sharex=True)
        ax.plot(r.x_m, r.rail_m * 1e3, label="pass, low-passed")
        ax.plot(r.x_m, r.static_m * 1e3, "--", label="P alpha(x) (solve_static), low-passed")
        ax.set_ylabel("rail deflection (mm)")
        bx.plot(r.x_m, r.force_N - fd.LOAD_N, label="pass, low-passed")
        bx.plot(r.x_m, r.static_force_N - fd.LOAD_N, "--", label="P - m v^2 w_qs''")
        bx.set_ylabel("contact force - P (N)")
        bx.set_xlabel("wheel position from the left end (m)")
        for a in (ax, bx):
            a.axvspan(fd.TRANSITION_START_M, fd.TRANSITION_START_M + fd.TRANSITION_LENGTH_M,
                      alpha=0.15)
            a.grid(True, alpha=0.3)
            a.legend(fontsize="small")
    return Outcome(bool(ok), f"deflection change {r.pass_change_m * 1e3:.4f} mm (quasi-static "
                   f"{r.change_m * 1e3:.4f} mm), largest deviation {r.max_deviation * 100:.2f} % "
                   f"of the change (allowed {TRANSITION_RTOL * 100:g} %); low-passed contact force "
                   f"within {r.max_force_deviation_N:.1f} N of P - m v^2 w_qs'' (allowed "
                   f"{TRANSITION_FORCE_RTOL * fd.LOAD_N:g} N)", figure=figure,
                   metrics={"max_deviation_pct": 100 * r.max_deviation,
                            "max_force_deviation_N": r.max_force_deviation_N})


#: Lundqvist and Dahlberg (2005): tens of percent on the neighbours
TREND_RANGE = (1.1, 2.0)
TREND_WHY = (
    "Lundqvist and Dahlberg (2005, Proc IMechE F 219, 'Load impact on railway track due to "
    "unsupported sleepers'): in their abstract (TRID record 01003989) a single sleeper hanging "
    "over a 1 mm gap raises the ballast contact force of the sleeper beside it by 70 % (and its "
    "displacement by 40 %), and higher speeds give higher sleeper-ballast forces. Their track "
    "and vehicle parameters (rail, pads, sleeper mass and spacing, ballast, wheel load and "
    "mass, speeds) could not be confirmed from the sources available here, so this case uses "
    "this model's defaults: the 60E1 rail (EI 6.4 MN m^2, 60.2 kg/m, Euler-Bernoulli), 0.6 m "
    "spacing, the paper's nonlinear pads, 140 kg "
    "per rail seat on 100 MN/m and 80 kN s/m of ballast, one 600 kg, 100 kN Hertz wheel; only "
    "the 1 mm gap is the study's. So the check is the order of the effect: the larger "
    "neighbour's peak ballast force over the pass, hanging over uniform track, within "
    f"{TREND_RANGE[0]:g}-{TREND_RANGE[1]:g} ('tens of percent') at every speed. The trend with "
    "speed is reported, not required: on this model it is flat (see the table). The effect "
    "here is the load's redistribution: with the pads' static law (solve_static, the wheel "
    "standing along the sleepers) the ratio is somewhat lower, over a pass the pads answer "
    "with their dynamic stiffness (gamma) from the lowest speed on, and the wheel's and the "
    "track's inertia add only a few percent to the contact force up to 50 m/s.")


def run_trend(size: str) -> Outcome:
    rows = fd.hanging_trend(size)
    ratios = [r["ratio"] for r in rows]
    static = fd.static_neighbour_ratio()
    ok = all(TREND_RANGE[0] <= x <= TREND_RANGE[1] for x in ratios)
    monotone = all(b > a for a, b in zip(ratios, ratios[1:]))
    trend = "increasing" if monotone else "not increasing"
    table = Table(["speed (m/s)", "uniform (kN)", "hanging, 1 mm gap (kN)",
                   "ratio (left, right neighbour)"],
                  [[f"{r['speed_m_s']:g}", f"{r['uniform_N'] / 1e3:.2f}",
                    f"{r['hanging_N'] / 1e3:.2f}",
                    f"{r['ratio']:.3f} ({r['ratios'][0]:.3f}, {r['ratios'][1]:.3f})"]
                   for r in rows])
    return Outcome(bool(ok), f"the neighbours' peak ballast force rises by "
                   f"{100 * (min(ratios) - 1):.0f}-{100 * (max(ratios) - 1):.0f} % (the study: "
                   f"70 % on its track); with speed {trend}"
                   f" ({ratios[0]:.3f} at {rows[0]['speed_m_s']:g} m/s, {ratios[-1]:.3f} at "
                   f"{rows[-1]['speed_m_s']:g} m/s; {static:.3f} with the pads' static law)",
                   table,
                   metrics={"min_ratio": min(ratios), "max_ratio": max(ratios),
                            "static_ratio": static,
                            "speed_trend_pct": 100 * (ratios[-1] / ratios[0] - 1)})


PAGE = Page(
    id="track_features",
    title="A track that is not uniform: stiffness transitions, a hanging sleeper",
    intro=("Features (railpad_sim.model.features) change the properties of pads, sleepers and rail "
           "elements at given positions; the assembly loops over the components with their "
           f"per-position data. Here the pads' stiffness rises linearly by {STIFFENING:g}x "
           f"from {START_M:g} m over {LENGTH_M:g} m (slab track, {BAYS} bays, pads made "
           f"linear: a1 only), under a static {LOAD_N / 1e3:g} kN load before, on and after "
           "the transition; and a sleeper hanging over a gap in its ballast (a unilateral "
           "contact), under the load, and passes over both: the energy balance across the "
           "gap, a transition at constant speed, the hanging sleeper's neighbours."),
    cases=(
        Case("dense", "Static deflection on a transition against a dense assembly",
             "the same discrete track assembled and solved densely in this page (numpy)",
             f"{DENSE_RTOL:g} of the largest displacement", DENSE_WHY, run_dense),
        Case("far_field", "Far from the transition each side is a uniform track",
             "uniform tracks of the softer and the stiffer pads, solved separately",
             f"{FAR_RTOL:g} relative at the load point", FAR_WHY, run_far),
        Case("table", "Static deflection on a transition from a table against a dense "
             "assembly", "the same discrete track (the pads' a1 interpolated from the table "
             f"{TABLE['table_positions_m']} m, factors {TABLE['table_stiffness_factors']}) "
             "assembled and solved densely in this page", f"{DENSE_RTOL:g} of the largest "
             "displacement", DENSE_WHY, run_table),
        Case("gap_closure", "A hanging sleeper's gap closes at the hand-calculated load",
             "P_c = gap / w1, w1 the flexibility of the track without that sleeper's "
             "ballast (dense assembly in this page)", f"closure within P_c (1 -+ "
             f"{GAP_RTOL:g})", GAP_WHY, run_gap),
        Case("hanging_energy", "Energy balance over a pass across a hanging sleeper",
             "the energy of every part (track, pads, gap, wheel) against the work the rolling "
             "contact feeds in", f"{ENERGY_RTOL:g} of the work; no gain at a closure beyond "
             "one step's penetration energy", ENERGY_WHY, run_energy),
        Case("transition_pass", "A wheel over a transition at constant speed is "
             "quasi-static", "solve_static with the load standing along the transition "
             "(P alpha(x)), low-passed alike", f"{TRANSITION_RTOL * 100:g} % of the deflection's "
             f"change; the contact force {TRANSITION_FORCE_RTOL:g} of P", TRANSITION_WHY,
             run_transition),
        Case("hanging_trend", "A hanging sleeper loads its neighbours by tens of percent",
             "Lundqvist and Dahlberg (2005): +70 % beside a 1 mm gap on their track, rising "
             "with speed", f"ratio {TREND_RANGE[0]:g}-{TREND_RANGE[1]:g} at every speed",
             TREND_WHY, run_trend),
    ),
)
