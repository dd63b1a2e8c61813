"""Time histories of the track under a load history: load-point displacement and pad forces.

The load acts at the load point (``track.load_offset_m`` from the middle pad). The run starts at
rest in the static state of ``initial_load_N`` (pads relaxed there) and the load then follows
``P(t) = initial_load_N + history(t)``. With linearised pads the dynamic displacement about that
static state is driven by ``history(t)``; with nonlinear pads the whole load drives the total
displacement and every pad follows its law.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from railpad_sim.model import budget
from railpad_sim.model.pad_dynamics import NonlinearPads
from railpad_sim.solve import nonlinear
from railpad_sim.solve.linear import linearise
from railpad_sim.solve.loads import Harmonic, PointLoad, Ramp, Step
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.stepper import make_stepper
from railpad_sim.solve.track_config import TrackConfig

HISTORIES = ("step", "ramp", "harmonic")


@dataclasses.dataclass(frozen=True)
class LoadHistory:
    """``kind``: step (to ``load_N`` at t = 0), ramp (to ``load_N`` over ``ramp_s``) or harmonic
    (``load_N`` constant plus ``amplitude_N sin(2 pi frequency_Hz t)``); from ``initial_load_N``
    (N, the static load the run starts at rest under)."""

    kind: str
    load_N: float
    initial_load_N: float = 0.0
    ramp_s: float = 0.01
    amplitude_N: float = 0.0
    frequency_Hz: float = 0.0

    def __post_init__(self):
        if self.kind not in HISTORIES:
            raise ValueError(f"kind = {self.kind!r} is not allowed: one of {', '.join(HISTORIES)}")
        for name in ("load_N", "initial_load_N", "ramp_s", "amplitude_N", "frequency_Hz"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name} = {getattr(self, name)!r} is not allowed: finite")
        if self.ramp_s <= 0:
            raise ValueError(f"ramp_s = {self.ramp_s!r} is not allowed: > 0")
        if self.frequency_Hz < 0:
            raise ValueError(f"frequency_Hz = {self.frequency_Hz!r} is not allowed: >= 0")

    def change(self) -> Callable[[float], float]:
        """The load's change from ``initial_load_N`` (N) as a function of t (s)."""
        d = self.load_N - self.initial_load_N
        if self.kind == "step":
            return Step(d)
        if self.kind == "ramp":
            return Ramp(d, self.ramp_s)
        harmonic = Harmonic(self.amplitude_N, self.frequency_Hz)
        return lambda t: d + float(harmonic(t))


@dataclasses.dataclass(frozen=True)
class TimeHistory:
    """Samples every ``output_every`` steps: time (s), load (N), load-point displacement (m),
    every pad's total force (N, ``pad_force_N[sample, pad]``), pads separated at each sample."""

    dynamic_model: str
    time_s: np.ndarray
    load_N: np.ndarray
    load_point_displacement_m: np.ndarray
    pad_x_m: np.ndarray             # pad positions from the load point (m)
    pad_force_N: np.ndarray
    separated_pads: np.ndarray
    static_pad_force_N: np.ndarray  # the static state under the final load, for reference
    static_displacement_m: float
    separations: int                # contact -> separated events over the run (nonlinear)
    newton_iterations_per_substep: float
    extrapolation: str | None
    #: the track's features (:class:`railpad_sim.model.features.FeatureSpan`; () uniform)
    features: tuple = ()


def run(config: TrackConfig, history: LoadHistory, duration_s: float, dt_s: float,
        output_every: int = 1, progress: Callable[[int, int], None] | None = None
        ) -> TimeHistory:
    """Integrate ``duration_s`` (s) at step ``dt_s`` (s); raises StepConvergenceError when a
    nonlinear step does not converge, ConvergenceError/LiftOffError for a static state."""
    for name, value in (("duration_s", duration_s), ("dt_s", dt_s)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name} = {value!r} is not allowed: a finite number > 0")
    n = int(round(duration_s / dt_s))
    if n < 1 or n > 100_000_000:
        raise ValueError(f"duration_s / dt_s = {duration_s / dt_s:g} steps is not allowed: "
                         "1 to 1e8 steps")
    if not 1 <= output_every <= n:
        raise ValueError(f"output_every = {output_every!r} is not allowed: 1 to {n} steps")
    model = config.model()
    rows = n // output_every
    budget.check("output_every", output_every, budget.rows_bytes(rows, model.n_pads + 4),
                 f"{rows} rows of {model.n_pads} pad forces")
    start = solve_static(model, history.initial_load_N, config.newton)
    final = solve_static(model, history.load_N, config.newton)
    change = history.change()
    dof = model.load_dof
    pads: NonlinearPads | None
    if config.nonlinear_pads:
        track = nonlinear.build(model, start, config.pad_dynamics.relaxation_time_s)
        system = track.system(history.frequency_Hz)
        p0 = history.initial_load_N
        stepper = make_stepper(system, dt_s, PointLoad(model.n_dofs, dof, lambda t: p0 + change(t)),
                               u0=start.u_m, **config.stepping.kwargs())
        pads = nl_pads = track.pads(system)

        def forces():
            return track.pad_forces_N(nl_pads)

        def total(u):
            return u
    else:
        lin = linearise(model, start)
        stepper = make_stepper(lin.system_at(history.frequency_Hz), dt_s,
                               PointLoad(model.n_dofs, dof, change))
        pads = None

        def forces():
            return lin.pad_forces_N(stepper.u, stepper.v)

        def total(u):
            return u + start.u_m[dof]
    t = np.empty(rows)
    disp = np.empty(rows)
    pf = np.empty((rows, model.n_pads))
    sep = np.zeros(rows, dtype=int)
    for r in range(rows):
        y = stepper.advance(output_every, record_dofs=dof)
        assert y is not None            # recorded: record_dofs given
        t[r] = stepper.t_s
        disp[r] = total(y[-1])
        pf[r] = forces()
        if pads is not None:
            sep[r] = pads.separated
        if progress:
            progress(r + 1, rows)
    load = np.array([history.initial_load_N + change(ti) for ti in t])
    iters = getattr(stepper, "n_iterations", 0) / max(1, 2 * stepper.n_steps)
    return TimeHistory(
        dynamic_model=config.pad_dynamics.dynamic_model, time_s=t, load_N=load,
        load_point_displacement_m=disp, pad_x_m=model.pad_x_m - model.load_x_m, pad_force_N=pf,
        separated_pads=sep, static_pad_force_N=final.preload_N,
        static_displacement_m=float(final.u_m[dof]),
        separations=pads.separations if pads is not None else 0,
        newton_iterations_per_substep=float(iters),
        extrapolation=pads.extrapolation() if pads is not None else None)
