#!/usr/bin/env python3
"""Track-model options against the EB slab model in the same run: cost per time step (the
stepper make_stepper picks) and per frequency (direct FE solve), and `railpad-sim decay` for five
static loads (100-5000 Hz bands). Prints only, no assertions. ``--tiny``: small sizes, for CI.
Run from the repository: ``python bench/bench_models.py [--tiny]``.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "bench"))

from summary import row as summary_row  # noqa: E402

from railpad_sim.model.components import Rail, Support  # noqa: E402
from railpad_sim.model.track import Geometry  # noqa: E402
from railpad_sim.solve.bathe import BatheStepper  # noqa: E402
from railpad_sim.solve.frequency import fe_receptance  # noqa: E402
from railpad_sim.solve.linear import linearise  # noqa: E402
from railpad_sim.solve.loads import HarmonicPointLoad  # noqa: E402
from railpad_sim.solve.static import solve_static  # noqa: E402
from railpad_sim.solve.stepper import make_stepper  # noqa: E402
from railpad_sim.solve.track_config import TrackConfig  # noqa: E402
from railpad_sim.solve.transfer import decay_rates  # noqa: E402


def best(fn, repeat=3):
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return min(out)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--tiny", action="store_true")
    args = ap.parse_args()
    bays, steps = (40, 200) if args.tiny else (200, 2000)
    freqs = np.arange(10.0, 1001.0, 10.0)
    cases = {
        "EB slab (baseline)": TrackConfig(geometry=Geometry(bays=bays)),
        "Timoshenko slab": TrackConfig(rail=Rail(theory="timoshenko"),
                                       geometry=Geometry(bays=bays)),
        "EB ballasted": TrackConfig(support=Support(type="ballasted"),
                                    geometry=Geometry(bays=bays)),
        "EB slab, absorbing ends": TrackConfig(geometry=Geometry(bays=bays, ends="absorbing")),
    }
    base_step = base_freq = None
    print(f"{bays} bays, q = 2; {steps} steps at dt = 2.5e-5 s (harmonic 500 Hz), "
          f"{freqs.size} frequencies")
    for name, cfg in cases.items():
        model = cfg.model()
        lin = linearise(model, solve_static(model, 50e3))
        system = lin.system_at(500.0)
        st = make_stepper(system, 2.5e-5, HarmonicPointLoad(model.n_dofs, model.load_dof, 1.0,
                                                            500.0))
        st.advance(10, record_dofs=model.load_dof)
        # the lambdas are called at once, inside this iteration (B023 does not apply)
        t_step = best(lambda: st.advance(steps, record_dofs=model.load_dof)) / steps  # noqa: B023
        t_freq = best(lambda: fe_receptance(lin.system, lin.load_dof, freqs,  # noqa: B023
                                            ends=lin.end_band), 2) / freqs.size  # noqa: B023
        base_step = base_step or t_step
        base_freq = base_freq or t_freq
        print(f"  {name:26s} {type(st).__name__:22s} {t_step * 1e6:8.1f} us/step "
              f"(x{t_step / base_step:4.2f})  {t_freq * 1e3:6.2f} ms/frequency "
              f"(x{t_freq / base_freq:4.2f})")
        if t_step is not base_step:
            summary_row(f"{name}, {bays} bays: time step ({type(st).__name__})",
                        t_step * 1e6, "us/step", "cost over the EB slab", t_step / base_step)
            summary_row(f"{name}, {bays} bays: frequency (direct solve)", t_freq * 1e3, "ms",
                        "cost over the EB slab", t_freq / base_freq)
    # m frequencies at once (a batched sweep octave; simply supported ends: one system)
    fb = np.array([100.0, 150.0, 200.0, 300.0, 400.0, 600.0, 800.0, 1000.0])
    print(f"batched: {fb.size} frequencies in one state, per step and case")
    base_b = None
    for name, cfg in (("EB slab (baseline)", cases["EB slab (baseline)"]),
                      ("EB ballasted", cases["EB ballasted"])):
        model = cfg.model()
        lin = linearise(model, solve_static(model, 50e3))
        force = HarmonicPointLoad(model.n_dofs, model.load_dof, np.ones(fb.size), fb)
        for st in (make_stepper(lin.system, 2.5e-5, force),
                   BatheStepper(lin.system, 2.5e-5, force)):
            st.advance(5, record_dofs=model.load_dof)
            n_b = steps // 4
            t_b = best(lambda st=st, n_b=n_b, dof=model.load_dof: st.advance(
                n_b, record_dofs=dof)) / n_b / fb.size
            base_b = base_b or t_b
            print(f"  {name:26s} {type(st).__name__:22s} {t_b * 1e6:8.1f} us/step/case "
                  f"(x{t_b / base_b:4.2f})")
            if t_b is not base_b:
                summary_row(f"{name}, {fb.size} frequencies batched ({type(st).__name__})",
                            t_b * 1e6, "us/step/case", "cost over the EB slab (fused kernel)",
                            t_b / base_b)
    loads = [0.0, 25e3, 50e3, 75e3, 100e3]
    t0 = time.perf_counter()
    table = decay_rates(TrackConfig(), loads, 100.0, 500.0 if args.tiny else 5000.0)
    t_decay = time.perf_counter() - t0
    print(f"decay, 5 static loads, {table.band_Hz.size} bands, q = {table.elements_per_bay}: "
          f"{t_decay:.2f} s")
    summary_row(f"railpad-sim decay, 5 static loads, {table.band_Hz.size} bands", t_decay, "s")


if __name__ == "__main__":
    main()
