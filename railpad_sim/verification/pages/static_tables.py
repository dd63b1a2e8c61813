"""Page: the static state, the pad preloads and stiffnesses against the paper's Tables 1-2."""
from __future__ import annotations

import functools

import numpy as np

from ...api import Track
from ..case import Case, Outcome, Page, Table
from ..drawing import percent

LOADS_kN = (0, 25, 50, 75, 100)
#: rows of the paper's tables: pads 0, 0.6, ..., 3.0 m from the load
PAD_X_m = (0.0, 0.6, 1.2, 1.8, 2.4, 3.0)
#: paper Table 1, preloads (kN); rows PAD_X_m, columns LOADS_kN
TABLE1_PRELOAD_kN = np.array([
    [20.36, 28.47, 37.26, 48.24, 62.57],
    [20.36, 26.26, 32.09, 37.41, 41.75],
    [20.36, 23.08, 25.56, 27.50, 28.73],
    [20.36, 21.04, 21.62, 22.03, 22.24],
    [20.36, 20.18, 20.00, 19.83, 19.69],
    [20.36, 20.02, 19.70, 19.45, 19.28]])
#: paper Table 2, preloaded (tangent) stiffnesses (MN/m)
TABLE2_STIFFNESS_MN_per_m = np.array([
    [20.00, 21.74, 28.60, 53.56, 102.16],
    [20.00, 20.96, 23.60, 28.80, 36.53],
    [20.00, 20.21, 20.75, 21.37, 21.85],
    [20.00, 20.01, 20.05, 20.08, 20.10],
    [20.00, 20.00, 20.00, 20.01, 20.01],
    [20.00, 20.00, 20.00, 20.00, 20.00]])
PRELOAD_RTOL = 0.01
PRELOAD_WHY = ("The paper prints the pad-law coefficients to three figures (a7 = 3.28 is known to "
               "+-0.15 %) and the preloads to four. Preloads follow the load path, i.e. the "
               "beam's equilibrium, and depend weakly on the coefficients: 1 % covers the "
               "rounding.")
STIFFNESS_RTOL = 0.03
STIFFNESS_WHY = ("k_t near the load is dominated by 7 a7 u^6: a 0.3 % difference in compression "
                 "(from the three-figure coefficients) moves it by about 2 %, hence 3 %.")
#: relative out-of-balance of the pad reactions against the wheel load, and of the symmetry
EQUILIBRIUM_RTOL = 1e-8
EQUILIBRIUM_WHY = ("The Newton solve stops when every dof's out-of-balance force is below 1e-6 N "
                   "(static_solver.residual_tolerance_N); summed over the about 400 "
                   "displacement dofs that is at most 4e-4 N, 4e-9 of 100 kN.")


@functools.cache
def states():
    """Static states of the paper's track (the defaults, 200 bays) under LOADS_kN."""
    track = Track()
    return {p: track.static(p * 1e3) for p in LOADS_kN}


def model_table(quantity: str, scale: float) -> np.ndarray:
    """The model's values at the paper's rows (PAD_X_m) and columns (LOADS_kN), scaled."""
    out = np.empty((len(PAD_X_m), len(LOADS_kN)))
    for col, p in enumerate(LOADS_kN):
        st = states()[p]
        mid = st.middle_pad
        out[:, col] = getattr(st, quantity)[mid:mid + len(PAD_X_m)] / scale
    return out


def _table_case(paper: np.ndarray, quantity: str, scale: float, unit: str, rtol: float,
                label: str):
    got = model_table(quantity, scale)
    dev = got / paper - 1
    worst = np.unravel_index(np.argmax(np.abs(dev)), dev.shape)
    rows = [[f"{x:.1f}"] + [f"{paper[r, c]:.2f} / {got[r, c]:.2f} ({percent(dev[r, c])})"
                            for c in range(len(LOADS_kN))] for r, x in enumerate(PAD_X_m)]
    table = Table(["pad from load (m)"] + [f"{p} kN: paper / model ({unit})" for p in LOADS_kN],
                  rows)

    def figure(fig):
        ax = fig.subplots()
        for c, p in enumerate(LOADS_kN):
            st = states()[p]
            sel = slice(st.middle_pad, st.middle_pad + 8)
            line, = ax.plot(st.pad_x_m[sel], getattr(st, quantity)[sel] / scale,
                            label=f"model, {p} kN")
            ax.plot(PAD_X_m, paper[:, c], "o", color=line.get_color(), fillstyle="none")
        ax.set_xlabel("pad position from the load (m)")
        ax.set_ylabel(f"{label} ({unit})")
        ax.set_title("lines: model, circles: paper")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")

    measured = (f"largest deviation {percent(dev[worst])} (pad {PAD_X_m[worst[0]]:g} m, "
                f"{LOADS_kN[worst[1]]} kN), allowed {rtol:.0%}")
    return Outcome(bool(np.all(np.abs(dev) <= rtol)), measured, table, figure,
                   {"max_abs_deviation_pct": float(100 * np.abs(dev).max())})


def run_table1(size: str) -> Outcome:
    return _table_case(TABLE1_PRELOAD_kN, "preload_N", 1e3, "kN", PRELOAD_RTOL,
                       "pad preload")


def run_table2(size: str) -> Outcome:
    return _table_case(TABLE2_STIFFNESS_MN_per_m, "stiffness_N_per_m", 1e6, "MN/m",
                       STIFFNESS_RTOL, "pad tangent stiffness")


def equilibrium_errors(st, clip_preload_N: float = 20.36e3) -> tuple[float, float]:
    """(|sum of pad reactions - load| / load, largest relative asymmetry of the preloads) of a
    static result; a pad's reaction is its total force minus the clip preload."""
    reactions = float(np.sum(st.preload_N - clip_preload_N))
    mid = st.middle_pad
    left, right = st.preload_N[:mid][::-1], st.preload_N[mid + 1:]
    asym = float(np.max(np.abs(left - right) / right))
    return abs(reactions - st.static_load_N) / max(st.static_load_N, 1.0), asym


def run_equilibrium(size: str) -> Outcome:
    rows, worst = [], 0.0
    for p in LOADS_kN:
        st = states()[p]
        balance, asym = equilibrium_errors(st)
        worst = max(worst, balance, asym)
        rows.append([f"{p}", f"{np.sum(st.preload_N - 20.36e3) / 1e3:.6f}",
                     f"{balance:.1e}", f"{asym:.1e}", f"{st.iterations}"])
    table = Table(["static load (kN)", "sum of pad reactions (kN)", "equilibrium error (rel.)",
                   "asymmetry (rel.)", "Newton iterations"], rows)
    return Outcome(worst <= EQUILIBRIUM_RTOL,
                   f"largest relative error {worst:.1e}, allowed {EQUILIBRIUM_RTOL:g}", table,
                   metrics={"max_relative_error": worst})


PAGE = Page(
    id="static",
    title="Static state: preloads and stiffnesses of the pads (paper Tables 1 and 2)",
    intro=("Newton-Raphson with the consistent tangent on the nonlinear pad law p(u) = a1 u + "
           "a3 u^3 + a5 u^5 + a7 u^7 (kN, mm), the wheel load over the middle pad of the "
           "default 200-bay track (60E1 rail, pads every 0.6 m, two elements per bay)."),
    cases=(
        Case("table1", "Pad preloads against Table 1",
             "Koroma, Hussein & Owen, Table 1: preloads (kN) of the six pads from the load, "
             "static loads 0 to 100 kN", f"{PRELOAD_RTOL:.0%} relative, every entry",
             PRELOAD_WHY, run_table1),
        Case("table2", "Pad stiffnesses against Table 2",
             "Koroma, Hussein & Owen, Table 2: preloaded stiffnesses (MN/m) of the same pads",
             f"{STIFFNESS_RTOL:.0%} relative, every entry", STIFFNESS_WHY, run_table2),
        Case("equilibrium", "Vertical equilibrium and symmetry",
             "closed form: the pad reactions (total force minus clip preload) sum to the "
             "wheel load; the preloads are symmetric about the load",
             f"{EQUILIBRIUM_RTOL:g} relative", EQUILIBRIUM_WHY, run_equilibrium),
    ))
