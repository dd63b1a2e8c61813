"""track_node's models and parameter changes, ROS-free: the simulation its parameters make,
the warm-up of its kernels, and what a parameter change would do (worked out and validated
before the node commits it)."""
from __future__ import annotations

import time
from collections.abc import Callable

from railpad_sim.io.features_file import config_with_features
from railpad_sim.solve.backends import jit
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.track_config import TrackConfig
from railpad_sim.sweep.simulation import LoadCommand, TrackSimulation, check_command, position_rows
from railpad_sim.sweep.track_settings import (
    LOAD_PARAMS,
    NODE_GROUPS,
    Commands,
    InitialLoad,
    Integration,
    Publishing,
    transfer_positions_m,
)

from ..errors import LoadRejected, RailpadSimError


def track_config(flat: dict) -> TrackConfig:
    """The track of ``flat``: its parameter groups and the features of its
    ``track.features_file`` (read now; a bad file is a one-line ConfigError)."""
    return config_with_features(TrackConfig.from_flat(flat), flat)


def build(flat: dict, command: LoadCommand | None = None) -> TrackSimulation:
    """A simulation of the model in ``flat`` under ``command`` (default: the start-up load)."""
    integ = Integration.from_flat(flat)
    if command is None:
        load = InitialLoad.from_flat(flat)
        command = LoadCommand(load.static_N, load.amplitude_N, load.frequency_Hz)
    config = track_config(flat)
    sim = TrackSimulation(config, integ.dt_s, integ.min_steps_per_period, command=command,
                          restart_from_rest=Commands.from_flat(flat).restart_from_rest)
    sim.record_at(transfer_positions_m(config, Publishing.from_flat(flat)),
                  "publish.decay_positions")
    return sim


def warm_up(sim: TrackSimulation, log: Callable[[str], object]) -> None:
    """Compile (or load from numba's disk cache) the kernels of the stepper ``sim``'s fixed
    load steps, and nothing else (the wheel-pass kernels compile at the first wheel command).
    ``log`` gets a line as a real compile starts (a cache miss), and one at the end."""
    if not jit.AVAILABLE:
        return
    model = f"{sim.config.pad_dynamics.dynamic_model} pads, {sim.model.n_dofs} dofs"
    start = time.perf_counter()
    with jit.on_first_compile(lambda: log(
            f"compiling numba kernels for the track stepper ({model}): first start only, "
            "cached on disk for the next ones (about a minute of CPU)")) as compiled:
        try:
            sim.warm_up()
        except Exception:       # noqa: BLE001 - a warm-up only: the real steps report errors
            pass
    seconds = time.perf_counter() - start
    if compiled:
        log(f"compiled stepper built in {seconds:.1f} s (cached on disk from now on)")
    elif seconds > 1.0:
        log(f"compiled stepper loaded from numba's disk cache in {seconds:.1f} s")


def plan_change(sim: TrackSimulation, flat: dict, changes: dict) -> tuple:
    """What setting ``changes`` (``flat``: every parameter's value after them) does to a node
    stepping ``sim``: ``("rebuild", flat, new simulation)``, ``("load", flat, LoadCommand)`` or
    ``("settings", flat, None)``. Raises RailpadSimError (or the numerical error of a rebuild)
    for a change the node must refuse; changes nothing."""
    for group in NODE_GROUPS:           # every value valid, before anything is done
        group.from_flat(flat)
    config, integ = track_config(flat), Integration.from_flat(flat)
    il = InitialLoad.from_flat(flat)
    load_changed = any(n.startswith("load.") for n in changes)
    command = LoadCommand(il.static_N, il.amplitude_N, il.frequency_Hz)
    if (config, integ.dt_s, integ.min_steps_per_period) != \
            (sim.config, sim.dt_s, sim.min_steps_per_period):
        # the rebuilt model, under the load in force (or the new load.* values)
        return ("rebuild", flat, build(flat, command if load_changed else sim.command))
    if load_changed:
        check_load(sim, command)
    positions = transfer_positions_m(config, Publishing.from_flat(flat))
    if "publish.decay_positions" in changes and positions.size:   # none: nothing to check
        position_rows(sim.model, positions, "publish.decay_positions")
    return ("load", flat, command) if load_changed else ("settings", flat, None)


def refusal(exc: Exception, changes: dict) -> str:
    """Why a parameter change is refused, from the error :func:`plan_change` raised (a load
    command's field named as its load.* parameter)."""
    if not isinstance(exc, RailpadSimError):     # a numerical failure of the rebuild
        given = ", ".join(f"{n} = {v!r}" for n, v in changes.items())
        return (f"{given} is not allowed: the model cannot be built with it "
                f"({type(exc).__name__}: {exc})")
    reason = str(exc)
    for field, name in LOAD_PARAMS.items():      # a command's field -> its parameter
        if isinstance(exc, LoadRejected) and reason.startswith(field + " = "):
            reason = name + reason[len(field):]
    return reason


def check_load(sim: TrackSimulation, cmd: LoadCommand) -> None:
    """Raise LoadRejected, as :meth:`TrackSimulation.apply` would, for a load ``sim`` cannot
    take; changes nothing."""
    reason = check_command(cmd, sim.dt_s, sim.min_steps_per_period)
    if reason:
        raise LoadRejected(reason)
    if cmd.static_load_N != sim.command.static_load_N:
        try:
            solve_static(sim.model, cmd.static_load_N, sim.config.newton)
        except RailpadSimError as exc:
            raise LoadRejected(f"static_load_N = {cmd.static_load_N!r} is not allowed: "
                               f"{exc}") from None
