"""Page: moving loads, a force at constant speed on a simply supported beam (modal series)."""
from __future__ import annotations

import math

import numpy as np

from railpad_sim.model.track import Geometry, Rail, TrackModel
from railpad_sim.solve.bathe import BatheStepper
from railpad_sim.solve.moving import MovingForces, RailPoints, SpeedProfile, WheelSet
from railpad_sim.solve.system import DynamicSystem

from ..case import Case, Outcome, Page, Table

#: the reference case: 25 m beam, EI (N m^2), m (kg/m), 1 kN at 10 m/s
BEAM = dict(L=25.0, EI=2.1e7, m=78.5, P=1e3, v=10.0)
PEAK_TOL = 0.01
PEAK_WHY = ("The series solution of a simply supported Euler-Bernoulli beam under a constant "
            "force entering at rest at constant speed (undamped) is exact; 50 Hermite elements "
            "represent the first modes to < 1e-5 and dt = 1 ms resolves the first mode (0.77 s) "
            "with Bathe's error ~ (w dt)^2 / 12 < 1e-5, so 1 % of the peak is loose against the "
            "discretisation and fails on a wrong shape function, sign, speed or time.")


def modal_series_midspan(P, v, L, EI, m, t, terms=60):
    """Mid-span deflection (m) of a simply supported beam under ``P`` (N) moving at ``v``
    (m/s) from x = 0 at t = 0, the beam at rest: ``sum_n 2P / (m L (w_n^2 - W_n^2))
    (sin W_n t - W_n / w_n sin w_n t) sin(n pi / 2)``, ``W_n = n pi v / L``."""
    out = np.zeros_like(np.asarray(t, dtype=float))
    for n in range(1, terms + 1):
        wn = (n * np.pi / L) ** 2 * math.sqrt(EI / m)
        Om = n * np.pi * v / L
        out = out + 2 * P / (m * L) / (wn ** 2 - Om ** 2) * (np.sin(Om * t) - Om / wn
                                                             * np.sin(wn * t)) \
            * math.sin(n * np.pi / 2)
    return out


def beam_pass(dt_s: float = 1e-3):
    """(t, FE mid-span deflection, modal series) for :data:`BEAM`, no pads."""
    b = BEAM
    model = TrackModel(rail=Rail(b["EI"], b["m"]),
                       geometry=Geometry(pad_spacing_m=0.5, elements_per_bay=1, bays=50))
    system = DynamicSystem(model.mass_band, np.zeros((1, model.n_dofs)),
                           model.beam_stiffness_band)
    wheels = WheelSet((0.0,), (b["P"],), 0.0, SpeedProfile.constant(b["v"]))
    st = BatheStepper(system, dt_s, MovingForces(RailPoints(model), wheels))
    n = int(round(b["L"] / b["v"] / dt_s)) - 1
    mid = model.node_displacement_dofs[model.n_nodes // 2]
    fe = st.advance(n, record_dofs=mid)
    t = dt_s * np.arange(1, n + 1)
    return t, fe, modal_series_midspan(b["P"], b["v"], b["L"], b["EI"], b["m"], t)


def run_beam(size: str) -> Outcome:
    t, fe, exact = beam_pass()
    err = fe.max() / exact.max() - 1
    static = BEAM["P"] * BEAM["L"] ** 3 / (48 * BEAM["EI"])

    def figure(fig):
        ax = fig.add_subplot(111)
        ax.plot(t * BEAM["v"], exact * 1e3, label="modal series")
        ax.plot(t * BEAM["v"], fe * 1e3, "--", label="FE, Hermite moving load, Bathe")
        ax.set_xlabel("load position (m)")
        ax.set_ylabel("mid-span deflection (mm)")
        ax.legend(loc="best")
    return Outcome(abs(err) <= PEAK_TOL,
                   f"peak mid-span deflection {fe.max() * 1e3:.4f} mm against "
                   f"{exact.max() * 1e3:.4f} mm ({err:+.2e}); "
                   f"static PL^3/48EI {static * 1e3:.4f} mm",
                   Table(["quantity", "modal series", "model"],
                         [["peak mid-span deflection (mm)", f"{exact.max() * 1e3:.5f}",
                           f"{fe.max() * 1e3:.5f}"]]), figure,
                   {"peak_relative_error": float(abs(err)), "peak_relative_error_pct":
                    float(100 * abs(err)), "peak_mm": float(fe.max() * 1e3)})


PAGE = Page(
    id="moving_loads",
    title="Moving loads: a force crossing a simply supported beam",
    intro=("The rail alone (no pads) on its two end supports is a simply supported beam; a "
           "constant force moves across it at constant speed, spread on the element under it "
           "with the Hermite shape functions, and is stepped with the Bathe scheme."),
    cases=(
        Case("beam_modal_series", "1 kN at 10 m/s on a 25 m beam (EI 2.1e7 N m^2, 78.5 kg/m)",
             "the modal series solution (Fryba, Vibration of solids and structures under moving "
             "loads, 1972, ch. 1)", f"{PEAK_TOL:.0%} of the peak mid-span deflection",
             PEAK_WHY, run_beam),
    ))
