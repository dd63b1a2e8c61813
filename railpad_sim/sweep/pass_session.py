"""A live wheel pass, as a track node runs it (ROS-free): command checks, batching, status.

A :class:`~railpad_sim.io.wire.wheels.WheelCommand` (static wheel load, speed, start) and the
``wheel.*`` parameters (:class:`WheelParams`) make a
:class:`~railpad_sim.solve.vehicle_pass.PassSpec`
on the node's track (its pad model, its ``integration.dt_s``); :class:`PassSession` steps that
pass (:class:`~railpad_sim.solve.vehicle_pass.WheelPass`, the same engine as ``railpad-sim pass``)
a piece at a time, gathers the wheel channels of every step into
:class:`~railpad_sim.io.wire.wheels.WheelSamples` batches, ends when the leading wheel reaches the
planned end (``wheel.margin_bays`` before the rail's end, or ``wheel.distance_m`` on) and keeps
what the node's status reports: state, position, running peak and RMS of the contact force,
losses of contact.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from railpad_sim.errors import ConfigError, LoadRejected, RailpadSimError
from railpad_sim.io.vehicle_file import load_vehicle
from railpad_sim.io.wire.wheels import WheelCommand, WheelSamples
from railpad_sim.model.params import ParamGroup, check_number, param
from railpad_sim.model.roughness import parse
from railpad_sim.model.vehicle import Vehicle, VehicleModel, assemble
from railpad_sim.solve.moving import SpeedProfile, WheelSet
from railpad_sim.solve.track_config import TrackConfig
from railpad_sim.solve.vehicle_pass import (
    WHEEL_CHANNELS,
    PassSpec,
    WheelPass,
    plan,
    vehicle_wheel_set,
)
from railpad_sim.solve.wheels import hertz_constant

#: the wheel command's bounds: a static wheel load from 1 N (a wheel that carries nothing has
#: no contact force to report) to 1 MN (five times the heaviest axle load), a speed from
#: 0.1 m/s (a 50 m pass in under 2e7 steps of 25 us) to 150 m/s (540 km/h)
WHEEL_LOAD_RANGE_N = (1.0, 1e6)
SPEED_RANGE_M_S = (0.1, 150.0)
#: lowest Hertz constant given explicitly (N/m^1.5): 1000 times softer than steel on steel
MIN_HERTZ_CONSTANT = 1e8

#: status keys of a node that has run a pass, in order
STATUS_KEYS = ("wheel_pass", "wheel_pass_id", "wheel_pass_step", "wheel_pass_steps",
               "wheel_pass_time_s", "wheel_x_m", "wheel_contact_force_N",
               "wheel_peak_contact_force_N", "wheel_rms_contact_force_N",
               "wheel_dynamic_amplification", "wheel_losses_of_contact", "wheel_pass_end")


@dataclasses.dataclass(frozen=True)
class WheelParams(ParamGroup):
    """``wheel.*``: everything of a pass but load, speed and start (those come per command)."""

    section = "wheel"
    model: str = param("hertz", "wheel model: hertz (unsprung mass on a Hertz contact spring, "
                       "loss of contact allowed) or force (the static load prescribed)",
                       choices=("hertz", "force"))
    mass_kg: float = param(600.0, "unsprung mass per wheel (kg), hertz only", low=1.0,
                           high=1e5)
    radius_m: float = param(0.46, "wheel rolling radius (m): the Hertz constant's default and "
                            "a wheel flat's repeat distance", low=0.1, high=2.0)
    hertz_constant_N_per_m15: float = param(
        0.0, "C_H of F = C_H delta^1.5 (N/m^1.5); 0 = Hertz theory for wheel.radius_m on a "
        "60E1 head", low=0.0, high=1e14)
    count: int = param(1, "wheels on the rail, one behind the other", low=1, high=8)
    axle_spacing_m: float = param(2.5, "distance between consecutive wheels (m)", low=0.1,
                                  high=30.0)
    distance_m: float = param(0.0, "distance the wheels roll (m); 0 = until the leading wheel "
                              "is wheel.margin_bays from the rail's far end", low=0.0,
                              high=1e5)
    margin_bays: int = param(10, "pad bays kept free at each end of the rail (the simply "
                             "supported ends reflect)", low=1, high=1000)
    window_bays: int = param(0, "a travelling window of this many bays (even, >= 10; nonlinear "
                             "pads): the pass simulates only the track around the wheels, as "
                             "railpad-sim pass --window-bays; 0 = the whole track", low=0,
                             high=10000)
    roughness: str = param("none", "rail roughness under the wheels, as railpad-sim pass "
                           "--roughness", text="none | sine:WAVELENGTH_M:AMPLITUDE_M | "
                           "dip:DEPTH_M:LENGTH_M:POSITION_M | flat:DEPTH_M:LENGTH_M:POSITION_M"
                           "[:WHEEL] | random:iso3095|SPECTRUM.csv[:SEED[:OFFSET_DB]]")
    vehicle: str = param("none", "a vehicle above the wheels: none (independent wheels: "
                         "wheel.count, axle_spacing_m, mass_kg, the command's load) or a library "
                         "vehicle or vehicle file (railpad-sim vehicle), whose wheelsets, masses "
                         "and static loads (gravity through its suspension) replace those and "
                         "the command's load", text="none | a library vehicle "
                         "(manchester_passenger, ...) | a vehicle file (YAML)")

    def __post_init__(self):
        super().__post_init__()
        if self.vehicle != "none":
            self.vehicle_files()        # a bad vehicle is an error now, as the roughness
            if self.model != "hertz":
                raise ConfigError(self.qualified("model"), self.model,
                                  "hertz with a wheel.vehicle (its wheelsets ride on Hertz "
                                  "contacts)")
        if self.hertz_constant_N_per_m15 != 0:
            check_number(self.qualified("hertz_constant_N_per_m15"),
                         self.hertz_constant_N_per_m15, low=MIN_HERTZ_CONSTANT, high=1e14)
        self.roughness_profile()        # a bad spec is an error now, not at the first command

    def roughness_profile(self):
        try:
            return parse(self.roughness, self.radius_m)
        except ConfigError as exc:
            field = exc.field.replace("--roughness", self.qualified("roughness"))
            if not field.startswith(self.qualified("roughness")):
                field = f"{self.qualified('roughness')} {field}"
            raise ConfigError(field, exc.value, exc.allowed) from None

    def vehicle_files(self) -> list[Vehicle]:
        """The vehicles of ``wheel.vehicle`` (none: []; several, a train, separated by ``+``)."""
        if self.vehicle == "none":
            return []
        return [load_vehicle(name.strip(), self.qualified("vehicle"))
                for name in self.vehicle.split("+")]

    def vehicle_model(self) -> VehicleModel | None:
        vs = self.vehicle_files()
        return assemble(vs) if vs else None

    def hertz_constant(self) -> float:
        """C_H (N/m^1.5): the parameter, or Hertz theory for the wheel radius (a vehicle's own
        wheel radius with a wheel.vehicle)."""
        if self.hertz_constant_N_per_m15 > 0:
            return self.hertz_constant_N_per_m15
        vs = self.vehicle_files()
        return hertz_constant(vs[0].params.wheel_radius_m if vs else self.radius_m)

    @property
    def offsets_m(self) -> tuple:
        return tuple(j * self.axle_spacing_m for j in range(self.count))


def check_wheel_command(cmd: WheelCommand) -> str | None:
    """Reason to reject a wheel command before any solve, or None."""
    try:
        check_number("static_load_N", cmd.static_load_N, *WHEEL_LOAD_RANGE_N)
        check_number("speed_m_s", cmd.speed_m_s, *SPEED_RANGE_M_S)
        check_number("start_m", cmd.start_m, low=0.0, high=1e6)
    except ConfigError as exc:
        return str(exc)
    return None


#: ConfigError fields of :func:`railpad_sim.solve.vehicle_pass.plan` -> the command's / parameters'
_PLAN_FIELDS = {"--wheels/--start": "start_m", "--distance": "wheel.distance_m",
                "--vehicle": "wheel.vehicle",
                "--distance/--dt": "speed_m_s", "--dt": "integration.dt_s",
                "--margin-bays": "wheel.margin_bays"}


def pass_spec(config: TrackConfig, dt_s: float, params: WheelParams,
              cmd: WheelCommand) -> PassSpec:
    """The pass a command asks for on this track (raises LoadRejected, one line)."""
    reason = check_wheel_command(cmd)
    if reason:
        raise LoadRejected(reason)
    model = config.model()
    vehicle = params.vehicle_model()
    offsets = params.offsets_m if vehicle is None else tuple(vehicle.wheel_offsets_m)
    start = cmd.start_m or params.margin_bays * model.geometry.pad_spacing_m + offsets[-1]
    speed = SpeedProfile.constant(float(cmd.speed_m_s))
    if vehicle is None:
        wheels = WheelSet(offsets, (float(cmd.static_load_N),) * len(offsets), float(start),
                          speed)
    else:
        wheels = vehicle_wheel_set(vehicle, float(start), speed)
    spec = PassSpec(wheels, pad_model=config.pad_dynamics.dynamic_model, vehicle=vehicle,
                    wheel_model=params.model, wheel_mass_kg=params.mass_kg,
                    hertz_constant_N_per_m15=params.hertz_constant(),
                    roughness=params.roughness_profile(),
                    end_m=start + params.distance_m if params.distance_m > 0 else None,
                    margin_bays=params.margin_bays, dt_s=float(dt_s), output_every=1,
                    window_bays=params.window_bays)
    try:
        plan(config, spec)
    except ConfigError as exc:
        field = _PLAN_FIELDS.get(exc.field, exc.field)
        value = {"start_m": cmd.start_m, "speed_m_s": cmd.speed_m_s}.get(field, exc.value)
        raise LoadRejected(str(ConfigError(field, value, exc.allowed))) from None
    return spec


class PassSession:
    """One pass of a live node: ``advance`` pieces, ``take_batch`` the samples gathered.

    ``state``: ``running`` until the planned end (``finished``), ``abort`` (``aborted``) or a
    step that does not converge (``failed``, set by the caller through :meth:`fail`)."""

    def __init__(self, config: TrackConfig, dt_s: float, params: WheelParams,
                 cmd: WheelCommand, pass_id: int):
        self.command, self.pass_id, self.params = cmd, int(pass_id), params
        self.spec = pass_spec(config, dt_s, params, cmd)
        try:
            self.engine = WheelPass(config, self.spec)
        except RailpadSimError as exc:
            raise LoadRejected(f"static_load_N = {cmd.static_load_N!r} is not allowed: "
                               f"{exc}") from None
        self.pad_spacing_m = self.engine.model.geometry.pad_spacing_m
        self.state = "running"
        self.end_reason = ""
        k = self.spec.wheels.n_wheels
        self._pieces: list = []
        self._first = 1                         # first step of the batch being gathered
        self._peak = np.zeros(k)
        self._sum_sq = np.zeros(k)
        self._final_sent = False

    # -- the node's stepping interface (as TrackSimulation's) ------------------------------
    @property
    def step(self) -> int:
        return self.engine.step

    @property
    def dt_s(self) -> float:
        return self.engine.dt_s

    @property
    def t_s(self) -> float:
        return self.engine.t_s

    @property
    def running(self) -> bool:
        return self.state == "running"

    @property
    def n_steps(self) -> int:
        return self.engine.n_steps

    def advance(self, n: int) -> int:
        """Up to ``n`` steps (fewer at the end); their samples join the batch being gathered.
        Returns the steps taken. Raises StepConvergenceError as the engine does."""
        if not self.running:
            return 0
        got = self.engine.advance(n)
        taken = int(got["step"].size)
        if taken:
            self._pieces.append(got)
            F = got["contact_force_N"]
            self._peak = np.maximum(self._peak, F.max(axis=0))
            self._sum_sq += np.sum(F * F, axis=0)
        if self.engine.finished:
            self.state, self.end_reason = "finished", (
                f"the leading wheel reached {self.engine.end_m:g} m")
        return taken

    @property
    def pending(self) -> int:
        """Steps gathered and not yet taken as a batch."""
        return sum(p["step"].size for p in self._pieces)

    def take_batch(self) -> WheelSamples | None:
        """The samples gathered since the last batch (None if there are none and the final
        batch has been taken); the one after the pass ended is ``final``."""
        done = not self.running
        if not self._pieces and (not done or self._final_sent):
            return None
        k = self.spec.wheels.n_wheels
        cols = {c: (np.concatenate([p[c] for p in self._pieces]) if self._pieces
                    else np.empty((0, k))) for c in WHEEL_CHANNELS}
        first = self._first
        self._first += cols["x_m"].shape[0]
        self._pieces = []
        self._final_sent = done
        cmd = self.command
        return WheelSamples(pass_id=self.pass_id, first_step=first, dt_s=self.dt_s,
                            static_load_N=self.static_load_N,
                            speed_m_s=float(cmd.speed_m_s), start_m=self.spec.wheels.start_m,
                            pad_spacing_m=self.pad_spacing_m, final=done, **cols)

    def abort(self, reason: str) -> None:
        if self.running:
            self.state, self.end_reason = "aborted", reason

    def fail(self, reason: str) -> None:
        if self.running:
            self.state, self.end_reason = "failed", reason

    # -- the node's snapshots -------------------------------------------------------------
    def node_displacement_m(self) -> np.ndarray:
        return self.engine.node_displacement_m()

    def pad_force_N(self) -> np.ndarray:
        return self.engine.pad_force_N()

    # -- reports --------------------------------------------------------------------------
    @property
    def static_load_N(self) -> float:
        """The static wheel load the samples carry (N): the command's, or with a vehicle the
        largest of its wheelsets' (all equal for a symmetric vehicle)."""
        return float(np.max(self.spec.wheels.loads))

    def summary(self) -> dict:
        """Peak and RMS contact force (N, over wheels and the steps so far), the dynamic
        amplification (the largest of each wheel's peak over its static load) and the losses
        of contact."""
        n = self.step
        P = self.spec.wheels.loads
        peak = float(self._peak.max()) if n else math.nan
        rms = float(np.sqrt(self._sum_sq.sum() / (n * self._peak.size))) if n else math.nan
        amp = float(np.max(self._peak / P)) if n else math.nan
        return {"peak_contact_force_N": peak, "rms_contact_force_N": rms,
                "dynamic_amplification": amp, "losses_of_contact":
                int(self.engine.losses_of_contact.sum())}

    def status_values(self) -> list:
        """``(key, value)`` pairs of :data:`STATUS_KEYS`."""
        s = self.summary()
        state = self.engine.wheel_state()
        return [("wheel_pass", self.state), ("wheel_pass_id", self.pass_id),
                ("wheel_pass_step", self.step), ("wheel_pass_steps", self.n_steps),
                ("wheel_pass_time_s", float(self.t_s)),
                ("wheel_x_m", float(state["x_m"][0])),
                ("wheel_contact_force_N", float(state["contact_force_N"][0])),
                ("wheel_peak_contact_force_N", s["peak_contact_force_N"]),
                ("wheel_rms_contact_force_N", s["rms_contact_force_N"]),
                ("wheel_dynamic_amplification", s["dynamic_amplification"]),
                ("wheel_losses_of_contact", s["losses_of_contact"]),
                ("wheel_pass_end", self.end_reason)]

    def describe_end(self) -> str:
        s = self.summary()
        return (f"wheel pass {self.pass_id} {self.state} after {self.step} steps "
                f"({self.t_s:.4g} s): {self.end_reason}; peak contact force "
                f"{s['peak_contact_force_N']:.6g} N (x {s['dynamic_amplification']:.4f} the "
                f"static load), RMS {s['rms_contact_force_N']:.6g} N, "
                f"{s['losses_of_contact']} loss(es) of contact")
