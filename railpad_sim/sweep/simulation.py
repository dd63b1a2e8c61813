"""A live track simulation: the stepper plus the load commands that drive it (ROS-free).

Holds the current load command, the static state it is linearised about and a Bathe stepper;
counts steps exactly (simulated time = ``step * dt_s``). Used by ``track_node``; usable alone.

Transitions, exactly:

- a new static load P0 re-solves the static state (Newton), re-linearises the pads and refactors
  the stepper. The rail's total displacement and velocity carry over unchanged (the dynamic
  displacement is re-expressed about the new static state, ``w_new = u0_old + w_old - u0_new``);
  the acceleration is made consistent with the new load. The load therefore steps from the old
  P0 to the new one, which starts a transient that decays to the new equilibrium.
- a new harmonic part (P1, f0) with the same P0 keeps the stepper and its factors; the new
  harmonic starts at phase zero at the current step (``load_start_step``), the acceleration is
  made consistent with it.
- with ``restart_from_rest`` every accepted command instead starts a fresh experiment: the
  track is put at rest in the static equilibrium of the command's P0 (dynamic displacement and
  velocity zero, acceleration consistent) at the current step, and the harmonic starts there at
  phase zero. The response to a command then depends on the command alone, never on what ran
  before it (a sweep's points are repeatable whatever node or order runs them), and a new P0
  needs no wait for the ringing of the load step.
- a rejected command changes nothing.

With nonlinear pads (``pad.dynamic_model: nonlinear``) the stepper integrates the total
displacement with the whole load; a new P0 only changes the load (the pads take it along their
law, no refactorisation), and ``restart_from_rest`` puts the track at rest in the new static
state with the pads relaxed there.
"""
from __future__ import annotations

import numpy as np

from railpad_sim.errors import ConfigError, LoadRejected, RailpadSimError
from railpad_sim.io.wire.command import LoadCommand  # noqa: F401  (lives with its message)
from railpad_sim.model.pad_dynamics import NonlinearPads
from railpad_sim.model.params import check_number
from railpad_sim.solve import nonlinear
from railpad_sim.solve.bathe import BatheStepper
from railpad_sim.solve.linear import LinearTrack, linearise
from railpad_sim.solve.loads import HarmonicPointLoad
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.stepper import make_stepper
from railpad_sim.solve.track_config import TrackConfig

#: largest static load |P0| and harmonic amplitude |P1| of a command (N): 10 MN, far above any
#: wheel load; a larger one overflows nothing but makes every later sample meaningless
LOAD_LIMIT_N = 1e7
#: most integration steps per period of a harmonic command: bounds the settling checks' windows
#: (memory) and the time to a decision; with dt_s = 2.5e-5 s the lowest frequency is 0.04 Hz
MAX_STEPS_PER_PERIOD = 1_000_000


#: frequencies a sweep or a receptance may ask for (Hz), before the step's own limits
FREQUENCY_RANGE_HZ = (0.01, 1e5)
#: most points (static loads x frequencies) of one sweep or receptance table
MAX_POINTS = 100_000


def frequency_range(start_Hz: float, stop_Hz: float, step_Hz: float,
                    field: str = "frequency") -> np.ndarray:
    """``start, start + step, ...`` up to ``stop`` (included), Hz; ConfigError naming
    ``field`` unless ``0 < start <= stop`` and at most :data:`MAX_POINTS` values (counted
    before anything is allocated)."""
    n = (stop_Hz - start_Hz) / step_Hz if step_Hz > 0 else float("inf")
    if not (0 < start_Hz <= stop_Hz and n < MAX_POINTS):
        raise ConfigError(field, f"{start_Hz:g}:{stop_Hz:g}:{step_Hz:g}",
                          f"0 < start <= stop and at most {MAX_POINTS} frequencies")
    return start_Hz + step_Hz * np.arange(int(np.floor(n + 1e-9)) + 1)


def frequency_limits_Hz(dt_s: float, min_steps_per_period: int) -> tuple[float, float]:
    """Lowest and highest harmonic frequency (Hz) a command may ask for at the step ``dt_s``:
    from :data:`MAX_STEPS_PER_PERIOD` down to ``min_steps_per_period`` steps per period."""
    return 1.0 / (MAX_STEPS_PER_PERIOD * dt_s), 1.0 / (min_steps_per_period * dt_s)


def check_command(cmd: LoadCommand, dt_s: float, min_steps_per_period: int) -> str | None:
    """Reason to reject a command before any solve, or None: P0 and P1 finite and within
    +-:data:`LOAD_LIMIT_N`, f0 0 (no harmonic part) or within :func:`frequency_limits_Hz`."""
    try:
        for name in ("static_load_N", "amplitude_N"):
            check_number(name, getattr(cmd, name), low=-LOAD_LIMIT_N, high=LOAD_LIMIT_N)
        f = check_number("frequency_Hz", cmd.frequency_Hz, low=0.0)
    except ConfigError as exc:
        return str(exc)
    low, high = frequency_limits_Hz(dt_s, min_steps_per_period)
    if f > 0 and not low <= f <= high:
        return (f"frequency_Hz = {cmd.frequency_Hz!r} is not allowed: 0 (no harmonic part) or "
                f"from {low:g} to {high:g} Hz, as the step dt_s = {dt_s:g} s needs "
                f"{min_steps_per_period} to {MAX_STEPS_PER_PERIOD} steps per period")
    return None


def position_rows(model, x_from_load_m, field: str = "transfer positions") -> tuple:
    """``(dofs, rows)``: the free dofs the rail displacement at ``x_from_load_m`` (m from the
    load point) depends on, and the rows ``(positions, n_dofs)`` giving it from a free-dof
    vector (:meth:`~railpad_sim.model.track.TrackModel.displacement_operator`). ConfigError naming
    ``field`` for a position off the rail."""
    x = np.atleast_1d(np.asarray(x_from_load_m, dtype=float))
    left, right = model.load_x_m, float(model.node_x_m[-1]) - model.load_x_m
    if not (np.all(np.isfinite(x)) and x.min() >= -left - 1e-9 and x.max() <= right + 1e-9):
        raise ConfigError(field, f"{x.min():g} to {x.max():g} m from the load",
                          f"positions on the rail: from {-left:g} to {right:g} m from the "
                          "load (a longer track, or the load further from the end)")
    rows = model.displacement_operator(model.load_x_m + np.clip(x, -left, right))
    return np.flatnonzero(np.any(rows != 0.0, axis=0)), rows


class TrackSimulation:
    """Stepper, static state and load command of one live track.

    ``config.pad_dynamics.dynamic_model`` selects the pads: ``linearised`` (the paper's model:
    the dynamic displacement about the static state of P0) or ``nonlinear`` (every pad follows
    its law; the stepper's state is the total displacement and P0 is part of the load, so a new
    P0 needs no new static state unless the track restarts from rest).
    """

    def __init__(self, config: TrackConfig, dt_s: float, min_steps_per_period: int = 20,
                 gamma: float = 0.5, command: LoadCommand = LoadCommand(),
                 restart_from_rest: bool = False):
        self.config, self.dt_s, self.gamma = config, float(dt_s), gamma
        self.restart_from_rest = bool(restart_from_rest)
        self.min_steps_per_period = int(min_steps_per_period)
        self.model = config.model()
        self.nonlinear = config.nonlinear_pads
        self.step = 0
        self.n_refactorizations = 0
        reason = check_command(command, self.dt_s, self.min_steps_per_period)
        if reason:
            raise LoadRejected(reason)
        self.command = command
        self.linear = self._linearise(command.static_load_N)
        self.load_start_step = 0
        self.stepper = self._new_stepper(self.linear, None, None)
        self.transfer_x_m = np.empty(0)      # positions recorded besides the load point
        self.transfer_m: np.ndarray | None = None    # (steps, positions) of the last advance
        self._record: int | np.ndarray = self.model.load_dof
        self._ops = np.empty((0, 0))

    def record_at(self, x_from_load_m, field: str = "transfer positions") -> None:
        """From now on every :meth:`advance` also records the total rail displacement (m) at
        these positions (m from the load point, along the rail; empty: none) into
        :attr:`transfer_m`, ``(steps, positions)``, by the elements' shape functions. A
        position off the rail is a ConfigError naming ``field`` and the rail's extent
        (:func:`position_rows`); nothing changes then."""
        x = np.atleast_1d(np.asarray(x_from_load_m, dtype=float))
        if x.size == 0:
            self.transfer_x_m, self._record = x, self.model.load_dof
            return
        cols, self._full_ops = position_rows(self.model, x, field)
        self._ops = np.ascontiguousarray(self._full_ops[:, cols].T)
        self.transfer_x_m = x
        self._record = np.concatenate([[self.model.load_dof], cols]).astype(np.int64)

    # -- building blocks ------------------------------------------------------------------
    def _linearise(self, static_load_N: float) -> LinearTrack:
        """The static state of P0 and the track linearised there (the nonlinear model uses the
        static state to start from rest)."""
        try:
            return linearise(self.model, solve_static(self.model, static_load_N,
                                                      self.config.newton))
        except RailpadSimError as exc:
            raise LoadRejected(f"static_load_N = {static_load_N!r} is not allowed: {exc}") from None

    def _force(self, linear: LinearTrack, cmd: LoadCommand, start_step: int):
        return HarmonicPointLoad(self.model.n_dofs, self.model.load_dof, cmd.amplitude_N,
                                 cmd.frequency_Hz, start_step * self.dt_s,
                                 static_N=cmd.static_load_N if self.nonlinear else 0.0)

    def _new_stepper(self, linear: LinearTrack, w, v) -> BatheStepper:
        """A stepper at the current step from dynamic displacement ``w`` and velocity ``v``
        about ``linear``'s static state (None: at rest there)."""
        self.n_refactorizations += 1
        force = self._force(linear, self.command, self.load_start_step)
        if not self.nonlinear:
            return make_stepper(linear.system_at(self.command.frequency_Hz), self.dt_s, force,
                                u0=w, v0=v, t0_s=self.t_s,
                                gamma=self.gamma)
        self.track = nonlinear.build(self.model, linear.static,
                                     self.config.pad_dynamics.relaxation_time_s)
        u0 = linear.static.u_m if w is None else linear.static.u_m + w
        return make_stepper(self.track.system(self.command.frequency_Hz), self.dt_s, force,
                            u0=u0, v0=v, t0_s=self.t_s, gamma=self.gamma,
                            **self.config.stepping.kwargs())

    # -- public -----------------------------------------------------------------------------
    @property
    def t_s(self) -> float:
        """Simulated time (s), exactly ``step * dt_s``."""
        return self.step * self.dt_s

    def apply(self, cmd: LoadCommand) -> bool:
        """Apply a load command; returns True if the stepper was refactored (linearised pads, a
        new P0). A new P0 always solves its static state (the state a restart or reset goes
        to); with nonlinear pads the stepper keeps running and only its load changes.

        Raises LoadRejected (nothing changed) for a command it cannot carry out.
        """
        reason = check_command(cmd, self.dt_s, self.min_steps_per_period)
        if reason:
            raise LoadRejected(reason)
        new_p0 = cmd.static_load_N != self.command.static_load_N
        # absorbing ends are tuned to the load's frequency: a new one needs a new system
        retune = self.model.absorbing and cmd.frequency_Hz != self.command.frequency_Hz
        linear = self._linearise(cmd.static_load_N) if new_p0 else self.linear
        old, self.linear = self.linear, linear
        self.command, self.load_start_step = cmd, self.step
        if retune and self.nonlinear:
            st = self.stepper
            u, v = (linear.static.u_m.copy(), None) if self.restart_from_rest else (st.u, st.v)
            self.stepper = self._new_stepper(linear, u - linear.static.u_m, v)
            return True
        if (new_p0 or retune) and not self.nonlinear:
            w = v = None
            if not self.restart_from_rest:
                w, v = old.static.u_m + self.stepper.u - linear.static.u_m, self.stepper.v
            self.stepper = self._new_stepper(linear, w, v)
            return True
        st = self.stepper
        if self.restart_from_rest:
            st.u = linear.static.u_m.copy() if self.nonlinear else np.zeros_like(st.u)
            st.v = np.zeros_like(st.v)
        st.force = self._force(linear, cmd, self.step)
        if self.nonlinear and self.restart_from_rest:
            st.restart_internal()
        else:
            st.a = st.consistent_acceleration(st.force(self.t_s))
        return False

    def reset(self) -> None:
        """Back to the static equilibrium of the current load, at time zero."""
        self.step = 0
        self.load_start_step = 0
        self.stepper = self._new_stepper(self.linear, None, None)

    def advance(self, n: int) -> np.ndarray:
        """Take ``n`` steps; the total load-point displacement (m) after each.

        Raises :class:`~railpad_sim.solve.bathe.StepConvergenceError` if a nonlinear step fails; the
        state is then that after the last completed step.
        """
        dof = self.model.load_dof
        before = self.stepper.n_steps
        try:
            w = self.stepper.advance(n, record_dofs=self._record)
            assert w is not None        # recorded: record_dofs given
        finally:
            self.step += self.stepper.n_steps - before
        if self.transfer_x_m.size:
            y = w[:, 1:] @ self._ops
            self.transfer_m = y if self.nonlinear else y + self._full_ops @ self.linear.static.u_m
            w = w[:, 0]
        return w if self.nonlinear else w + self.linear.static.u_m[dof]

    def warm_up(self) -> None:
        """Compile (or load from numba's disk cache) the kernels this track's stepper runs, by
        two steps of a throwaway simulation of the same configuration and command: this one is
        left as it is. The compiled band stepper has a kernel per band shape (absorbing ends,
        ballast); a first advance would otherwise compile it, for seconds or, cold and under
        load, a minute."""
        spare = TrackSimulation(self.config, self.dt_s, self.min_steps_per_period, self.gamma,
                                self.command, self.restart_from_rest)
        if self.transfer_x_m.size:
            spare.record_at(self.transfer_x_m)
        spare.advance(2)

    def total_displacement(self) -> np.ndarray:
        """Total free-dof displacement (m, rad) from the clip-preload equilibrium."""
        return self.stepper.u if self.nonlinear else self.linear.static.u_m + self.stepper.u

    def node_displacement_m(self) -> np.ndarray:
        """Total vertical displacement (m) of every rail node, static plus dynamic."""
        return self.model.node_displacements_m(self.total_displacement())

    def pad_force_N(self) -> np.ndarray:
        """Total force (N) in every pad: linearised, preload plus gamma k_t w + c w'; nonlinear,
        from the pad law itself (0 where separated)."""
        if self.nonlinear:
            return self.track.pad_forces_N(self.track.pads(self.stepper.system))
        return self.linear.pad_forces_N(self.stepper.u, self.stepper.v)

    @property
    def pads(self) -> NonlinearPads | None:
        """The nonlinear pads' state (separations, extremes), None when linearised."""
        return self.track.pads(self.stepper.system) if self.nonlinear else None
