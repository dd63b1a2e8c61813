#!/usr/bin/env python3
"""Travelling-window benchmark: a pass's cost per simulated second against its length.

Case (issue 29): one wheel (100 kN, 600 kg, Hertz contact, smooth rail) at 200 km/h over
nonlinear pads, dt = 25 us, on the real-time preset's window (``--window-bays``, default
:data:`railpad_sim.solve.window.REAL_TIME_BAYS`) travelling along a uniform track just long
enough for the pass and its 10-bay margins. Timed: (a) a 100 m pass and (b) a 1 km pass on the
window, (c) the 100 m pass on the whole fixed track (the window off). Prints microseconds per
step, simulated over wall time (> 1: faster than real time) and the ratios (b)/(a) (the window's
cost per simulated second should not grow with the pass: ~1) and (c)/(a) (the window's gain);
asserts nothing. Wall clock and this process's CPU time (the machine is shared: the CPU figure
is what an idle core would take). ``--repeats N`` rounds, interleaved: best and median.
``--tiny``: 1 m and 10 m (the check that it runs). Run from the repository:
``python bench/bench_window.py [--tiny] [--repeats N] [--window-bays N]``.
"""
from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)   # the working tree's railpad_sim, not an installed copy
sys.path.insert(0, os.path.join(ROOT, "bench"))

from summary import row as summary_row  # noqa: E402

from railpad_sim.io.vehicle_file import load_vehicle  # noqa: E402
from railpad_sim.model.pad_dynamics import PadDynamics  # noqa: E402
from railpad_sim.model.track import Geometry  # noqa: E402
from railpad_sim.model.vehicle import assemble  # noqa: E402
from railpad_sim.solve import window  # noqa: E402
from railpad_sim.solve.moving import SpeedProfile, WheelSet  # noqa: E402
from railpad_sim.solve.track_config import TrackConfig  # noqa: E402
from railpad_sim.solve.vehicle_pass import PassSpec, WheelPass, vehicle_wheel_set  # noqa: E402

DT = 25e-6
V = 200 / 3.6
MARGIN_BAYS = 10
D = 0.6


def case(distance_m: float, window_bays: int, vehicle: str = "") -> tuple[TrackConfig, PassSpec]:
    """The pass of ``distance_m`` on a uniform track that just holds it and its margins (and
    the vehicle's wheelsets, if one is named)."""
    model = assemble([load_vehicle(vehicle, "vehicle")]) if vehicle else None
    span = float(model.wheel_offsets_m[-1]) if model is not None else 0.0
    bays = max(window_bays, 2 * math.ceil((distance_m + span + 2 * MARGIN_BAYS * D + 2 * D)
                                          / (2 * D)))
    cfg = TrackConfig(geometry=Geometry(bays=bays),
                      pad_dynamics=PadDynamics(dynamic_model="nonlinear"))
    start = (MARGIN_BAYS + 1) * D + span
    if model is not None:
        return cfg, PassSpec(vehicle_wheel_set(model, start, SpeedProfile.constant(V)),
                             end_m=start + distance_m, dt_s=DT, window_bays=window_bays,
                             vehicle=model)
    wheels = WheelSet((0.0,), (100e3,), start, SpeedProfile.constant(V))
    return cfg, PassSpec(wheels, end_m=start + distance_m, dt_s=DT, window_bays=window_bays)


def timed_pass(distance_m: float, window_bays: int, vehicle: str = ""
               ) -> tuple[float, float, int, int]:
    """(wall s, CPU s, steps, shifts) of the pass, the wheel channels recorded (a row every
    steps / 5000 steps, as ``railpad-sim pass`` takes them), the build not timed."""
    cfg, spec = case(distance_m, window_bays, vehicle)
    wp = WheelPass(cfg, spec)
    every = max(1, wp.n_steps // 5000)
    w, c = time.perf_counter(), time.process_time()
    while not wp.finished:
        wp.advance(20_000, every)
    return (time.perf_counter() - w, time.process_time() - c, wp.step,
            wp.window.shifts if wp.window else 0)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tiny", action="store_true", help="1 m and 10 m passes")
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--window-bays", type=int, default=window.REAL_TIME_BAYS)
    ap.add_argument("--vehicle", default="", help="a library vehicle (e.g. manchester_passenger; "
                    "its wheelsets need a window of about 80 bays)")
    args = ap.parse_args()
    short, long_ = (1.0, 10.0) if args.tiny else (100.0, 1000.0)
    n = args.window_bays
    cases = {f"window {n} bays, {short:g} m": (short, n),
             f"window {n} bays, {long_:g} m": (long_, n),
             f"fixed track, {short:g} m": (short, 0)}
    timed_pass(0.5, n, args.vehicle)          # warm-up: compile or load the kernels
    timed_pass(0.5, 0, args.vehicle)
    got: dict[str, list[tuple[float, float, int, int]]] = {k: [] for k in cases}
    for _ in range(max(1, args.repeats)):
        for name, (dist, bays) in cases.items():
            got[name].append(timed_pass(dist, bays, args.vehicle))
    what = args.vehicle or "100 kN Hertz wheel"
    print(f"pass at {V * 3.6:g} km/h, {what}, nonlinear pads, dt {DT * 1e6:g} us; "
          f"best (median) of {max(1, args.repeats)} round(s)")
    per: dict[str, float] = {}
    for name, runs in got.items():
        steps, shifts = runs[0][2], runs[0][3]
        us = [1e6 * w / steps for w, _, _, _ in runs]
        cpu = [1e6 * c / steps for _, c, _, _ in runs]
        per[name] = min(cpu)
        print(f"  {name:28s} {steps:8d} steps, {shifts:5d} shifts: wall {min(us):6.2f} "
              f"({statistics.median(us):6.2f}) us/step = {DT * 1e6 / min(us):5.2f}x real time; "
              f"CPU {min(cpu):6.2f} ({statistics.median(cpu):6.2f}) us/step = "
              f"{DT * 1e6 / min(cpu):5.2f}x")
    a, b, c = (per[k] for k in cases)
    print(f"  ratio {long_:g} m / {short:g} m on the window (cost per simulated second, CPU): "
          f"{b / a:.3f}")
    print(f"  ratio fixed track / window, {short:g} m (CPU): {c / a:.3f}")
    if args.vehicle:
        return 0
    summary_row(f"pass of {long_:g} m at {V * 3.6:g} km/h on the {n}-bay window (CPU)", b,
                "us/step", f"real time over the step ({DT * 1e6:g} us)", DT * 1e6 / b)
    summary_row(f"the same, {long_:g} m over {short:g} m (cost per simulated second)", b / a,
                "-", f"the fixed track over the window, {short:g} m", c / a)
    return 0


if __name__ == "__main__":
    sys.exit(main())
