"""Compile the numba kernels ahead of their first use, several processes at a time.

numba compiles a kernel the first time a process calls it and caches the machine code on disk
(beside the installed package); every later process loads it in a fraction of a second. A
process otherwise compiles only what it runs, when it first runs it: a linearised sweep the
fused linear kernel and the settle checks, a nonlinear track or a wheel pass the band kernel
of its shape. :func:`warm_up` does the compiling up front, one job per kernel family, in
parallel processes (``railpad-sim warm-up``; the test suite runs it once before its workers
start, so that two workers never compile the same kernel side by side).

Each job builds the packaged default track (``config/track.yaml``) with a few parameters
changed and steps it twice, so the kernels compiled are exactly those of real use (the band
kernel is compiled per band shape).
"""
from __future__ import annotations

import concurrent.futures
import dataclasses
import multiprocessing
import time
from collections.abc import Callable

from railpad_sim.errors import ConfigError
from railpad_sim.io.config import default_config_path, load_section
from railpad_sim.io.wire.wheels import WheelCommand
from railpad_sim.model.feature_list import parse_features
from railpad_sim.solve import settling
from railpad_sim.solve.backends import fast, jit
from railpad_sim.solve.track_config import TrackConfig
from railpad_sim.sweep.pass_session import PassSession, WheelParams
from railpad_sim.sweep.simulation import LoadCommand, TrackSimulation
from railpad_sim.sweep.track_settings import Integration


def _flat(overrides: dict) -> dict:
    flat = load_section(default_config_path(), "track_node")
    flat.update(overrides)
    return flat


def _track(overrides: dict) -> None:
    """Two steps of the default track with ``overrides`` under the default start-up load."""
    flat = _flat(overrides)
    integ = Integration.from_flat(flat)
    sim = TrackSimulation(TrackConfig.from_flat(flat), integ.dt_s, integ.min_steps_per_period,
                          command=LoadCommand(50e3, 1e3, 100.0))
    sim.advance(2)


def _wheel_pass(overrides: dict, features: tuple = ()) -> None:
    """Two steps of a wheel pass on the default track with ``overrides`` (and features)."""
    flat = _flat(overrides)
    config = dataclasses.replace(TrackConfig.from_flat(flat), features=features)
    session = PassSession(config, Integration.from_flat(flat).dt_s,
                          WheelParams.from_flat(flat), WheelCommand(1e3, 10.0, 0.0), 0)
    session.advance(2)


def _hanging_sleeper() -> None:
    """A wheel pass over nonlinear pads on the ballasted track with a hanging sleeper: the
    band kernel with its contacts table (a unilateral ballast contact)."""
    flat = _flat({**BALLASTED, **NONLINEAR})
    x = TrackConfig.from_flat(flat).model().pad_x_m
    at = float(x[len(x) // 2])
    _wheel_pass({**BALLASTED, **NONLINEAR}, parse_features(
        [{"kind": "hanging_sleeper", "positions_m": [at], "gap_m": 1e-3}]))


NONLINEAR = {"pad.dynamic_model": "nonlinear"}
BALLASTED = {"support.type": "ballasted"}
ABSORBING = {"track.ends": "absorbing"}


def _linear() -> None:
    """The fused linear-harmonic kernels (slab, ballasted, absorbing ends) and the settle
    checks: what a linearised sweep runs."""
    fast.warmup()
    settling.warmup()
    _track(BALLASTED)
    _track(ABSORBING)


def _nonlinear() -> None:
    """A wheel pass and a fixed load on nonlinear pads: the same band kernel, both uses."""
    _wheel_pass(NONLINEAR)
    _track(NONLINEAR)


#: job name -> what it runs, each in its own process: one job per compiled band kernel (the
#: band kernel is compiled per band shape, so no two jobs compile the same one side by side),
#: the longest first
JOBS: dict[str, Callable[[], object]] = {
    "pass-nonlinear": _nonlinear,
    # the vehicle's coupled contacts: a kernel of its own
    "pass-vehicle": lambda: _wheel_pass({**NONLINEAR, "wheel.vehicle": "manchester_passenger"}),
    "pass-linear": lambda: _wheel_pass({}),
    "pass-ballasted": lambda: _wheel_pass(BALLASTED),
    "nonlinear-ballasted": lambda: _track({**BALLASTED, **NONLINEAR}),
    "nonlinear-absorbing": lambda: _track({**ABSORBING, **NONLINEAR}),
    "linear": _linear,
    # the hanging sleeper's contacts table: a kernel of its own
    "pass-hanging": _hanging_sleeper,
}


def run_job(name: str) -> float:
    """Run one job in this process; the seconds it took."""
    start = time.perf_counter()
    JOBS[name]()
    return time.perf_counter() - start


def warm_up(jobs: tuple[str, ...] | None = None, processes: int = 2,
            progress: Callable[[str, float], None] | None = None) -> dict[str, float]:
    """Run ``jobs`` (default: all of :data:`JOBS`) in ``processes`` fresh processes; the
    seconds each took (a job whose kernels are cached takes well under a second). Without
    numba there is nothing to compile: ``{}``."""
    names = tuple(JOBS) if jobs is None else tuple(jobs)
    for name in names:
        if name not in JOBS:
            raise ConfigError("warm-up job", name, "one of " + ", ".join(JOBS))
    if processes < 1:
        raise ConfigError("--jobs", processes, "at least 1")
    if not jit.AVAILABLE:
        return {}
    out: dict[str, float] = {}
    context = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(processes, mp_context=context) as pool:
        futures = {pool.submit(run_job, name): name for name in names}
        for done in concurrent.futures.as_completed(futures):
            name = futures[done]
            out[name] = done.result()
            if progress:
                progress(name, out[name])
    return out
