"""A vehicle pass: wheels rolling along the track over its pads, from static equilibrium.

The run starts in the static equilibrium with the wheels standing at their start positions
(loads anywhere, spread with the Hermite shapes: :func:`railpad_sim.static.solve_static` with
``load_vector``), then the wheels roll per their :class:`~railpad_sim.moving.SpeedProfile` until
the leading wheel reaches ``end_m``; start and end must leave ``margin_bays`` pad bays to the
rail's ends (the simply supported ends reflect waves). Pads (``pad_model``): ``nonlinear``
(every pad follows its law, total displacement stepped), ``linearised`` (gamma k_t + i w c about
the static state at the start positions: right for a wheel that stays near its start, an
approximation over a long pass since the preloads move with the wheels) or ``none`` (the bare
rail on its two end supports: a simply supported beam). Wheels (``wheel_model``): ``force``
(the static load prescribed at the contact point) or ``hertz`` (unsprung mass on a Hertz spring,
:mod:`railpad_sim.wheels`, with roughness :mod:`railpad_sim.roughness`).

Outputs every ``output_every`` steps (:class:`PassResult`): contact force, wheel and rail
displacement under every wheel, every pad's force and compression; the envelope of each pad's
peak force is taken over every step, not only the output rows (nonlinear pads: their own
``peak_N``; linearised: from ``u, v`` recorded at every step).
"""
from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable

import numpy as np
from scipy.linalg import cho_solve_banded, cholesky_banded

from . import nonlinear
from .config import TrackConfig
from .errors import ConfigError
from .linear import linearise
from .loads import ConstantLoad, Load
from .moving import MovingForces, RailPoints, WheelSet
from .pad_dynamics import NonlinearPads
from .roughness import RandomRoughness, Smooth
from .static import solve_static
from .stepper import make_stepper
from .system import DynamicSystem
from .wheels import DEFAULT_HERTZ_CONSTANT, HertzWheels

PAD_MODELS = ("linearised", "nonlinear", "none")
WHEEL_MODELS = ("force", "hertz")


@dataclasses.dataclass(frozen=True)
class PassSpec:
    """What rolls and how: see the module docstring. Units: m, s, kg, N, N/m^1.5."""

    wheels: WheelSet
    pad_model: str = "nonlinear"
    wheel_model: str = "hertz"
    wheel_mass_kg: float = 600.0
    hertz_constant_N_per_m15: float = DEFAULT_HERTZ_CONSTANT
    roughness: object = Smooth()
    end_m: float | None = None      # leading wheel's last position (default: as far as allowed)
    margin_bays: int = 10
    dt_s: float = 2.5e-5
    output_every: int = 1

    def __post_init__(self):
        if self.pad_model not in PAD_MODELS:
            raise ConfigError("--pad-model", self.pad_model, "one of " + ", ".join(PAD_MODELS))
        if self.wheel_model not in WHEEL_MODELS:
            raise ConfigError("--wheel-model", self.wheel_model,
                              "one of " + ", ".join(WHEEL_MODELS))
        for name, value in (("--wheel-mass", self.wheel_mass_kg), ("--dt", self.dt_s),
                            ("--hertz-constant", self.hertz_constant_N_per_m15)):
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(name, value, "a finite number > 0")
        if not (isinstance(self.margin_bays, int) and self.margin_bays >= 1):
            raise ConfigError("--margin-bays", self.margin_bays, "an integer >= 1")
        if not (isinstance(self.output_every, int) and self.output_every >= 1):
            raise ConfigError("--output-every", self.output_every, "an integer >= 1 (steps)")


@dataclasses.dataclass(frozen=True)
class PassResult:
    """Samples (rows) of a pass; per-wheel arrays are ``[row, wheel]``, per-pad ``[row, pad]``."""

    spec: PassSpec
    time_s: np.ndarray
    speed_m_s: np.ndarray
    wheel_x_m: np.ndarray               # wheel positions from the rail's left end (m)
    contact_force_N: np.ndarray
    wheel_displacement_m: np.ndarray    # downwards (hertz: the wheel's own dof; force: = rail)
    rail_displacement_m: np.ndarray     # rail under each wheel, downwards (m)
    pad_x_m: np.ndarray
    pad_force_N: np.ndarray             # total pad force (N); NaN without pads
    pad_compression_m: np.ndarray       # from the clip-preload equilibrium (m)
    pad_peak_force_N: np.ndarray        # envelope over the samples, per pad
    static_pad_force_N: np.ndarray      # at the start positions
    losses_of_contact: np.ndarray       # per wheel (hertz)
    pad_separations: int
    pad_spacing_m: float
    n_steps: int
    newton_iterations_per_substep: float
    wall_s: float
    roughness: str

    @property
    def simulated_s(self) -> float:
        return self.n_steps * self.spec.dt_s

    @property
    def real_time_ratio(self) -> float:
        """Simulated over wall time (> 1: faster than real time)."""
        return self.simulated_s / self.wall_s if self.wall_s > 0 else math.inf


def plan(config: TrackConfig, spec: PassSpec) -> tuple[float, int]:
    """(end position of the leading wheel (m), number of steps); one-line errors if the wheels
    do not fit between the margins."""
    model = config.model()
    d = model.geometry.pad_spacing_m
    length = model.n_elements * model.geometry.element_length_m
    lo, hi = spec.margin_bays * d, length - spec.margin_bays * d
    w = spec.wheels
    last_start = w.start_m - w.offsets_m[-1]
    if not (math.isfinite(w.start_m) and last_start >= lo and w.start_m < hi):
        raise ConfigError("--wheels/--start", (w.start_m, w.offsets_m[-1]),
                          f"every wheel between {lo:g} and {hi:g} m from the rail's left end at "
                          f"the start (the last wheel is {w.offsets_m[-1]:g} m behind the "
                          f"first; the track is {length:g} m, {spec.margin_bays} bays kept free "
                          "at each end)")
    end = hi if spec.end_m is None else float(spec.end_m)
    if not (math.isfinite(end) and w.start_m < end <= hi):
        raise ConfigError("--distance", end - w.start_m,
                          f"> 0 and at most {hi - w.start_m:g} m (the leading wheel stops "
                          f"{spec.margin_bays} bays before the rail's end)")
    n = int(math.ceil(w.speed.time_to(end - w.start_m) / spec.dt_s - 1e-9))
    if not 1 <= n <= 100_000_000:
        raise ConfigError("--distance/--dt", n, "1 to 1e8 time steps")
    return end, n


def run(config: TrackConfig, spec: PassSpec,
        progress: Callable[[int, int], None] | None = None) -> PassResult:
    """Integrate the pass; raises ConfigError for bad input, StepConvergenceError when a step
    does not converge, ConvergenceError/LiftOffError for the static start."""
    _, n_steps = plan(config, spec)
    model = config.model()
    points = RailPoints(model)
    wheels = spec.wheels
    x0 = wheels.positions(0.0)
    f0 = points.load_vector(x0, wheels.loads)
    hertz = spec.wheel_model == "hertz"
    n = model.n_dofs
    pads: NonlinearPads | None = None
    offset = None                       # the static displacement a linearised track is about
    if spec.pad_model == "none":
        K = model.beam_stiffness_band
        u0 = cho_solve_banded((cholesky_banded(K, lower=True), True), f0)
        static_pad = np.full(model.n_pads, np.nan)
        system = DynamicSystem(model.mass_band, np.zeros((1, n)), K)
    else:
        static = solve_static(model, float(wheels.loads.sum()), config.newton, load_vector=f0)
        u0, static_pad = static.u_m, static.preload_N
        if spec.pad_model == "nonlinear":
            track = nonlinear.build(model, static, config.pad_dynamics.relaxation_time_s)
            system = track.system()
            pads = track.pads(system)
        else:
            lin = linearise(model, static)
            system, offset = lin.system, u0
    roughness = spec.roughness
    if isinstance(roughness, RandomRoughness):
        # components faster than 1 / (10 dt) at the top speed are not resolved: left out
        vmax = float(np.max(wheels.speed.speeds_m_s))
        roughness = roughness.limited_to(10 * spec.dt_s * vmax)
    W = None
    if hertz:
        W = HertzWheels(wheels, points, spec.wheel_mass_kg, spec.hertz_constant_N_per_m15,
                        None if isinstance(roughness, Smooth) else roughness, offset)
        system = dataclasses.replace(system, attached=W)
        load: Load = ConstantLoad(np.zeros(n) if offset is None else -f0)
    else:
        load = MovingForces(points, wheels, f0 if offset is not None else None)
    stepper = make_stepper(system, spec.dt_s, load, u0=None if offset is not None else u0,
                           **({} if system.linear else config.stepping.kwargs()))
    k = wheels.n_wheels
    rows = n_steps // spec.output_every
    out = {name: np.empty((rows, k)) for name in ("x", "F", "y", "w")}
    t_out, v_out = np.empty(rows), np.empty(rows)
    pf = np.full((rows, model.n_pads), np.nan)
    pc = np.empty((rows, model.n_pads))
    peak = np.full(model.n_pads, -np.inf)
    wall = time.perf_counter()
    # the rows' times, speeds and wheel positions, and the rail rows under the wheels, at once
    t_out[:] = (np.arange(1, rows + 1) * spec.output_every) * spec.dt_s
    v_out[:] = wheels.speed.speeds(t_out)
    out["x"][:] = wheels.positions_at(t_out)
    dofs, weights = points.rows(out["x"].reshape(-1))
    dofs, weights = dofs.reshape(rows, k, -1), weights.reshape(rows, k, -1)
    for r in range(rows):
        if pads is None and offset is not None:     # linearised: the envelope at every step
            U, V = stepper.advance_with_rates(spec.output_every, slice(None))
            peak = np.maximum(peak, lin.pad_forces_N(U.T, V.T).max(axis=1))
        else:
            stepper.advance(spec.output_every)
        u = stepper.u if offset is None else stepper.u + offset
        w_rail = np.sum(weights[r] * u[np.maximum(dofs[r], 0)], axis=1)   # points.displacement
        out["w"][r] = w_rail
        if W is not None:
            out["F"][r], out["y"][r] = W.contact_force_N, W.y
        else:
            out["F"][r], out["y"][r] = wheels.loads, w_rail
        pc[r] = model.pad_displacements_m(u)
        if pads is not None:
            pf[r] = track.pad_forces_N(pads)
        elif offset is not None:
            pf[r] = lin.pad_forces_N(stepper.u, stepper.v)
        if progress:
            progress(r + 1, rows)
    wall = time.perf_counter() - wall
    iters = getattr(stepper, "n_iterations", 0) / max(1, 2 * stepper.n_steps)
    return PassResult(
        spec=spec, time_s=t_out, speed_m_s=v_out, wheel_x_m=out["x"], contact_force_N=out["F"],
        wheel_displacement_m=out["y"], rail_displacement_m=out["w"], pad_x_m=model.pad_x_m,
        pad_force_N=pf, pad_compression_m=pc,
        pad_peak_force_N=_envelope(model, pads, peak, pf, rows),
        static_pad_force_N=static_pad,
        losses_of_contact=W.losses_of_contact.copy() if W is not None else np.zeros(k, dtype=int),
        pad_separations=pads.separations if pads is not None else 0,
        pad_spacing_m=model.geometry.pad_spacing_m, n_steps=stepper.n_steps,
        newton_iterations_per_substep=float(iters), wall_s=wall,
        roughness=getattr(roughness, "describe", type(roughness).__name__))


def _envelope(model, pads, peak, pf, rows) -> np.ndarray:
    """Every pad's peak force (N) over every step of the pass (NaN without pads or steps)."""
    if not rows or pads is None and not np.isfinite(peak).any():
        return np.full(model.n_pads, np.nan)
    if pads is None:
        return peak
    out = np.full(model.n_pads, model.pad.clip_preload_N)    # the end pads, as pad_forces_N
    out[model.supported_pads] = pads.peak_N
    return out
