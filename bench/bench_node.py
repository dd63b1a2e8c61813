#!/usr/bin/env python3
"""track_node's own cost per step at real_time_factor 0, outside the stepper. Prints only.

One real :class:`~railpad_sim.ros.track_node.TrackNode` in this process (the default config, an
isolated ROS domain, no subscribers), spun by its executor as ``track_node`` spins it:

- **breakdown**, with stepper calls of :data:`WATCH_PIECE_STEPS` and of :data:`PIECE_STEPS`
  steps (see below): the main thread's CPU time per step (``time.thread_time``: a shared machine's
  other processes move wall time, far less this), split into the stepper's calls
  (``stepper.advance``: the compiled kernel and its Python set-up), the sample batches, the
  rate-driven publishing (``/clock``, arrays), the rest of the stepping loop, and the executor
  between two chunks (rclpy's wait set; the status timer);
- **pieces**: the stepping speed with stepper calls of :data:`WATCH_PIECE_STEPS` (as the node
  steps while the settle watch runs) against :data:`PIECE_STEPS` (otherwise), alternated chunk
  by chunk in the same process, so that the machine's load drifts equally over both; the ratio
  is the median over consecutive chunk pairs.

Run from the repository: ``python bench/bench_node.py [--tiny]``.
"""
from __future__ import annotations

import argparse
import collections
import os
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "bench"))

from summary import row as summary_row  # noqa: E402

MODELS = (("linearised pads", ()), ("nonlinear pads", ("pad.dynamic_model:=nonlinear",)))


def _spin(executor, seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.1)


def _timed(acc, key, f):
    def wrapper(*args, **kwargs):
        t = time.thread_time()
        try:
            return f(*args, **kwargs)
        finally:
            acc[key] += time.thread_time() - t
    return wrapper


def measure(label: str, params, seconds: float) -> None:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from railpad_sim.ros import track_node as tn
    from railpad_sim.sweep import track_pacing as tp  # where the piece sizes are read
    args = ["--ros-args", "-p", "real_time_factor:=0.0"] + [x for p in params for x in ("-p", p)]
    with rclpy.init(args=args):
        node = tn.TrackNode()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        try:
            _spin(executor, 2.0)          # discovery, the first chunks
            for size in (tp.WATCH_PIECE_STEPS, tp.PIECE_STEPS):
                _breakdown(label, node, executor, seconds, tp, size)
            _pieces(label, node, executor, seconds, tp)
        finally:
            node.stepping.stop()
            executor.shutdown(timeout_sec=1.0)
            node.destroy_node()


def _breakdown(label, node, executor, seconds, tn, piece_steps: int) -> None:
    acc: dict = collections.defaultdict(float)
    stepper = node.sim.stepper
    advance = stepper.advance
    stepper.advance = _timed(acc, "stepper", advance)
    runner = node.runner
    for name in ("tick", "_publish_batch", "publish_due", "status_window"):
        setattr(runner, name, _timed(acc, name, getattr(runner, name)))
    node.timer.callback = runner.tick
    node.status_timer.callback = runner.status_window
    long_, tn.PIECE_STEPS = tn.PIECE_STEPS, piece_steps
    try:
        step0, cpu0 = node.sim.step, time.thread_time()
        _spin(executor, seconds)
        cpu, steps = time.thread_time() - cpu0, node.sim.step - step0
    finally:
        stepper.advance, tn.PIECE_STEPS = advance, long_
    us = {k: v / steps * 1e6 for k, v in acc.items()}
    loop = us["tick"] - us["stepper"] - us["_publish_batch"] - us["publish_due"]
    between = cpu / steps * 1e6 - us["tick"]
    node_us = cpu / steps * 1e6 - us["stepper"]
    print(f"track_node ({label}), real_time_factor 0, {piece_steps}-step stepper calls, main "
          f"thread CPU per step "
          f"{cpu / steps * 1e6:.2f} us over {steps} steps: stepper calls {us['stepper']:.2f} us, "
          f"the node {node_us:.2f} us = sample batches {us['_publish_batch']:.2f} + /clock and "
          f"arrays {us['publish_due']:.2f} + stepping loop {loop:.2f} + between chunks "
          f"(executor, status) {between:.2f}")
    summary_row(f"track_node's own CPU per step outside the stepper, {piece_steps}-step calls "
                f"({label})", node_us, "us")


def _pieces(label, node, executor, seconds, tn) -> None:
    short, long_ = tn.WATCH_PIECE_STEPS, tn.PIECE_STEPS
    tick = node.runner.tick
    runs: dict = {short: [], long_: []}
    state: dict = {"k": 0, "last": None}

    def alternating():
        now = time.perf_counter()
        if state["last"] is not None:       # a chunk's wall time runs to the next one's start
            size, step0, t0, step1 = state["last"]
            runs[size].append((step1 - step0) / (now - t0))
        size = (short, long_)[state["k"] % 2]
        state["k"] += 1
        tn.PIECE_STEPS = size
        step0 = node.sim.step
        tick()
        state["last"] = (size, step0, now, node.sim.step)
    node.timer.callback = alternating
    try:
        _spin(executor, seconds)
    finally:
        tn.PIECE_STEPS = long_
        node.timer.callback = tick
    n = min(len(runs[short]), len(runs[long_]))
    a, b = np.array(runs[short][:n]), np.array(runs[long_][:n])
    ratio = float(np.median(b / a))
    print(f"track_node ({label}), stepper calls of {long_} against {short} steps, alternated "
          f"over {2 * n} chunks: {np.median(b) * node.sim.dt_s:.3f}x against "
          f"{np.median(a) * node.sim.dt_s:.3f}x real time, {1e6 / np.median(b):.2f} against "
          f"{1e6 / np.median(a):.2f} us of wall time per step; speed ratio {ratio:.3f} (median "
          "of chunk pairs)")
    summary_row(f"track_node wall time per step, {long_}-step stepper calls ({label})",
                1e6 / float(np.median(b)), "us", f"speed-up over {short}-step calls", ratio)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tiny", action="store_true", help="short runs, for CI")
    args = ap.parse_args(argv)
    try:
        import rclpy  # noqa: F401
    except ImportError:
        print("track_node overhead: rclpy not installed, skipped")
        return
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.setdefault("ROS_DOMAIN_ID", str(200 + os.getpid() % 30))
    for label, params in MODELS:
        measure(label, params, 2.0 if args.tiny else 12.0)


if __name__ == "__main__":
    main()
