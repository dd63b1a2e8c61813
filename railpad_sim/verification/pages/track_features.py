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


PAGE = Page(
    id="track_features",
    title="A track that is not uniform: stiffness transitions, a hanging sleeper",
    intro=("Features (railpad_sim.model.features) change the properties of pads, sleepers and rail "
           "elements at given positions; the assembly loops over the components with their "
           f"per-position data. Here the pads' stiffness rises linearly by {STIFFENING:g}x "
           f"from {START_M:g} m over {LENGTH_M:g} m (slab track, {BAYS} bays, pads made "
           f"linear: a1 only), under a static {LOAD_N / 1e3:g} kN load before, on and after "
           "the transition; and a sleeper hanging over a gap in its ballast (a unilateral "
           "contact), under the load."),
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
    ),
)
