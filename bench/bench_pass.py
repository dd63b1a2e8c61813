#!/usr/bin/env python3
"""Vehicle-pass benchmark: the issue's speed case against the fixed-load stepping cost.

Case: one wheel (100 kN, 600 kg, Hertz contact, smooth rail) rolling at 100 km/h over nonlinear
pads, dt = 25 us, on the default 120 m track; the full case is a 60 m pass (86 400 steps). The
benchmark times a slice of it (``--distance``, default 1 m) and extrapolates per step, beside
(a) the same track and pads under a fixed harmonic load at the middle pad (the nonlinear-pad
stepping cost without a moving wheel) and (b) the prescribed moving force without wheel mass.
Prints microseconds per step and the ratio simulated / wall time (> 1: faster than real time);
asserts nothing. Run from the repository: ``python bench/bench_pass.py [--distance M] [--tiny]``.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)   # the working tree's railpad_sim, not an installed copy
sys.path.insert(0, os.path.join(ROOT, "bench"))

from summary import row as summary_row  # noqa: E402

from railpad_sim import nonlinear  # noqa: E402
from railpad_sim.config import TrackConfig  # noqa: E402
from railpad_sim.loads import HarmonicPointLoad  # noqa: E402
from railpad_sim.moving import SpeedProfile, WheelSet  # noqa: E402
from railpad_sim.pad_dynamics import PadDynamics  # noqa: E402
from railpad_sim.static import solve_static  # noqa: E402
from railpad_sim.stepper import make_stepper  # noqa: E402
from railpad_sim.vehicle_pass import PassSpec, run  # noqa: E402

DT = 25e-6
V = 100 / 3.6


def fixed_load_us_per_step(config, steps: int) -> float:
    model = config.model()
    st0 = solve_static(model, 100e3, config.newton)
    track = nonlinear.build(model, st0, config.pad_dynamics.relaxation_time_s)
    stepper = make_stepper(track.system(), DT,
                           HarmonicPointLoad(model.n_dofs, model.load_dof, 10e3, 100.0,
                                             static_N=100e3),
                           u0=st0.u_m, **config.stepping.kwargs())
    t = time.perf_counter()
    stepper.advance(steps)
    return (time.perf_counter() - t) / steps * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--distance", type=float, default=1.0, help="m of the pass timed")
    ap.add_argument("--tiny", action="store_true", help="0.1 m, for CI")
    args = ap.parse_args()
    dist = 0.1 if args.tiny else args.distance
    config = TrackConfig(pad_dynamics=PadDynamics(dynamic_model="nonlinear"))
    full_steps = int(round(60.0 / V / DT))
    steps = int(round(dist / V / DT))
    print(f"dt {DT * 1e6:g} us, {V:.2f} m/s; full case: 60 m = {full_steps} steps "
          f"({60 / V:.3f} s simulated); timing {dist:g} m = {steps} steps")
    us_fixed = fixed_load_us_per_step(config, steps)
    print(f"  fixed harmonic load, nonlinear pads        : {us_fixed:9.1f} us/step, "
          f"{DT * 1e6 / us_fixed:8.4f} x real time")
    for label, wheel_model in (("moving prescribed force, nonlinear pads", "force"),
                               ("wheel mass + Hertz, nonlinear pads (case)", "hertz")):
        wheels = WheelSet((0.0,), (100e3,), 30.0, SpeedProfile.constant(V))
        spec = PassSpec(wheels, pad_model="nonlinear", wheel_model=wheel_model, dt_s=DT,
                        end_m=30.0 + dist, output_every=max(1, steps // 10))
        res = run(config, spec)
        us = res.wall_s / res.n_steps * 1e6
        print(f"  {label:43s}: {us:9.1f} us/step, {res.real_time_ratio:8.4f} x real time "
              f"({us / us_fixed:.2f} x the fixed-load cost; full pass ~{us * full_steps / 1e6:.0f}"
              f" s wall)")
        summary_row(f"pass, {label}, {V * 3.6:g} km/h", us, "us/step",
                    "cost over a fixed harmonic load, nonlinear pads", us / us_fixed)


if __name__ == "__main__":
    main()
