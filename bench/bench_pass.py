#!/usr/bin/env python3
"""Vehicle-pass benchmark: the issue's speed case against the fixed-load stepping cost.

Case: one wheel (100 kN, 600 kg, Hertz contact, smooth rail) rolling at 100 km/h over nonlinear
pads, dt = 25 us, on the default 120 m track; the full case is a 60 m pass (86 400 steps). The
benchmark times a slice of it (``--distance``, default 6 m; ``--full`` for all 60 m) with the
output spacing ``railpad-sim pass`` picks for the full pass (at most 5000 rows), and extrapolates
per step, beside (a) the same track and pads under a fixed harmonic load at the middle pad (the
nonlinear-pad stepping cost without a moving wheel), (b) the prescribed moving force without wheel
mass and (c) the case on the shortest track a 60 m pass fits on (60 m plus the 10-bay margins) and
(d) the case on the same track with the features of ``config/features_example.yaml`` (a worn pad, a
dipped joint with a reduced-EI zone, a table transition: per-pad laws in the kernel, the dip in the
wheel's roughness), for issue 28's speed check (a track with features steps within 1.1x of the
uniform one), and (e) the Manchester benchmark vehicle (body, bogies, four wheelsets on their
suspensions; ``pass --vehicle manchester_passenger``). All run in this process after a warm-up
(compilation is not timed), each timed by wall clock and by this process's CPU time (the machine
is shared: the CPU figure is what an idle core would take). Prints microseconds per step and the
ratio simulated / time (> 1: faster than real time); asserts nothing. ``--repeats N`` rounds over
all cases, interleaved (default 3 with ``--full``): the best round and the median (this machine's
speed drifts by up to 2x within minutes). Run from the repository: ``python bench/bench_pass.py
[--distance M | --full] [--tiny] [--repeats N]``.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)   # the working tree's railpad_sim, not an installed copy
sys.path.insert(0, os.path.join(ROOT, "bench"))

from summary import row as summary_row  # noqa: E402

from railpad_sim.io.features_file import load_features  # noqa: E402
from railpad_sim.io.vehicle_file import load_vehicle  # noqa: E402
from railpad_sim.model.pad_dynamics import PadDynamics  # noqa: E402
from railpad_sim.model.vehicle import assemble  # noqa: E402
from railpad_sim.solve import nonlinear  # noqa: E402
from railpad_sim.solve.loads import HarmonicPointLoad  # noqa: E402
from railpad_sim.solve.moving import SpeedProfile, WheelSet  # noqa: E402
from railpad_sim.solve.static import solve_static  # noqa: E402
from railpad_sim.solve.stepper import make_stepper  # noqa: E402
from railpad_sim.solve.track_config import TrackConfig  # noqa: E402
from railpad_sim.solve.vehicle_pass import PassSpec, run, vehicle_wheel_set  # noqa: E402

DT = 25e-6
V = 100 / 3.6
PASS_M = 60.0
MARGIN_BAYS = 10


def timed(fn):
    """(result, wall s, CPU s) of ``fn()``."""
    w, c = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w, time.process_time() - c


def fixed_load(config, steps: int) -> tuple[float, float]:
    """(wall, CPU) us per step of the nonlinear track under a fixed harmonic load."""
    model = config.model()
    st0 = solve_static(model, 100e3, config.newton)
    track = nonlinear.build(model, st0, config.pad_dynamics.relaxation_time_s)
    stepper = make_stepper(track.system(), DT,
                           HarmonicPointLoad(model.n_dofs, model.load_dof, 10e3, 100.0,
                                             static_N=100e3),
                           u0=st0.u_m, **config.stepping.kwargs())
    stepper.advance(20)                                     # compiled (or loaded) here
    _, wall, cpu = timed(lambda: stepper.advance(steps))
    return wall / steps * 1e6, cpu / steps * 1e6


def a_pass(config, wheel_model: str, dist: float, every: int):
    d = config.model().geometry.pad_spacing_m
    if wheel_model == "vehicle":
        veh = assemble(load_vehicle("manchester_passenger"))
        start = MARGIN_BAYS * d + 1.0 + float(veh.wheel_offsets_m[-1])
        spec = PassSpec(vehicle_wheel_set(veh, start, SpeedProfile.constant(V)),
                        pad_model="nonlinear", vehicle=veh, dt_s=DT, end_m=start + dist,
                        output_every=every, margin_bays=MARGIN_BAYS)
        return timed(lambda: run(config, spec))
    start = MARGIN_BAYS * d + 1.0
    wheels = WheelSet((0.0,), (100e3,), start, SpeedProfile.constant(V))
    spec = PassSpec(wheels, pad_model="nonlinear", wheel_model=wheel_model, dt_s=DT,
                    end_m=start + dist, output_every=every, margin_bays=MARGIN_BAYS)
    return timed(lambda: run(config, spec))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--distance", type=float, default=6.0, help="m of the pass timed")
    ap.add_argument("--full", action="store_true", help=f"the whole {PASS_M:g} m pass")
    ap.add_argument("--tiny", action="store_true", help="0.3 m, for CI")
    ap.add_argument("--repeats", type=int, default=None,
                    help="rounds over all cases, interleaved (default 3 with --full, else 1); "
                         "each line gives the best round and the median")
    args = ap.parse_args()
    repeats = args.repeats if args.repeats is not None else 3 if args.full else 1
    if repeats < 1:
        ap.error(f"--repeats {repeats} is not allowed: >= 1")
    dist = PASS_M if args.full else 0.3 if args.tiny else args.distance
    config = TrackConfig(pad_dynamics=PadDynamics(dynamic_model="nonlinear"))
    g = config.geometry
    bays = 2 * math.ceil((PASS_M + 1.0 + 2 * MARGIN_BAYS * g.pad_spacing_m) / g.pad_spacing_m
                         / 2 + 1e-9)
    short = dataclasses.replace(config, geometry=dataclasses.replace(g, bays=bays))
    featured = dataclasses.replace(config, features=load_features(
        os.path.join(ROOT, "config", "features_example.yaml")))
    full_steps = int(round(PASS_M / V / DT))
    every = max(1, full_steps // 5000)          # railpad-sim pass's output spacing
    steps = int(round(dist / V / DT))
    print(f"dt {DT * 1e6:g} us, {V:.2f} m/s; full case: {PASS_M:g} m = {full_steps} steps "
          f"({PASS_M / V:.3f} s simulated), a row every {every} steps; timing {dist:g} m = "
          f"{steps} steps; wall and CPU time (this process)")
    for cfg in (config, short, featured):
        a_pass(cfg, "hertz", 0.02, 1)                       # warm-up: compile or load
        a_pass(cfg, "force", 0.02, 1)
    cases = (("moving prescribed force, nonlinear pads", config, "force"),
             ("wheel mass + Hertz, nonlinear pads (CASE)", config, "hertz"),
             (f"the case on {bays * g.pad_spacing_m:g} m (shortest for {PASS_M:g} m)", short,
              "hertz"),
             ("the case with config/features_example.yaml", featured, "hertz"),
             ("Manchester vehicle, 4 wheelsets on its suspensions", config, "vehicle"))
    fixed: list[tuple[float, float]] = []
    runs: dict[str, list[tuple[float, float]]] = {label: [] for label, _, _ in cases}
    for _ in range(repeats):    # round-robin: the machine's drift falls on every case alike
        fixed.append(fixed_load(config, steps))
        for label, cfg, wheel_model in cases:
            res, wall, cpu = a_pass(cfg, wheel_model, dist, every)
            runs[label].append((wall / res.n_steps * 1e6, cpu / res.n_steps * 1e6))
    if repeats > 1:
        print(f"  best of {repeats} interleaved rounds (median in brackets)")

    def best(values: list[tuple[float, float]]) -> tuple[float, float, float]:
        w = [v[0] for v in values]
        return min(w), min(v[1] for v in values), float(np.median(w))

    us_w, us_c, med = best(fixed)
    print(f"  {'fixed harmonic load, nonlinear pads':48s}: {us_w:7.1f} us/step wall "
          f"({DT * 1e6 / us_w:5.2f} x real time), {us_c:7.1f} CPU ({DT * 1e6 / us_c:5.2f} x)"
          + (f" [{med:.1f} us/step, {DT * 1e6 / med:.2f} x]" if repeats > 1 else ""))
    summary_row("fixed harmonic load, nonlinear pads, 200 bays (the pass rows' baseline)", us_w,
                "us/step", "x real time", DT * 1e6 / us_w)
    for label, _, _ in cases:
        w, c, med = best(runs[label])
        print(f"  {label:48s}: {w:7.1f} us/step wall ({DT * 1e6 / w:5.2f} x real time), "
              f"{c:7.1f} CPU ({DT * 1e6 / c:5.2f} x); {w / us_w:.2f} x the fixed-load step; "
              f"{PASS_M:g} m ~{w * full_steps / 1e6:.0f} s wall"
              + (f" [{med:.1f} us/step, {DT * 1e6 / med:.2f} x]" if repeats > 1 else ""))
        summary_row(f"pass at {V * 3.6:g} km/h: {label}", w, "us/step",
                    "cost over a fixed harmonic load, nonlinear pads", w / us_w)
    # issue 28's speed check: the featured track against the uniform one, round by round (the
    # pass's set-up included: at --tiny it is most of the time, see docs/models.md)
    feat = runs["the case with config/features_example.yaml"]
    uni = runs["wheel mass + Hertz, nonlinear pads (CASE)"]
    per_round = [f[0] / u[0] for f, u in zip(feat, uni)]
    wall = min(f[0] for f in feat) / min(u[0] for u in uni)
    cpu = min(f[1] for f in feat) / min(u[1] for u in uni)
    print(f"  {'with features / uniform (the CASE)':48s}: {wall:.3f} x wall (best of each), "
          f"{cpu:.3f} x CPU; "
          f"per round {', '.join(f'{r:.3f}' for r in per_round)}")

if __name__ == "__main__":
    main()
