#!/usr/bin/env python3
"""Time-stepping benchmark: a plain splu baseline, BatheStepper and the compiled steppers.

All three integrate the same linearised track (default physics, static load P0, harmonic load at
the middle pad) with the same Bathe scheme; the numbers are microseconds per step (one case) and
case-steps per second (many cases at once, one column per frequency), best of a few repeats,
each against the baseline defined here:

    baseline: scipy.sparse.linalg.splu factors of the two effective matrices (sparse CSC), sparse
    matrix-vector products, one Python loop iteration per step.

A last section times the compiled band stepper (railpad_sim.solve.backends.compiled) on the same
linear track and on the nonlinear track (NonlinearPads, P0 + P1 sin from the static state; P1 = 10
kN and 1 N), against the fused linear kernel (fast.CompiledBatheStepper) measured in interleaved
rounds of the same run.

Prints only (no assertions). ``--tiny`` runs everything at 10 bays and a few hundred steps, for
CI. Run from the repository: ``python bench/bench_stepper.py [--tiny]``.
"""
from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time

import numpy as np
import scipy
import scipy.sparse as sp
from scipy.sparse.linalg import splu

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)   # the working tree's railpad_sim, not an installed copy
sys.path.insert(0, os.path.join(ROOT, "bench"))

from summary import row as summary_row  # noqa: E402

from railpad_sim.model import banded  # noqa: E402
from railpad_sim.model.pad_dynamics import NonlinearPads, PadDynamics  # noqa: E402
from railpad_sim.model.track import Geometry, TrackModel  # noqa: E402
from railpad_sim.solve.backends import compiled, fast  # noqa: E402
from railpad_sim.solve.bathe import BatheStepper  # noqa: E402
from railpad_sim.solve.linear import linearise  # noqa: E402
from railpad_sim.solve.loads import HarmonicPointLoad  # noqa: E402
from railpad_sim.solve.static import solve_static  # noqa: E402
from railpad_sim.solve.system import DynamicSystem  # noqa: E402


class SpluBathe:
    """Baseline: the Bathe composite scheme of BatheStepper, on sparse matrices and splu factors.

    State (n,) or (n, m); the load ``amplitude sin(omega t)`` on one dof, one column per case.
    """

    def __init__(self, system: DynamicSystem, dt: float, dof: int, amplitude, frequency_Hz,
                 gamma: float = 0.5):
        self.dt, self.g, self.dof = dt, gamma, dof
        self.amp = np.asarray(amplitude, dtype=float)
        self.omega = 2 * np.pi * np.asarray(frequency_Hz, dtype=float)
        M = banded.to_sparse(system.mass_band).tocsc()
        K = banded.to_sparse(system.stiffness_band).tocsc()
        C = sp.diags(system.c_diag).tocsc()
        h = gamma * dt
        self.a1, self.b1 = 4.0 / h ** 2, 2.0 / h
        self.c1 = (1 - gamma) / (gamma * dt)
        self.c2 = -1.0 / ((1 - gamma) * gamma * dt)
        self.c3 = (2 - gamma) / ((1 - gamma) * dt)
        self.lu1 = splu((self.a1 * M + self.b1 * C + K).tocsc())
        self.lu2 = splu((self.c3 ** 2 * M + self.c3 * C + K).tocsc())
        self.M, self.K = M.tocsr(), K.tocsr()
        shape = (system.n_dofs,) + self.amp.shape
        self.c = system.c_diag if not self.amp.shape else system.c_diag[:, None]
        self.u, self.v = np.zeros(shape), np.zeros(shape)
        self.a = splu(M).solve(self.force(0.0) - self.c * self.v - self.K @ self.u)
        self.n_steps = 0

    def force(self, t: float) -> np.ndarray:
        f = np.zeros(self.u.shape)
        f[self.dof] = self.amp * np.sin(self.omega * t)
        return f

    def advance(self, n: int, dof: int) -> np.ndarray:
        out = np.empty((n,) + self.u.shape[1:])
        a1, b1, c1, c2, c3, M, c = self.a1, self.b1, self.c1, self.c2, self.c3, self.M, self.c
        for k in range(n):
            t = (self.n_steps + k) * self.dt
            u, v, a = self.u, self.v, self.a
            rhs = self.force(t + self.g * self.dt) + M @ (a1 * u + b1 * 2.0 * v + a) \
                + c * (b1 * u + v)
            u1 = self.lu1.solve(rhs)
            v1 = b1 * (u1 - u) - v
            p = c1 * u + c2 * u1
            rhs = self.force(t + self.dt) - M @ (c1 * v + c2 * v1 + c3 * p) - c * p
            u2 = self.lu2.solve(rhs)
            v2 = p + c3 * u2
            self.a = c1 * v + c2 * v1 + c3 * v2
            self.u, self.v = u2, v2
            out[k] = u2[dof]
        self.n_steps += n
        return out


def best_seconds(run, repeats: int) -> float:
    """Best wall time of ``repeats`` calls of ``run()``."""
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - start)
    return best


def machine() -> list[str]:
    cpu = "unknown"
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    numba = fast.numba.__version__ if fast.AVAILABLE else f"unavailable ({fast.REASON})"
    versions = (f"python {platform.python_version()}, numpy {np.__version__}, "
                f"scipy {scipy.__version__}, numba {numba}")
    return [f"platform: {platform.platform()}",
            f"cpu: {cpu}; {os.cpu_count()} logical cores (all runs single-threaded)",
            versions]


def cold_compile_seconds() -> float | None:
    """One-time JIT compile of the kernels with an empty cache, in a fresh process."""
    code = "from railpad_sim.solve.backends import fast; print(fast.warmup())"
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=ROOT)
        r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True,
                           text=True, timeout=600)
    if r.returncode:
        print(r.stderr, file=sys.stderr)
        return None
    return float(r.stdout.split()[-1])


def track(bays: int, static_load_N: float):
    model = TrackModel(geometry=Geometry(bays=bays))
    return linearise(model, solve_static(model, static_load_N))


def bench_size(bays: int, steps: int, batch_steps: int, n_cases: int, repeats: int,
               static_load_N: float, dt: float, f0: float) -> None:
    lin = track(bays, static_load_N)
    system, n, dof = lin.system, lin.system.n_dofs, lin.load_dof
    amp = 1e3
    print(f"\n== {bays} bays, {n} free dofs, half-bandwidth {system.mass_band.shape[0] - 1}; "
          f"P0 = {static_load_N / 1e3:g} kN, dt = {dt:g} s ==")

    # one case
    base = SpluBathe(system, dt, dof, amp, f0)
    plain = BatheStepper(system, dt, HarmonicPointLoad(n, dof, amp, f0))
    steppers = {"baseline (splu, sparse)": base, "BatheStepper (plain)": plain}
    if fast.AVAILABLE:
        steppers["CompiledBatheStepper"] = fast.CompiledBatheStepper(
            system, dt, HarmonicPointLoad(n, dof, amp, f0))
    ref = base.advance(steps, dof)
    check = {name: st.advance(steps, record_dofs=dof) for name, st in steppers.items()
             if st is not base}
    print(f"one case, {steps} steps per run, best of {repeats}:")
    print(f"  {'':26s} {'us/step':>10s} {'vs baseline':>12s} {'vs plain':>9s} "
          f"{'ns/dof-step':>12s}  max rel diff vs baseline")
    us = {}
    for name, st in steppers.items():
        if st is base:
            sec = best_seconds(lambda: base.advance(steps, dof), repeats)
        else:
            sec = best_seconds(lambda st=st: st.advance(steps, record_dofs=dof), repeats)
        us[name] = sec / steps * 1e6
    t_base, t_plain = us["baseline (splu, sparse)"], us["BatheStepper (plain)"]
    for name, t in us.items():
        agree = (f"{np.max(np.abs(check[name] - ref)) / np.max(np.abs(ref)):.1e}"
                 if name in check else "-")
        print(f"  {name:26s} {t:10.2f} {t_base / t:11.1f}x {t_plain / t:8.1f}x "
              f"{t * 1e3 / n:12.2f}  {agree}")
    if "CompiledBatheStepper" in us:
        summary_row(f"compiled stepper, {bays} bays, one case", us["CompiledBatheStepper"],
                    "us/step", "speed-up over the splu baseline",
                    t_base / us["CompiledBatheStepper"])

    # many cases: one column per frequency
    freqs = np.linspace(50.0, 1000.0, n_cases)
    amps = np.full(n_cases, amp)
    base_m = SpluBathe(system, dt, dof, amps, freqs)
    plain_m = BatheStepper(system, dt, HarmonicPointLoad(n, dof, amps, freqs))
    batched = {"baseline (splu, sparse)": base_m, "BatheStepper (plain)": plain_m}
    if fast.AVAILABLE:
        batched["CompiledBatheStepper"] = fast.CompiledBatheStepper(
            system, dt, HarmonicPointLoad(n, dof, amps, freqs))
    ref = base_m.advance(batch_steps, dof)
    print(f"{n_cases} cases at once (one column per frequency), {batch_steps} steps per run, "
          f"best of {repeats}:")
    print(f"  {'':26s} {'case-steps/s':>12s} {'vs baseline':>12s} {'vs plain':>9s} "
          f"{'us/step':>10s}  max rel diff vs baseline")
    rates, agree = {}, {}
    for name, st in batched.items():
        if st is base_m:
            sec = best_seconds(lambda: base_m.advance(batch_steps, dof), repeats)
            agree[name] = "-"
        else:
            y = st.advance(batch_steps, record_dofs=dof)
            agree[name] = f"{np.max(np.abs(y - ref) / np.max(np.abs(ref), axis=0)):.1e}"
            sec = best_seconds(lambda st=st: st.advance(batch_steps, record_dofs=dof), repeats)
        rates[name] = n_cases * batch_steps / sec
    r_base, r_plain = rates["baseline (splu, sparse)"], rates["BatheStepper (plain)"]
    for name, rate in rates.items():
        print(f"  {name:26s} {rate:12.4g} {rate / r_base:11.1f}x {rate / r_plain:8.1f}x "
              f"{n_cases / rate * 1e6:10.1f}  {agree[name]}")
    if fast.AVAILABLE:
        one_case_base = 1e6 / t_base
        print(f"  compiled batched vs the one-case baseline ({one_case_base:.4g} case-steps/s, "
              f"one Python iteration per case-step): "
              f"{rates['CompiledBatheStepper'] / one_case_base:.1f}x (target >= 50x)")
        summary_row(f"compiled stepper, {bays} bays, {n_cases} frequencies batched",
                    rates["CompiledBatheStepper"], "case-steps/s",
                    "speed-up over the splu baseline, one case",
                    rates["CompiledBatheStepper"] / one_case_base)
        # for comparison: the compiled stepper taking the cases one at a time
        rate = 1e6 / us["CompiledBatheStepper"]
        print(f"  {'(compiled, one case/call)':26s} {rate:12.4g} {rate / r_base:11.1f}x "
              f"{rate / r_plain:8.1f}x")


def bench_band(bays: int, steps: int, rounds: int, dt: float = 2.5e-5, P0: float = 100e3,
               P1: float = 10e3, f0: float = 500.0) -> None:
    """us per step of the compiled band stepper, linear and nonlinear, and of the plain stepper
    on the nonlinear track, each against the fused linear kernel (best of interleaved rounds)."""
    model = TrackModel(geometry=Geometry(bays=bays))
    n, dof = model.n_dofs, model.load_dof
    static = solve_static(model, P0)
    lin = linearise(model, static)
    print(f"\n== compiled band stepper: {bays} bays, {n} free dofs, P0 = {P0 / 1e3:g} kN, "
          f"P1 = {P1 / 1e3:g} kN at {f0:g} Hz, dt = {dt:g} s ==")
    if not compiled.AVAILABLE:
        print(f"  unavailable: {compiled.REASON}")
        return

    def nonlinear(cls, amplitude_N=P1):
        pads = NonlinearPads(model.pad, model.pad_dofs[model.supported_pads],
                             PadDynamics().relaxation_time_s)
        system = DynamicSystem(model.mass_band, np.zeros((1, n)), model.beam_stiffness_band, pads)
        return cls(system, dt, HarmonicPointLoad(n, dof, amplitude_N, f0, static_N=P0),
                   u0=static.u_m)
    harmonic = HarmonicPointLoad(n, dof, P1, f0)
    runs = {"fused linear (fast)": (fast.CompiledBatheStepper(lin.system, dt, harmonic), steps),
            "band, linear": (compiled.CompiledBandStepper(lin.system, dt, harmonic), steps),
            "band, nonlinear pads": (nonlinear(compiled.CompiledBandStepper), steps // 4),
            "band, nonlinear, P1 1 N": (nonlinear(compiled.CompiledBandStepper, 1.0), steps // 4),
            "plain, nonlinear pads": (nonlinear(BatheStepper), max(steps // 200, 5))}
    best = dict.fromkeys(runs, np.inf)
    for _ in range(rounds):
        for name, (st, m) in runs.items():
            if name.startswith("plain") and _ >= 2:
                continue
            start = time.perf_counter()
            st.advance(m, record_dofs=dof)
            best[name] = min(best[name], (time.perf_counter() - start) / m * 1e6)
    ref = best["fused linear (fast)"]
    print(f"  {'':24s} {'us/step':>10s} {'vs fused linear':>16s}")
    for name, us in best.items():
        print(f"  {name:24s} {us:10.2f} {us / ref:15.2f}x")
    summary_row(f"band stepper, linear track, {bays} bays", best["band, linear"], "us/step",
                "cost over the fused linear kernel", best["band, linear"] / ref)
    for name, load in (("band, nonlinear pads", f"{P0 / 1e3:g} kN + {P1 / 1e3:g} kN"),
                       ("band, nonlinear, P1 1 N", f"{P0 / 1e3:g} kN + 1 N")):
        summary_row(f"band stepper, nonlinear pads, {bays} bays, {load} at {f0:g} Hz",
                    best[name], "us/step", "cost over the fused linear kernel", best[name] / ref)
    for name in ("band, nonlinear pads", "band, nonlinear, P1 1 N"):
        st = runs[name][0]
        print(f"  {name}: {st.n_iterations / (2 * st.n_steps):.2f} Newton iterations and "
              f"{(st.n_factorizations - 1) / (2 * st.n_steps):.2f} refactorisations per sub-step")
    print(f"  ratios: band nonlinear / fused linear {best['band, nonlinear pads'] / ref:.2f} "
          f"(target <= 4); band linear / fused linear {best['band, linear'] / ref:.2f} "
          f"(target <= 2); plain / band nonlinear "
          f"{best['plain, nonlinear pads'] / best['band, nonlinear pads']:.1f}x")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tiny", action="store_true",
                    help="10 bays, a few hundred steps: seconds, for CI")
    args = ap.parse_args(argv)
    print("railpad_sim stepper benchmark" + (" (--tiny)" if args.tiny else ""))
    for line in machine():
        print("  " + line)
    if fast.AVAILABLE:
        cold = cold_compile_seconds()
        here = fast.warmup() + compiled.warmup()
        print(f"  JIT: one-time compile {cold:.2f} s (fresh process, empty cache)" if cold is not
              None else "  JIT: one-time compile failed (see stderr)")
        if cold is not None:
            summary_row("JIT compile of the fused kernel, once (then cached on disk)", cold, "s")
        print(f"  JIT: this process {here:.2f} s (compile or load from the on-disk cache)")
    else:
        print(f"  compiled stepper unavailable: {fast.REASON}")
    common = dict(static_load_N=50e3, dt=2.5e-5, f0=200.0)
    if args.tiny:
        bench_size(10, steps=300, batch_steps=100, n_cases=16, repeats=2, **common)
        bench_band(10, steps=400, rounds=2)
    else:
        bench_size(100, steps=4000, batch_steps=300, n_cases=100, repeats=5, **common)
        bench_size(200, steps=2000, batch_steps=150, n_cases=100, repeats=5, **common)  # default
        bench_size(1000, steps=600, batch_steps=40, n_cases=100, repeats=3, **common)
        bench_band(200, steps=4000, rounds=7)


if __name__ == "__main__":
    main()
