"""A vehicle pass: wheels rolling along the track over its pads, from static equilibrium.

The run starts in the static equilibrium with the wheels standing at their start positions (loads
anywhere, spread with the Hermite shapes: :func:`railpad_sim.solve.static.solve_static` with
``load_vector``), then the wheels roll per their :class:`~railpad_sim.solve.moving.SpeedProfile`
until the leading wheel reaches ``end_m``; start and end must leave ``margin_bays`` pad bays to the
rail's ends (the simply supported ends reflect waves). Pads (``pad_model``): ``nonlinear`` (every
pad follows its law, total displacement stepped), ``linearised`` (gamma k_t + i w c about the static
state at the start positions: right for a wheel that stays near its start, an approximation over a
long pass since the preloads move with the wheels) or ``none`` (the bare rail on its two end
supports: a simply supported beam). Wheels (``wheel_model``): ``force`` (the static load prescribed
at the contact point) or ``hertz`` (unsprung mass on a Hertz spring,
:mod:`railpad_sim.solve.wheels`, with roughness :mod:`railpad_sim.model.roughness`).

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

from railpad_sim.errors import ConfigError
from railpad_sim.model import budget
from railpad_sim.model.pad_dynamics import NonlinearPads
from railpad_sim.model.roughness import RandomRoughness, Smooth, combine
from railpad_sim.model.vehicle import VehicleModel
from railpad_sim.solve import nonlinear, window
from railpad_sim.solve.linear import LinearTrack, linearise
from railpad_sim.solve.loads import ConstantLoad, Load
from railpad_sim.solve.moving import MovingForces, RailPoints, WheelSet
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.stepper import make_stepper
from railpad_sim.solve.system import DynamicSystem
from railpad_sim.solve.track_config import TrackConfig
from railpad_sim.solve.vehicle_wheels import VehicleWheels, body_accelerations
from railpad_sim.solve.wheels import DEFAULT_HERTZ_CONSTANT, HertzWheels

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
    #: a vehicle above the wheels (:mod:`railpad_sim.solve.vehicle_wheels`): ``wheels`` are its
    #: wheelsets (offsets, static loads: :func:`vehicle_wheel_set`); wheel_mass_kg unused
    vehicle: VehicleModel | None = None
    #: a travelling window of this many bays (:mod:`railpad_sim.solve.window`); 0: off, the
    #: whole configured track is simulated
    window_bays: int = 0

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
        if not (isinstance(self.window_bays, int) and self.window_bays >= 0):
            raise ConfigError("--window-bays", self.window_bays, "an integer >= 0 (0: off)")
        v = self.vehicle
        if v is not None:
            if self.wheel_model != "hertz":
                raise ConfigError("--wheel-model", self.wheel_model,
                                  "hertz with a vehicle (its wheelsets ride on Hertz contacts)")
            w = self.wheels
            if w.n_wheels != v.n_wheels or not np.allclose(
                    w.offsets_m, v.wheel_offsets_m, rtol=0, atol=1e-9) or not np.allclose(
                    w.loads, v.static_wheel_loads_N(), rtol=1e-12, atol=0):
                raise ConfigError("--wheels/--load", (w.offsets_m, w.loads_N),
                                  "the vehicle's wheelset offsets and static loads "
                                  "(vehicle_pass.vehicle_wheel_set)")


def vehicle_wheel_set(vehicle: VehicleModel, start_m: float, speed) -> WheelSet:
    """The wheel set of a vehicle's wheelsets: its offsets and static wheel loads (N), the
    leading wheelset from ``start_m`` (m) at ``speed`` (a SpeedProfile)."""
    return WheelSet(tuple(float(o) for o in vehicle.wheel_offsets_m),
                    tuple(float(p) for p in vehicle.static_wheel_loads_N()), float(start_m),
                    speed)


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
    #: the track's features active in the pass (FeatureSpan: description, from_m, to_m; ()
    #: on a uniform track)
    features: tuple = ()
    #: a vehicle's bodies and bogies (``PassSpec.vehicle``): their accelerations per row
    #: (m/s^2, rad/s^2), ``[row, dof]``, and the dofs' names; ``(rows, 0)`` and () without one
    body_acceleration: np.ndarray = dataclasses.field(
        default_factory=lambda: np.zeros((0, 0)))
    body_dof_names: tuple[str, ...] = ()

    @property
    def simulated_s(self) -> float:
        return self.n_steps * self.spec.dt_s

    @property
    def real_time_ratio(self) -> float:
        """Simulated over wall time (> 1: faster than real time)."""
        return self.simulated_s / self.wall_s if self.wall_s > 0 else math.inf


#: positions closer than this (m) are the same in the plan's checks (a nanometre)
POSITION_TOL_M = 1e-9
#: fewest steps a wheel takes over one pad bay (sleeper passing resolved; the last step stays
#: within the margin)
MIN_STEPS_PER_BAY = 10


@dataclasses.dataclass(frozen=True)
class _HeldWheels(WheelSet):
    """The wheels as the steppers see them: a position past the rail's end (only in their
    look-ahead tables beyond the planned end, never at a step taken) is held at the end (m)."""

    rail_end_m: float = math.inf

    def positions(self, t_s: float) -> np.ndarray:
        return np.minimum(super().positions(t_s), self.rail_end_m)

    def positions_at(self, times_s: np.ndarray) -> np.ndarray:
        return np.minimum(super().positions_at(times_s), self.rail_end_m)


def plan(config: TrackConfig, spec: PassSpec) -> tuple[float, int]:
    """(end position of the leading wheel (m), number of steps); one-line errors if the wheels
    do not fit between the margins."""
    model = config.model()
    d = model.geometry.pad_spacing_m
    length = model.n_elements * model.geometry.element_length_m
    lo, hi = spec.margin_bays * d, length - spec.margin_bays * d
    w = spec.wheels
    if spec.vehicle is not None and w.offsets_m[-1] > hi - lo:
        raise ConfigError("--vehicle", " + ".join(spec.vehicle.names),
                          f"a vehicle (train) that fits on the track: its wheelsets span "
                          f"{w.offsets_m[-1]:g} m, the track is {length:g} m of which "
                          f"{hi - lo:g} m lie between the {spec.margin_bays}-bay margins (use a "
                          "longer track, track.bays, or fewer --margin-bays)")
    if hi <= lo:        # the margins alone leave no rail (the bounds below would invert)
        most = max(1, math.ceil((length - w.offsets_m[-1]) / (2 * d)) - 1)
        raise ConfigError("--margin-bays", spec.margin_bays,
                          f"1 to {most} bays (the track is {length:g} m, the wheels "
                          f"{w.offsets_m[-1]:g} m long: both margins and the wheels must fit)")
    last_start = w.start_m - w.offsets_m[-1]
    # (to the nanometre: a start made as margin + the last offset may round just below it)
    if not (math.isfinite(w.start_m) and last_start >= lo - POSITION_TOL_M and w.start_m < hi):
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
    budget.check("--wheels", w.n_wheels, w.n_wheels * budget.PASS_BYTES_PER_WHEEL,
                 f"the look-ahead tables of {w.n_wheels} wheels")
    vmax = float(max(w.speed.speeds_m_s))
    if vmax * spec.dt_s > d / MIN_STEPS_PER_BAY:
        raise ConfigError("--dt", spec.dt_s,
                          f"at most {d / (MIN_STEPS_PER_BAY * vmax):.3g} s at {vmax:g} m/s (the "
                          f"wheels travel at most 1/{MIN_STEPS_PER_BAY} of the {d:g} m pad "
                          "spacing a step)")
    with np.errstate(over="ignore", divide="ignore"):       # inf for a speed of 5e-324
        steps = w.speed.time_to(end - w.start_m) / spec.dt_s
    if not (math.isfinite(steps) and 1 <= math.ceil(steps - 1e-9) <= 100_000_000):
        raise ConfigError("--distance/--speed/--dt", steps,
                          f"1 to 1e8 time steps (the pass rolls {end - w.start_m:g} m in steps "
                          f"of {spec.dt_s:g} s)")
    n = int(math.ceil(steps - 1e-9))
    return end, n


class WheelPass:
    """One pass, stepped on demand: the engine of :func:`run` and of a live session
    (:mod:`railpad_sim.sweep.pass_session`). Built in the static equilibrium with the wheels at
    their start positions; :meth:`advance` steps it towards the planned end (``n_steps`` steps of
    ``spec.dt_s``), recording the wheel channels; the rail and pad state can be read between.

    Raises ConfigError for bad input, ConvergenceError/LiftOffError for the static start;
    :meth:`advance` raises StepConvergenceError when a step does not converge (the state is
    then that after the last completed step)."""

    def __init__(self, config: TrackConfig, spec: PassSpec):
        self.spec = spec
        self.end_m, self.n_steps = plan(config, spec)
        # the configured track; the simulated one is it, or a travelling window of it
        self.world = config.model()
        self.window = window.TravellingWindow(self.world, spec) if spec.window_bays else None
        model = self.model = self.world if self.window is None else self.window.model
        self.points = points = RailPoints(model) if self.window is None else self.window.points
        wheels = spec.wheels
        held = _HeldWheels(wheels.offsets_m, wheels.loads_N, wheels.start_m, wheels.speed,
                           points.length_m)
        x0 = wheels.positions(0.0)
        f0 = points.load_vector(x0, wheels.loads)
        self.hertz = spec.wheel_model == "hertz"
        n = model.n_dofs
        self.pads: NonlinearPads | None = None
        self.track: nonlinear.NonlinearTrack | None = None
        self.lin: LinearTrack | None = None
        self.offset: np.ndarray | None = None    # the static state a linearised track is about
        if spec.pad_model == "none":
            K = model.beam_stiffness_band
            u0 = cho_solve_banded((cholesky_banded(K, lower=True), True), f0)
            self.static_pad_force_N = np.full(model.n_pads, np.nan)
            system = DynamicSystem(model.mass_band, np.zeros((1, n)), K)
        else:
            static = solve_static(model, float(wheels.loads.sum()), config.newton,
                                  load_vector=f0)
            u0, self.static_pad_force_N = static.u_m, static.preload_N
            if spec.pad_model == "nonlinear":
                self.track = nonlinear.build(model, static,
                                             config.pad_dynamics.relaxation_time_s)
                system = self.track.system()
                self.pads = self.track.pads(system)
            else:
                self.lin = linearise(model, static)
                system, self.offset = self.lin.system, u0
        roughness = spec.roughness
        if isinstance(roughness, RandomRoughness):
            # components faster than 1 / (10 dt) at the top speed are not resolved: left out
            vmax = float(np.max(wheels.speed.speeds_m_s))
            roughness = roughness.limited_to(10 * spec.dt_s * vmax)
        # the track's own geometry under every wheel (a dipped joint), added to the pass's
        roughness = combine(roughness, *self.world.feature_roughness)
        self.roughness = roughness
        self.W: HertzWheels | None = None
        rough = None if isinstance(roughness, Smooth) else roughness
        if spec.vehicle is not None:
            self.W = VehicleWheels(spec.vehicle, held, points, spec.hertz_constant_N_per_m15,
                                   rough, self.offset)
        elif self.hertz:
            self.W = HertzWheels(held, points, spec.wheel_mass_kg,
                                 spec.hertz_constant_N_per_m15, rough, self.offset)
        if self.W is not None:
            system = dataclasses.replace(system, attached=self.W)
            load: Load = ConstantLoad(np.zeros(n) if self.offset is None else -f0)
        else:
            load = MovingForces(points, held, f0 if self.offset is not None else None)
        self.stepper = make_stepper(system, spec.dt_s, load,
                                    u0=None if self.offset is not None else u0,
                                    **({} if system.linear else config.stepping.kwargs()))
        self.wall_s = 0.0
        self._peak = np.full(model.n_pads, -np.inf)     # linearised pads' envelope

    # -- progress -------------------------------------------------------------------------
    @property
    def step(self) -> int:
        """Steps taken since the start (simulated time ``step * dt_s``)."""
        return self.stepper.n_steps

    @property
    def dt_s(self) -> float:
        return self.spec.dt_s

    @property
    def t_s(self) -> float:
        return self.stepper.t_s

    @property
    def finished(self) -> bool:
        """The leading wheel has reached the planned end."""
        return self.step >= self.n_steps

    def advance(self, n: int, every: int = 1, pads: bool = False) -> dict:
        """Up to ``n`` steps (fewer at the planned end); the wheel channels after every step
        whose number is a multiple of ``every``: ``{"step": (r,), "x_m", "contact_force_N",
        "wheel_displacement_m", "rail_displacement_m": (r, wheels)}``; with ``pads`` also
        ``"pad_force_N"`` and ``"pad_compression_m"`` ``(r, n_pads)``, as :meth:`pad_force_N`
        and :meth:`pad_compression_m` give them after those steps."""
        n = max(0, min(int(n), self.n_steps - self.step))
        stop = self.step + n
        first = -(-(self.step + 1) // every) * every          # next multiple of every
        steps = np.arange(first, stop + 1, every, dtype=np.int64)
        k = self.spec.wheels.n_wheels
        out: dict[str, np.ndarray] = {name: np.empty((steps.size, k)) for name in WHEEL_CHANNELS}
        out[BODY_CHANNEL] = np.empty((steps.size, self.n_body_dofs))
        if pads:
            for name in PAD_CHANNELS:
                out[name] = np.empty((steps.size, self.model.n_pads)) if self.window is None \
                    else np.full((steps.size, self.world.n_pads), np.nan)
        wall = time.perf_counter()
        # rows recorded inside stepper calls (linearised pads: every dof, for the envelope)
        most = CHUNK_STEPS if self.lin is None else LINEARISED_CHUNK_STEPS
        r0 = 0
        while self.step < stop:
            s0 = self.step
            m = min(stop - s0, most)
            if self.window is not None:         # chunks end where the window shifts
                m = self.window.steps_before_shift(s0, m, self.spec.dt_s)
            rows = steps[(steps > s0) & (steps <= s0 + m)]
            self._chunk(m, rows - s0 - 1, out, r0, pads)
            r0 += rows.size
            if self.window is not None and self.window.due(self.step, self.spec.dt_s):
                self.window.shift(self)
        self.wall_s += time.perf_counter() - wall
        out["step"] = steps
        return out

    def _chunk(self, m: int, idx: np.ndarray, out: dict, r0: int, pads: bool = False) -> None:
        """``m`` steps in one stepper call, recording the rail dofs the wheels pass over (every
        dof with linearised pads, for their envelope, or with ``pads``) and the wheels' own
        state (and with ``pads`` the nonlinear pads' forces); the channels of the steps ``idx``
        (0: the first of the m) into ``out`` rows ``r0 ..``, as :meth:`wheel_state` (and
        :meth:`pad_force_N`, :meth:`pad_compression_m`) give them."""
        wheels, points, dt, model = self.spec.wheels, self.points, self.spec.dt_s, self.model
        s0 = self.step
        if self.lin is not None:
            cols = np.arange(model.n_dofs)
        else:   # the wheels move forwards only: the rows at both ends bound every dof between
            ends = wheels.positions_at(np.array([s0, s0 + m], dtype=float) * dt)
            d_end, _ = points.rows(ends.ravel())
            cols = np.arange(int(d_end[d_end >= 0].min()), int(d_end.max()) + 1)
            if pads:
                cols = np.union1d(cols, model.pad_dofs[model.supported_pads])
        rec = slice(None) if cols.size == model.n_dofs else cols
        # linearised pads: every step (their envelope); else only the output steps' rows
        steps = None if self.lin is not None else idx
        U, V, bodies, forces = self.stepper.advance_recording(
            m, rec, bodies=self.W is not None, internal=pads and self.pads is not None,
            steps=steps)
        if self.lin is not None:
            if m > 0:
                self._peak = np.maximum(self._peak, self.lin.pad_forces_N(U.T, V.T).max(axis=1))
            U, V = U[idx], V[idx]
            bodies = None if bodies is None else bodies[idx]
        if idx.size == 0:
            return
        k = wheels.n_wheels
        x = wheels.positions_at((s0 + idx + 1) * dt)     # t0 = 0: t_s = n_steps dt_s
        d, w = points.rows(x.ravel())
        Ut = U if self.offset is None else U + self.offset
        Ur = np.repeat(Ut, k, axis=0)
        at = np.searchsorted(cols, np.maximum(d, cols[0]))      # constrained (-1): weight 0
        rail = np.sum(w * np.take_along_axis(Ur, at, axis=1), axis=1)
        r = slice(r0, r0 + idx.size)
        out["x_m"][r] = x
        out["rail_displacement_m"][r] = rail.reshape(idx.size, k)
        if self.W is not None and bodies is not None:
            out["wheel_displacement_m"][r] = bodies[:, 0]
            out["contact_force_N"][r] = self.W.force(bodies[:, 1])
            if self.spec.vehicle is not None:
                out[BODY_CHANNEL][r] = body_accelerations(self.spec.vehicle, bodies)
        else:
            out["wheel_displacement_m"][r] = out["rail_displacement_m"][r]
            out["contact_force_N"][r] = wheels.loads
        if not pads:
            return
        free = model.pad_dofs >= 0
        # the window's pads are world pads pad_columns (the whole track without a window)
        at = slice(None) if self.window is None else self.window.pad_columns
        pc = out["pad_compression_m"][r, at]
        pc[:] = 0.0
        pc[:, free] = Ut[:, np.searchsorted(cols, model.pad_dofs[free])]
        pf = out["pad_force_N"][r, at]
        if forces is not None:
            pf[:] = model.pad_clip_preload_N       # the end pads
            # the pads come first among the internal forces (then e.g. a sleeper's gap)
            pf[:, model.supported_pads] = forces[:, :model.supported_pads.size]
        elif self.lin is not None:
            pf[:] = self.lin.pad_forces_N(U.T, V.T).T
        else:
            pf[:] = np.nan

    def pad_peak_force_N(self) -> np.ndarray:
        """Every pad's peak force (N) over every step so far (NaN without pads)."""
        if self.pads is not None:
            out = self.model.pad_clip_preload_N.copy()      # the end pads
            out[self.model.supported_pads] = self.pads.peak_N
            return out if self.window is None else self.window.world_peaks(out)
        if self.lin is not None and np.isfinite(self._peak).any():
            return self._peak.copy()
        return np.full(self.model.n_pads, np.nan)

    @property
    def n_body_dofs(self) -> int:
        """The vehicle's body and bogie dofs (0 without a vehicle)."""
        v = self.spec.vehicle
        return 0 if v is None else int(v.body_dofs.size)

    # -- state now ------------------------------------------------------------------------
    @property
    def total_displacement(self) -> np.ndarray:
        """Free-dof displacement (m, rad) from the clip-preload equilibrium (pads) or the
        unloaded beam (no pads)."""
        u = self.stepper.u
        return u if self.offset is None else u + self.offset

    def wheel_state(self) -> dict:
        """Every wheel's position (m), contact force (N), wheel and rail displacement (m,
        downwards) now."""
        x = self.spec.wheels.positions(self.t_s)
        w = self.points.displacement(self.total_displacement, x)
        if self.W is not None:
            F, y = self.W.contact_force_N.copy(), self.W.y.copy()
        else:
            F, y = self.spec.wheels.loads, w
        return {"x_m": x, "contact_force_N": F, "wheel_displacement_m": y,
                "rail_displacement_m": w}

    def pad_force_N(self) -> np.ndarray:
        """Total force (N) in every pad now; NaN without pads (and, with a window, for the world
        pads outside it)."""
        if self.track is not None and self.pads is not None:
            out = self.track.pad_forces_N(self.pads)
            return out if self.window is None else self.window.world_pads(out)
        if self.lin is not None:
            return self.lin.pad_forces_N(self.stepper.u, self.stepper.v)
        return np.full(self.model.n_pads, np.nan)

    def pad_compression_m(self) -> np.ndarray:
        out = self.model.pad_displacements_m(self.total_displacement)
        return out if self.window is None else self.window.world_pads(out)

    def node_displacement_m(self) -> np.ndarray:
        """Vertical displacement (m) of every rail node now (with a window: the world's
        nodes, NaN outside it)."""
        out = self.model.node_displacements_m(self.total_displacement)
        return out if self.window is None else self.window.world_nodes(out)

    @property
    def losses_of_contact(self) -> np.ndarray:
        """Per wheel (hertz; zeros for prescribed forces)."""
        if self.W is not None:
            return self.W.losses_of_contact.copy()
        return np.zeros(self.spec.wheels.n_wheels, dtype=int)

    @property
    def pad_separations(self) -> int:
        return self.pads.separations if self.pads is not None else 0

    @property
    def newton_iterations_per_substep(self) -> float:
        st = self.stepper
        return float(getattr(st, "n_iterations", 0) / max(1, 2 * st.n_steps))


#: steps of one stepper call of :meth:`WheelPass.advance` (its rows recorded inside the call)
CHUNK_STEPS = 2000
#: the same with linearised pads, whose envelope records every dof at every step
LINEARISED_CHUNK_STEPS = 250
#: the wheel channels of :meth:`WheelPass.advance`, each ``[row, wheel]``
WHEEL_CHANNELS = ("x_m", "contact_force_N", "wheel_displacement_m", "rail_displacement_m")
#: the pad channels of :meth:`WheelPass.advance` with ``pads=True``, ``(rows, n_pads)``
PAD_CHANNELS = ("pad_force_N", "pad_compression_m")
#: the vehicle channel of :meth:`WheelPass.advance`: body and bogie accelerations
#: ``(rows, n_body_dofs)`` (m/s^2, rad/s^2; no columns without a vehicle)
BODY_CHANNEL = "body_acceleration"


def run(config: TrackConfig, spec: PassSpec,
        progress: Callable[[int, int], None] | None = None) -> PassResult:
    """Integrate the pass (a :class:`WheelPass` to its end, a row every ``output_every``
    steps); raises as :class:`WheelPass` does."""
    _, n_steps = plan(config, spec)
    rows = n_steps // spec.output_every
    k, n_pads = spec.wheels.n_wheels, config.model().n_pads
    budget.check("--output-every", spec.output_every,
                 budget.rows_bytes(rows, len(WHEEL_CHANNELS) * k + len(PAD_CHANNELS) * n_pads),
                 f"{rows} rows of {k} wheel(s) and {n_pads} pads")
    wp = WheelPass(config, spec)
    model, wheels, every = wp.world, spec.wheels, spec.output_every
    parts = []
    block = max(1, CHUNK_STEPS // every) * every        # whole rows per call
    while wp.step < rows * every:
        parts.append(wp.advance(min(block, rows * every - wp.step), every, pads=True))
        if progress:
            progress(wp.step // every, rows)
    widths = {BODY_CHANNEL: wp.n_body_dofs, **{name: model.n_pads for name in PAD_CHANNELS}}
    got = {name: np.concatenate([p[name] for p in parts]) if parts else
           np.empty((0, widths.get(name, wheels.n_wheels)))
           for name in WHEEL_CHANNELS + PAD_CHANNELS + (BODY_CHANNEL,)}
    steps = np.concatenate([p["step"] for p in parts]) if parts else np.zeros(0, dtype=int)
    t_out = steps * spec.dt_s       # t0 = 0: t_s = n_steps dt_s
    v_out = wheels.speed.speeds(t_out)
    out = {name: got[name] for name in WHEEL_CHANNELS}
    pf, pc = got["pad_force_N"], got["pad_compression_m"]
    return PassResult(
        spec=spec, time_s=t_out, speed_m_s=v_out, wheel_x_m=out["x_m"],
        contact_force_N=out["contact_force_N"], wheel_displacement_m=out["wheel_displacement_m"],
        rail_displacement_m=out["rail_displacement_m"], pad_x_m=model.pad_x_m,
        pad_force_N=pf, pad_compression_m=pc,
        pad_peak_force_N=wp.pad_peak_force_N() if rows else np.full(model.n_pads, np.nan),
        static_pad_force_N=wp.static_pad_force_N if wp.window is None else
        wp.window.world_static(wp.static_pad_force_N), losses_of_contact=wp.losses_of_contact,
        pad_separations=wp.pad_separations, pad_spacing_m=model.geometry.pad_spacing_m,
        n_steps=wp.step, newton_iterations_per_substep=wp.newton_iterations_per_substep,
        wall_s=wp.wall_s,
        roughness=getattr(wp.roughness, "describe", type(wp.roughness).__name__),
        features=model.active_features,
        body_acceleration=got[BODY_CHANNEL],
        body_dof_names=() if spec.vehicle is None else
        tuple(spec.vehicle.dof_names[i] for i in spec.vehicle.body_dofs))

