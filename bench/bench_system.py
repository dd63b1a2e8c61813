#!/usr/bin/env python3
"""System benchmark: the paper's Figure 5 in the time and frequency domains, memory, track_node's
achieved real-time factor, and two stepping processes side by side. Prints only, no assertions.

Figures are absolute and, where a baseline applies, a ratio against one measured in this run:
the Figure 5 time-domain run is set against the same step count at the plain splu baseline's
cost per step (bench_stepper.SpluBathe). ``--tiny`` runs at a small size, for CI.
Run from the repository: ``python bench/bench_system.py [--tiny]``.
"""
from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import time
import tracemalloc

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "bench"))

from bench_stepper import SpluBathe, best_seconds, machine  # noqa: E402
from summary import row as summary_row  # noqa: E402

from railpad_sim.model.track import Geometry  # noqa: E402
from railpad_sim.solve.backends import fast  # noqa: E402
from railpad_sim.solve.frequency import fe_receptance  # noqa: E402
from railpad_sim.solve.linear import linearise  # noqa: E402
from railpad_sim.solve.loads import HarmonicPointLoad  # noqa: E402
from railpad_sim.solve.receptance import octave_groups  # noqa: E402
from railpad_sim.solve.static import solve_static  # noqa: E402
from railpad_sim.solve.steady import SettlingCriteria, batched_steady_state  # noqa: E402
from railpad_sim.solve.stepper import make_stepper  # noqa: E402
from railpad_sim.solve.track_config import TrackConfig  # noqa: E402

LOADS_N = [0.0, 25e3, 50e3, 75e3, 100e3]


def figure5(bays: int, freqs: np.ndarray, loads=LOADS_N) -> None:
    cfg = TrackConfig(geometry=Geometry(bays=bays))
    model = cfg.model()
    settling = SettlingCriteria(tolerance=1e-4)   # successive fits within 0.01 %: well inside 0.5 %
    fast.warmup()
    t0 = time.perf_counter()
    lins = [linearise(model, solve_static(model, p)) for p in loads]
    t_static = time.perf_counter() - t0
    t0 = time.perf_counter()
    Hf = [fe_receptance(lin.system, lin.load_dof, freqs) for lin in lins]
    t_freq = time.perf_counter() - t0
    t0 = time.perf_counter()
    steps, unsettled, H1 = 0, 0, []
    for lin in lins:   # one case at a time, at the step of its octave (as batched below)
        row = np.empty(freqs.size, dtype=complex)
        for cols, dt in octave_groups(freqs, settling.steps_per_period):
            for j in cols:
                (ss,) = batched_steady_state(lin, [freqs[j]], dt, settling)
                row[j] = ss.receptance_m_per_N
                steps += int(np.rint(ss.periods / (freqs[j] * dt)))
                unsettled += not ss.settled
        H1.append(row)
    t_one = time.perf_counter() - t0
    tracemalloc.start()
    t0 = time.perf_counter()
    Ht = []
    for lin in lins:   # batched: each octave of frequencies as the columns of one stepper
        row = np.empty(freqs.size, dtype=complex)
        for cols, dt in octave_groups(freqs, settling.steps_per_period):
            for j, ss in zip(cols, batched_steady_state(lin, freqs[cols], dt, settling)):
                row[j] = ss.receptance_m_per_N
                unsettled += not ss.settled
        Ht.append(row)
    t_time = time.perf_counter() - t0
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    Ht, Hf, H1 = np.array(Ht), np.array(Hf), np.array(H1)
    same = np.max(np.abs(Ht / H1 - 1))
    err_a = np.max(np.abs(np.abs(Ht) / np.abs(Hf) - 1))
    err_p = np.max(np.abs(np.degrees(np.angle(Ht / Hf))))
    # baseline cost per step on the same track (one case, plain splu scheme)
    lin = lins[0]
    base = SpluBathe(lin.system, 1.0 / (40 * 200.0), lin.load_dof, 1.0, 200.0)
    n = 300 if bays <= 20 else 1000
    us_base = best_seconds(lambda: base.advance(n, lin.load_dof), 3) / n * 1e6
    print(f"Figure 5, {len(loads)} loads x {freqs.size} frequencies "
          f"({freqs[0]:g}..{freqs[-1]:g} Hz), {bays} bays ({model.n_dofs} dofs):")
    print(f"  static solves              {t_static:8.3f} s")
    print(f"  frequency domain           {t_freq:8.3f} s   (target <= 0.2 s)")
    print(f"  time domain, batched       {t_time:8.3f} s   (target <= 5 s; octaves as batches)")
    print(f"  time domain, one case each {t_one:8.3f} s   ({steps} steps), "
          f"{unsettled} unsettled in all; batched = one case to {same:.1e} (relative)")
    print(f"  baseline for those steps   {steps * us_base * 1e-6:8.3f} s   "
          f"({us_base:.1f} us/step) -> ratio batched {steps * us_base * 1e-6 / t_time:.1f}x, "
          f"one case {steps * us_base * 1e-6 / t_one:.1f}x")
    print(f"  time vs frequency domain   max |amplitude| error {100 * err_a:.3f} %, "
          f"max phase error {err_p:.3f} deg (40 steps per period)")
    print(f"  peak traced memory         {peak / 2**20:8.2f} MiB (batched time-domain run)")
    case = f"Figure 5 ({len(loads)} x {freqs.size} points), {bays} bays"
    summary_row(f"{case}, time domain", t_time, "s", "speed-up over the splu baseline, same steps",
                steps * us_base * 1e-6 / t_time)
    summary_row(f"{case}, frequency domain", t_freq, "s", "speed-up over the time domain",
                t_time / t_freq)
    print(f"  JIT compile (cold, cached on disk afterwards): see bench_stepper.py; "
          f"cache load here {fast.COMPILE_SECONDS or 0:.2f} s")


def memory_scaling(tiny: bool) -> None:
    print("Memory of the batched stepper (traced peak while building and stepping):")
    sizes = [(10, 4), (10, 16), (20, 16)] if tiny else [(100, 25), (100, 100), (200, 100),
                                                        (400, 100)]
    for bays, cases in sizes:
        cfg = TrackConfig(geometry=Geometry(bays=bays))
        model = cfg.model()
        lin = linearise(model, solve_static(model, 0.0))
        tracemalloc.start()
        f = np.linspace(50, 500, cases)
        st = make_stepper(lin.system, 2.5e-5, HarmonicPointLoad(lin.system.n_dofs, lin.load_dof,
                                                                 np.ones(cases), f))
        st.advance(50)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        print(f"  {model.n_dofs:6d} dofs x {cases:4d} cases: {peak / 2**20:8.2f} MiB, "
              f"{peak / (model.n_dofs * cases):7.1f} bytes per dof-case")


KERNEL = r"""
import sys, time, numpy as np
sys.path.insert(0, sys.argv[1])
from railpad_sim.solve.track_config import TrackConfig
from railpad_sim.model.track import Geometry
from railpad_sim.solve.linear import linearise
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.loads import HarmonicPointLoad
from railpad_sim.solve.stepper import make_stepper
m = TrackConfig(geometry=Geometry(bays=int(sys.argv[2]))).model()
lin = linearise(m, solve_static(m, 0.0))
st = make_stepper(lin.system, 2.5e-5,
                      HarmonicPointLoad(lin.system.n_dofs, lin.load_dof, 1.0, 200.0))
st.advance(100)
time.sleep(max(0.0, float(sys.argv[4]) - time.time()))    # all processes step together
n = int(sys.argv[3]); t = time.perf_counter(); st.advance(n)
print(n / (time.perf_counter() - t))
"""


def kernel_run(bays: int, steps: int, k: int) -> float:
    """Steps/s of the stepping kernel in ``k`` processes at once, in all (their timed runs
    start together)."""
    start = time.time() + 4.0          # after every process has imported and set up
    procs = [subprocess.Popen([sys.executable, "-c", KERNEL, ROOT, str(bays), str(steps),
                               repr(start)], stdout=subprocess.PIPE, text=True)
             for _ in range(k)]
    out = [p.communicate()[0] for p in procs]
    if any(p.returncode for p in procs):
        raise RuntimeError(f"a stepping process failed (exit codes "
                           f"{[p.returncode for p in procs]})")
    return sum(float(x) for x in out)


def sweep_run(nodes: int, args: list) -> dict | None:
    """One installed ``railpad-sim sweep`` with ``nodes`` track nodes: its figures (s) and
    results, None (said why) if it failed."""
    import re
    import tempfile

    from railpad_sim.io.report import read_csv
    exe = os.path.join(os.path.dirname(sys.executable), "railpad-sim")
    out = tempfile.mkdtemp(prefix=f"bench_sweep{nodes}_")
    try:
        t0 = time.perf_counter()
        p = subprocess.run([exe, "sweep", "--out", out, "--nodes", str(nodes), *args],
                           capture_output=True, text=True)
        wall = time.perf_counter() - t0
        m = re.search(r"(\d+) of (\d+) points done in ([0-9.]+) s \(([0-9.]+) s from the first",
                      p.stderr)
        if p.returncode != 0 or not m:
            print(f"sweep with {nodes} node(s) failed (exit {p.returncode}): "
                  f"{p.stderr.strip().splitlines()[-1:]}")
            return None
        c = re.search(r"([0-9.]+) s of sweep_node CPU", p.stderr)
        return {"wall": wall, "own": float(m.group(3)), "work": float(m.group(4)),
                "cpu": float(c.group(1)) if c else float("nan"), "points": int(m.group(2)),
                "results": read_csv(os.path.join(out, "receptance.csv"))}
    finally:
        shutil.rmtree(out, ignore_errors=True)


def parallel_scaling(bays: int, steps: int, rounds: int = 4, tiny: bool = False) -> None:
    """Two stepping processes side by side against one, and the installed ``railpad-sim
    sweep`` with two track nodes against one (the packaged default sweep: 5 static loads x 100
    frequencies; tiny: 2 x 4), same points.

    Each round runs all four in turn (kernel alone, kernel two at once, sweep with one node,
    with two), so that every figure meets the same mix of the machine's quiet and busy spells;
    the best of the rounds is taken for each (the noise, other tenants of the cores, only ever
    slows a run down, so the best runs are the machine's capability). The kernel ratio is the
    best two-together throughput over the best one-alone one, the ceiling for a two-node sweep.
    Three figures per sweep: its work (the sweep_node's figure from its first command to its
    last result), the sweep_node's whole run (from its start: waiting for the track nodes to
    come up included) and the whole command (process start-up, the report and the shut-down
    included); the fixed start-up and report costs do not shrink with more nodes."""
    args = ["--load", "0", "50e3", "--freq", "100:400:100"] if tiny else []
    ones, twos, runs = [], [], {1: [], 2: []}
    for _ in range(rounds):
        ones.append(kernel_run(bays, steps, 1))
        twos.append(kernel_run(bays, steps, 2))
        for nodes in (1, 2):
            r = sweep_run(nodes, args)
            if r is None:
                return
            runs[nodes].append(r)
    ratio = max(twos) / max(ones)
    print(f"Two stepping processes side by side ({bays} bays, {rounds} rounds, best of each): "
          f"one alone {max(ones):,.0f} steps/s, two together {max(twos):,.0f} steps/s in all "
          f"-> throughput ratio {ratio:.2f} (rounds' own ratios: "
          + ", ".join(f"{t / o:.2f}" for o, t in zip(ones, twos))
          + "; the ceiling for a two-node sweep)")
    points = runs[1][0]["points"]
    same = np.max(np.abs(runs[1][-1]["results"]["amplitude_m_per_N"]
                         / runs[2][-1]["results"]["amplitude_m_per_N"] - 1))
    print(f"Sweep of {points} points, one track node against two (railpad-sim sweep; best of "
          f"{rounds} runs each, in the same rounds)"
          + (": tiny, start-up dominated, a smoke test rather than a measurement" if tiny
             else ":"))
    for label, key in (("the sweep's work (first command to last result)", "work"),
                       ("sweep_node's run (its start to the last result)", "own"),
                       ("the whole command (start-up, report, shut-down)", "wall")):
        t = {k: min(r[key] for r in v) for k, v in runs.items()}
        speedup = t[1] / t[2]
        line = f"  {label:48s} {t[1]:6.1f} s vs {t[2]:6.1f} s -> speed-up {speedup:.2f}"
        if key == "work":
            summary_row(f"sweep of {points} points, one track node (work)", t[1], "s")
            summary_row(f"sweep of {points} points, two track nodes (work)", t[2], "s",
                        "speed-up over one track node", speedup)
            summary_row("two-node speed-up against the two-process kernel ratio",
                        100 * speedup / ratio, "%", f"of the kernel ratio {ratio:.2f}")
        line += f", {100 * speedup / ratio:.0f} % of the kernel ratio {ratio:.2f}"
        if key == "work":
            line += " (runs: " + ", ".join(f"{r[key]:.1f}" for r in runs[1]) + " vs " + \
                ", ".join(f"{r[key]:.1f}" for r in runs[2]) + " s; rounds' own: " + \
                ", ".join(f"{100 * a[key] / b[key] / (t2 / o):.0f} %" for a, b, o, t2 in
                          zip(runs[1], runs[2], ones, twos)) + ")"
        print(line)
    print("  the sweep_node's own CPU over the sweep's work (it shares the cores with two track "
          "nodes): " + ", ".join(f"{r['cpu']:.2f}" for r in runs[1]) + " s with one node, "
          + ", ".join(f"{r['cpu']:.2f}" for r in runs[2]) + " s with two")
    print(f"  target: >= 90 % of the kernel ratio; results of one and two nodes differ by at most "
          f"{same:.1e} (relative amplitude)")


#: the load of the nonlinear-pad figures: 100 kN static, 10 kN at 500 Hz (every step iterates)
NONLINEAR_LOAD = ["-p", "load.static_N:=100000.0", "-p", "load.amplitude_N:=10000.0",
                  "-p", "load.frequency_Hz:=500.0"]


def node_rtf(seconds: float, *extra: str, label: str = "linearised pads",
             target: float = 2.0) -> float | None:
    """track_node at real_time_factor 0 on the default config (plus ``extra`` ros-args);
    achieved factor from its topic."""
    try:
        import rclpy
        from std_msgs.msg import Float64
    except ImportError:
        print("track_node real-time factor: rclpy not installed, skipped")
        return
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_DOMAIN_ID=os.environ.get("ROS_DOMAIN_ID", str(200 + os.getpid() % 30)))
    os.environ.update(env)
    exe = os.path.join(os.path.dirname(sys.executable), "track_node")
    proc = subprocess.Popen([exe, "--ros-args", "-p", "real_time_factor:=0.0", *extra], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init()
    node = rclpy.create_node("bench_rtf")
    values = []
    from railpad_sim.ros import qos
    node.create_subscription(Float64, "status/real_time_factor", lambda m: values.append(m.data),
                             qos.STATUS)
    # the first status can take a cold kernel compile (a fresh install: a minute or more)
    start = time.monotonic() + 300
    while time.monotonic() < start and not values and proc.poll() is None:
        rclpy.spin_once(node, timeout_sec=0.1)
    end = time.monotonic() + seconds + 5
    while values and time.monotonic() < end and len(values) < seconds + 2:
        rclpy.spin_once(node, timeout_sec=0.1)
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=20)
    node.destroy_node()
    rclpy.shutdown()
    steady = values[2:] or values
    if not steady:
        print("track_node real-time factor: no status received")
        return None
    rtf = float(np.median(steady))
    summary_row(f"track_node real-time factor ({label})", rtf, "x real time")
    print(f"track_node ({label}), real_time_factor 0, default config, dt 25 us: achieved "
          f"real-time factor {rtf:.2f} (target >= {target:g}), "
          f"{25.0 / rtf:.1f} us of wall time per step including publishing")
    return rtf


def node_rtf_both(seconds: float) -> None:
    """The track_node's real-time factor with linearised and with nonlinear pads, in one run."""
    lin = node_rtf(seconds)
    node_rtf(seconds, "-p", "pad.dynamic_model:=nonlinear",
             label="nonlinear pads, the default config's load (none)", target=1.0)
    nl = node_rtf(seconds, "-p", "pad.dynamic_model:=nonlinear", *NONLINEAR_LOAD,
                  label="nonlinear pads, 100 kN + 10 kN at 500 Hz", target=1.0)
    if lin and nl:
        print(f"  nonlinear / linearised wall time per step: {lin / nl:.2f}x")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tiny", action="store_true", help="small sizes, for CI")
    args = ap.parse_args(argv)
    for line in machine():
        print(line)
    if args.tiny:
        figure5(10, np.array([100.0, 300.0]), loads=[0.0, 50e3])
        memory_scaling(True)
        parallel_scaling(10, 2000, rounds=1, tiny=True)
        node_rtf_both(2.0)
    else:
        freqs = np.linspace(10.0, 1000.0, 100)
        figure5(100, freqs)
        figure5(TrackConfig().geometry.bays, freqs)
        memory_scaling(False)
        parallel_scaling(TrackConfig().geometry.bays, 200000)
        node_rtf_both(8.0)


if __name__ == "__main__":
    main()
