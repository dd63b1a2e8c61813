"""``Track``: the public entry to the model, built from a config file or from keywords."""
from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np

from railpad_sim.io.config import load_track_config
from railpad_sim.io.vehicle_file import load_vehicle
from railpad_sim.model.feature_list import parse_features
from railpad_sim.model.features import Feature
from railpad_sim.model.hanging import support_forces_N
from railpad_sim.model.params import check_number
from railpad_sim.model.roughness import parse as parse_roughness
from railpad_sim.model.track import TrackModel
from railpad_sim.model.vehicle import Vehicle, VehicleModel, assemble
from railpad_sim.solve import response as time_response
from railpad_sim.solve import vehicle_pass
from railpad_sim.solve.frequency import cut_on_frequency_Hz, fe_receptance
from railpad_sim.solve.linear import linearise
from railpad_sim.solve.moving import SpeedProfile, WheelSet
from railpad_sim.solve.receptance import compute, compute_nonlinear
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.steady import SettlingCriteria
from railpad_sim.solve.track_config import TRACK_GROUPS, TrackConfig
from railpad_sim.solve.transfer import decay_rates
from railpad_sim.solve.wheels import DEFAULT_WHEEL_RADIUS_M, hertz_constant
from railpad_sim.sweep.simulation import LoadCommand, TrackSimulation
from railpad_sim.sweep.track_settings import Integration

from ..errors import ConfigError
from .results import (
    DecayResult,
    NonlinearReceptanceResult,
    PassResult,
    ReceptanceResult,
    Response,
    StaticResult,
)

#: the receptance methods: the linearised FE model solved directly (``frequency``), stepped to
#: steady state (``time``), or the continuous-beam closed form (``ftm``, zero load only)
METHODS = ("frequency", "time", "ftm")
#: rows of a wheel pass with ``output_every=None``
MAX_PASS_ROWS = 5000


def _group_of_field() -> dict[str, list[tuple[str, str]]]:
    """Keyword -> [(TrackConfig attribute, field name)] for every model parameter: by its plain
    name (``bays``; a list of more than one where two groups share it) and by its qualified one
    (``track.bays``)."""
    attr_of_group = {type(f.default): f.name for f in dataclasses.fields(TrackConfig)}
    out: dict[str, list] = {}
    for group in TRACK_GROUPS:
        for f in dataclasses.fields(group):
            if "description" in f.metadata:
                target = (attr_of_group[group], f.name)
                out.setdefault(f.name, []).append(target)
                out[group.qualified(f.name)] = [target]
    return out


def _frequencies(frequency_Hz) -> np.ndarray:
    freqs = np.atleast_1d(np.asarray(frequency_Hz, dtype=float))
    if freqs.ndim != 1 or freqs.size == 0 or not np.all(np.isfinite(freqs)) \
            or np.any(freqs <= 0):
        raise ConfigError("frequency_Hz", np.asarray(frequency_Hz).tolist(),
                          "a non-empty sequence of finite frequencies > 0 (Hz)")
    return freqs


class Track:
    """The track of the paper (60E1 rail on studded pads, every parameter in
    ``config/track.yaml``), built from keywords that override the defaults or from a file.

    Keywords are the parameter names of ``config/track.yaml`` without their section, units in
    the name: ``bays``, ``elements_per_bay``, ``pad_spacing_m``, ``load_offset_m``,
    ``bending_stiffness_N_m2``, ``mass_per_length_kg_per_m``, ``a1_kN_per_mm`` ...
    (:attr:`parameter_names`), or with it (``**{"static_solver.max_iterations": 80}``), which
    a name two sections share needs. A bad value is a ConfigError naming the field, the value
    and the allowed range. ``features``: where the track is not uniform, a list of
    :mod:`railpad_sim.model.features` dicts (as in a ``--features`` file) or Feature objects.

    >>> import railpad_sim as rs
    >>> track = rs.Track(bays=40, pad_spacing_m=0.6)
    >>> track.config.geometry.bays, round(track.cut_on_frequency_Hz)
    (40, 218)
    """

    def __init__(self, config: TrackConfig | None = None, *, features=None, **parameters):
        config = config if config is not None else TrackConfig()
        if features is not None:     # a list of dicts (the YAML form) or of Feature objects
            feats = tuple(features)
            if not all(isinstance(f, Feature) for f in feats):
                feats = parse_features(list(features))
            config = dataclasses.replace(config, features=feats)
        if parameters:
            fields = _group_of_field()
            groups: dict[str, dict] = {}
            for name, value in parameters.items():
                if name not in fields:
                    raise ConfigError(name, value, "a track parameter: one of "
                                      + ", ".join(sorted(k for k in fields if "." not in k)))
                if len(fields[name]) > 1:
                    qualified = [k for k, v in fields.items() if "." in k and v[0] in fields[name]]
                    raise ConfigError(name, value, "a qualified name, as two groups have this "
                                      f"parameter: one of {', '.join(sorted(qualified))} "
                                      f"(Track(**{{'{sorted(qualified)[0]}': ...}}))")
                attr, field = fields[name][0]
                groups.setdefault(attr, {})[field] = value
            config = dataclasses.replace(config, **{
                attr: dataclasses.replace(getattr(config, attr), **values)
                for attr, values in groups.items()})
        self._config = config
        self._model = config.model()

    @classmethod
    def from_config(cls, path: str | None = None, **parameters) -> Track:
        """The track of the ``track_node`` section of a parameters YAML (default: the packaged
        ``config/track.yaml``), keywords overriding it.

        >>> import railpad_sim as rs
        >>> rs.Track.from_config().config.geometry.bays
        200
        """
        return cls(load_track_config(path), **parameters)

    parameter_names = property(lambda self: sorted(_group_of_field()),
                               doc="The keywords :class:`Track` accepts (plain and qualified).")

    @property
    def config(self) -> TrackConfig:
        """The validated parameters (rail, geometry, pad, static solver)."""
        return self._config

    @property
    def model(self) -> TrackModel:
        """The discretised FE track (matrices, dofs, positions)."""
        return self._model

    @property
    def cut_on_frequency_Hz(self) -> float:
        """sqrt(gamma a1 / (m d)) / 2 pi (Hz), the paper's section 4.2 estimate (218 Hz)."""
        return cut_on_frequency_Hz(self._config.rail, self._config.pad,
                                   self._config.geometry.pad_spacing_m)

    def static(self, static_load_N: float) -> StaticResult:
        """Static equilibrium under ``static_load_N`` (N, downwards) at the load position.

        Raises ConvergenceError or LiftOffError (one line each) when there is none.

        >>> import railpad_sim as rs
        >>> st = rs.Track(bays=40).static(50e3)
        >>> st.iterations > 0, round(st.load_point_displacement_m * 1e3, 2)
        (True, 0.76)
        """
        m = self._model
        st = solve_static(m, static_load_N, self._config.newton)
        return StaticResult(
            static_load_N=st.static_load_N, pad_x_m=m.pad_x_m - m.load_x_m,
            preload_N=st.preload_N, stiffness_N_per_m=st.stiffness_N_per_m,
            compression_m=st.pad_compression_m, node_x_m=m.node_x_m - m.load_x_m,
            displacement_m=m.node_displacements_m(st.u_m), iterations=st.iterations,
            residual_N=st.residual_N, middle_pad=m.middle_pad,
            support_force_N=support_forces_N(m, st.u_m, st.preload_N),
            features=m.active_features)

    def receptance(self, frequency_Hz, static_load_N: float | Sequence[float] = 0.0,
                   method: str = "frequency", at_m: float = 0.0, settling=None,
                   progress: Callable[[int, int], None] | None = None) -> ReceptanceResult:
        """Receptance (m/N) at each frequency (Hz, > 0) for each static load (N; one value or
        a sequence), the track linearised about each load's static state.

        ``method``: ``frequency`` (direct solve), ``time`` (Bathe stepping to steady state,
        the ``settling`` criteria, default :class:`~railpad_sim.solve.steady.SettlingCriteria`;
        ``progress(done, total)`` after each batch), ``ftm`` (continuous beam, zero load).
        ``at_m``: where the displacement is taken, from the load (m, on a node); 0 gives the
        point receptance, anything else the transfer receptance (``frequency`` method only).

        >>> import railpad_sim as rs
        >>> h = rs.Track(bays=40).receptance([150.0, 250.0], static_load_N=[0, 100e3])
        >>> h.static_loads_N, len(h.frequency_Hz)
        ([0.0, 100000.0], 4)
        """
        if method not in METHODS:
            raise ConfigError("method", method, "one of " + ", ".join(METHODS))
        freqs = _frequencies(frequency_Hz)
        loads = np.atleast_1d(np.asarray(static_load_N, dtype=float))
        at_m = float(at_m)
        if at_m == 0.0:
            table = compute(self._config, loads, freqs, method, settling or SettlingCriteria(),
                            progress)
            return ReceptanceResult(method=method, at_m=0.0, static_load_N=table.static_load_N,
                                    frequency_Hz=table.frequency_Hz,
                                    receptance_m_per_N=table.receptance_m_per_N,
                                    settled=table.settled,
                                    features=self._model.active_features)
        if method != "frequency":
            raise ConfigError("at_m", at_m, f"0 with method = {method!r} (transfer "
                              "receptances come from the 'frequency' method only)")
        return self._transfer(loads, freqs, at_m)

    def response(self, load_history, duration_s: float, dt_s: float = 2.5e-5,
                 output_every: int = 1,
                 progress: Callable[[int, int], None] | None = None) -> Response:
        """Time history under ``load_history`` (a :class:`railpad_sim.LoadHistory`: a step,
        ramp or harmonic load at the load point), ``duration_s`` (s) at step ``dt_s`` (s),
        a row every ``output_every`` steps, from rest in the static state of the history's
        ``initial_load_N``. Pads as ``pad.dynamic_model`` says (``Track(dynamic_model=
        "nonlinear")`` for the pad law along the motion). Raises StepConvergenceError when a
        nonlinear step does not converge (one line naming the step and its residual).

        >>> import railpad_sim as rs
        >>> track = rs.Track(bays=40, dynamic_model="nonlinear")
        >>> r = track.response(rs.LoadHistory("ramp", load_N=50e3, ramp_s=0.01), 0.02, 1e-4)
        >>> r.time_s.size, bool(r.pad_force_N.min() >= 0)
        (200, True)
        """
        th = time_response.run(self._config, load_history, duration_s, dt_s, output_every, progress)
        th = dataclasses.replace(th, features=self._model.active_features)
        return Response(**{f.name: getattr(th, f.name) for f in dataclasses.fields(th)})

    def nonlinear_receptance(self, frequency_Hz, static_load_N: float | Sequence[float],
                             amplitude_N: float | Sequence[float], settling=None,
                             progress: Callable[[int, int], None] | None = None
                             ) -> NonlinearReceptanceResult:
        """The receptance of the fundamental (m/N) and the 2nd/3rd harmonic ratios for every
        static load P0 (N), amplitude P1 (N) and frequency (Hz), the pads following their law
        along the motion (``pad.dynamic_model: nonlinear`` whatever this track's setting; its
        ``pad.relaxation_time_s`` applies): the track stepped from the static state of P0
        until the ``settling`` criteria hold (``progress(done, total)`` after each point).
        At small P1 this is the linearised receptance (docs/verification, nonlinear_pads).

        >>> import railpad_sim as rs
        >>> h = rs.Track(bays=20).nonlinear_receptance([300.0], 50e3, [1e3, 20e3])
        >>> h.amplitude_N.tolist(), bool(h.harmonic2_ratio[1] > h.harmonic2_ratio[0])
        ([1000.0, 20000.0], True)
        """
        freqs = _frequencies(frequency_Hz)
        loads = np.atleast_1d(np.asarray(static_load_N, dtype=float)).tolist()
        amps = np.atleast_1d(np.asarray(amplitude_N, dtype=float))
        if amps.ndim != 1 or amps.size == 0 or not np.all(np.isfinite(amps)) \
                or np.any(amps <= 0):
            raise ConfigError("amplitude_N", np.asarray(amplitude_N).tolist(),
                              "a non-empty sequence of finite amplitudes > 0 (N)")
        c = self._config
        config = dataclasses.replace(c, pad_dynamics=dataclasses.replace(
            c.pad_dynamics, dynamic_model="nonlinear"))
        table = compute_nonlinear(config, loads, amps.tolist(), freqs,
                                  settling or SettlingCriteria(), progress)
        return NonlinearReceptanceResult(**{f.name: getattr(table, f.name)
                                            for f in dataclasses.fields(table)})

    def decay_rate(self, static_load_N: float | Sequence[float], low_Hz: float = 100.0,
                   high_Hz: float = 5000.0,
                   progress: Callable[[int, int], None] | None = None) -> DecayResult:
        """The EN 15461 track decay rate (dB/m) per static load (N) and one-third-octave band
        (nominal centres ``low_Hz`` to ``high_Hz``), from transfer accelerances in the frequency
        domain on this track with absorbing ends, excited at mid-span, the mesh refined to the
        highest band (:func:`railpad_sim.solve.transfer.decay_rates`).

        >>> import railpad_sim as rs
        >>> d = rs.Track().decay_rate([0, 100e3], 200, 400)
        >>> d.band_Hz.tolist(), d.decay_rate_dB_per_m.shape
        ([200.0, 250.0, 315.0, 400.0], (2, 4))
        """
        if not (np.isfinite(low_Hz) and np.isfinite(high_Hz) and 0 < low_Hz <= high_Hz):
            raise ConfigError("low_Hz/high_Hz", (low_Hz, high_Hz),
                              "finite band centres with 0 < low_Hz <= high_Hz (Hz)")
        loads = np.atleast_1d(np.asarray(static_load_N, dtype=float)).tolist()
        table = decay_rates(self._config, loads, float(low_Hz), float(high_Hz), progress=progress)
        return DecayResult(**{f.name: getattr(table, f.name) for f in dataclasses.fields(table)})

    def wheel_pass(self, static_load_N: float | Sequence[float], speed_m_s,
                   offsets_m: Sequence[float] = (0.0,), start_m: float | None = None,
                   distance_m: float | None = None, wheel_model: str = "hertz",
                   wheel_mass_kg: float = 600.0, wheel_radius_m: float | None = None,
                   hertz_constant_N_per_m15: float | None = None, roughness="none",
                   pad_model: str | None = None, margin_bays: int = 10, dt_s: float = 2.5e-5,
                   output_every: int | None = 1,
                   progress: Callable[[int, int], None] | None = None,
                   window_bays: int = 0) -> PassResult:
        """Wheels rolling along the rail from the static equilibrium at their start positions
        (:mod:`railpad_sim.solve.vehicle_pass`): ``static_load_N`` per wheel (one value for all, or
        one per wheel), ``speed_m_s`` a speed (m/s) or a :class:`railpad_sim.solve.moving.
        SpeedProfile` time table, ``offsets_m`` behind the leading wheel (0 first), the
        leading wheel from ``start_m`` (m from the rail's left end; default: the last wheel
        ``margin_bays`` bays from the end) for ``distance_m`` (default: until ``margin_bays``
        from the far end). ``wheel_model``: ``force`` (the static load prescribed) or
        ``hertz`` (an unsprung ``wheel_mass_kg`` on a Hertz spring, C_H
        ``hertz_constant_N_per_m15``, default from ``wheel_radius_m``); ``roughness``: the
        ``railpad-sim pass --roughness`` spec (``sine:0.05:1e-5`` ...) or a profile object;
        ``pad_model``: ``nonlinear``, ``linearised`` or ``none`` (default: this track's
        ``pad.dynamic_model``). A row every ``output_every`` steps of ``dt_s`` (s); None: as many
        steps as keep the rows at most :data:`MAX_PASS_ROWS`. ``window_bays`` N > 0: simulate
        only a window of N bays with absorbing ends travelling with the wheels
        (:mod:`railpad_sim.solve.window`; nonlinear pads; ``REAL_TIME_BAYS`` = 30 is the
        real-time preset), the track's features and roughness in place; 0: the whole track.

        >>> import railpad_sim as rs
        >>> p = rs.Track(bays=40).wheel_pass(50e3, 20.0, distance_m=1.2, dt_s=1e-4)
        >>> p.contact_force_N.shape, round(p.summary()["sleeper_passing_Hz"], 2)
        ((600, 1), 33.33)
        """
        speed = speed_m_s if isinstance(speed_m_s, SpeedProfile) \
            else SpeedProfile.constant(float(speed_m_s))
        offsets = tuple(float(o) for o in offsets_m)
        loads = tuple(float(p) for p in np.atleast_1d(np.asarray(static_load_N, dtype=float)))
        loads = loads if len(loads) > 1 else loads * len(offsets)
        radius = DEFAULT_WHEEL_RADIUS_M if wheel_radius_m is None else float(wheel_radius_m)
        if not (np.isfinite(radius) and radius > 0):
            raise ConfigError("wheel_radius_m", wheel_radius_m, "a finite radius > 0 (m)")
        if isinstance(roughness, str):
            roughness = parse_roughness(roughness, radius)
        d = self._config.geometry.pad_spacing_m
        start = margin_bays * d + offsets[-1] if start_m is None else float(start_m)
        spec = vehicle_pass.PassSpec(
            WheelSet(offsets, loads, start, speed),
            pad_model=pad_model or self._config.pad_dynamics.dynamic_model,
            wheel_model=wheel_model, wheel_mass_kg=float(wheel_mass_kg),
            hertz_constant_N_per_m15=hertz_constant(radius) if hertz_constant_N_per_m15 is None
            else float(hertz_constant_N_per_m15), roughness=roughness,
            end_m=None if distance_m is None else start + float(distance_m),
            margin_bays=margin_bays, dt_s=float(dt_s), output_every=1,
            window_bays=window_bays)
        return self._run_pass(spec, output_every, progress)

    def vehicle_pass(self, vehicle, speed_m_s, start_m: float | None = None,
                     distance_m: float | None = None, hertz_constant_N_per_m15: float | None = None,
                     roughness="none", pad_model: str | None = None, margin_bays: int = 10,
                     dt_s: float = 2.5e-5, output_every: int | None = 1,
                     progress: Callable[[int, int], None] | None = None,
                     window_bays: int = 0) -> PassResult:
        """A vehicle (or a train) rolling along the rail from the coupled static equilibrium
        (:mod:`railpad_sim.solve.vehicle_wheels`): ``vehicle`` a library name or vehicle file
        (str), a :class:`~railpad_sim.model.vehicle.Vehicle`, a sequence of those (a train, the
        first leading) or an assembled :class:`~railpad_sim.model.vehicle.VehicleModel`. The
        wheel loads come from the vehicle (gravity through its suspension); the Hertz constant
        defaults to the first vehicle's wheel radius on the 60E1 head. The other arguments as
        :meth:`wheel_pass` (``window_bays`` too); ``contact_force_N`` etc. are per
        wheelset.

        >>> import railpad_sim as rs
        >>> p = rs.Track(bays=50).vehicle_pass("manchester_passenger", 20.0, distance_m=0.6,
        ...                                    margin_bays=3, dt_s=1e-4)
        >>> p.contact_force_N.shape, int(p.losses_of_contact.sum())
        ((300, 4), 0)
        """
        model, radius = _vehicle_model(vehicle)
        speed = speed_m_s if isinstance(speed_m_s, SpeedProfile) \
            else SpeedProfile.constant(float(speed_m_s))
        if isinstance(roughness, str):
            roughness = parse_roughness(roughness, radius)
        d = self._config.geometry.pad_spacing_m
        start = margin_bays * d + float(model.wheel_offsets_m[-1]) if start_m is None \
            else float(start_m)
        spec = vehicle_pass.PassSpec(
            vehicle_pass.vehicle_wheel_set(model, start, speed),
            pad_model=pad_model or self._config.pad_dynamics.dynamic_model,
            hertz_constant_N_per_m15=hertz_constant(radius) if hertz_constant_N_per_m15 is None
            else float(hertz_constant_N_per_m15), roughness=roughness,
            end_m=None if distance_m is None else start + float(distance_m),
            margin_bays=margin_bays, dt_s=float(dt_s), output_every=1, vehicle=model,
            window_bays=window_bays)
        return self._run_pass(spec, output_every, progress)

    def _run_pass(self, spec, output_every, progress) -> PassResult:
        _, n_steps = vehicle_pass.plan(self._config, spec)
        every = max(1, n_steps // MAX_PASS_ROWS) if output_every is None else output_every
        if not (isinstance(every, int) and 1 <= every <= n_steps):
            raise ConfigError("output_every", output_every, f"an integer from 1 to {n_steps} "
                              f"steps (None: at most {MAX_PASS_ROWS} rows)")
        result = vehicle_pass.run(self._config, dataclasses.replace(spec, output_every=every),
                                  progress)
        return PassResult(**{f.name: getattr(result, f.name) for f in dataclasses.fields(result)})

    def simulation(self, dt_s: float = 2.5e-5, min_steps_per_period: int = 20,
                   command=None, restart_from_rest: bool = False):
        """A live track stepped on demand (:class:`railpad_sim.sweep.simulation.TrackSimulation`,
        what ``track_node`` runs): ``advance(n)`` steps of ``dt_s`` (s) return the load-point
        displacement (m) after each; ``apply(LoadCommand(P0, P1, f0))`` changes the load in
        force from the next step (a new P0 re-linearises, or with nonlinear pads moves the
        load; ``restart_from_rest``: the track restarts in the new static state); a load
        period must hold at least ``min_steps_per_period`` steps. Raises LoadRejected (one
        line) for a load it cannot take.

        >>> import railpad_sim as rs
        >>> from railpad_sim.sweep.simulation import LoadCommand
        >>> sim = rs.Track(bays=40).simulation(command=LoadCommand(50e3, 1e3, 200.0))
        >>> y = sim.advance(400)                      # 10 ms: two load periods
        >>> y.shape, sim.step, round(float(sim.t_s), 4)
        ((400,), 400, 0.01)
        """
        bounds = {f.name: f.metadata for f in dataclasses.fields(Integration)}["dt_s"]
        dt_s = check_number("dt_s", dt_s, bounds["low"], bounds["high"])   # track_node's range
        return TrackSimulation(self._config, dt_s, min_steps_per_period,
                               command=command if command is not None else LoadCommand(),
                               restart_from_rest=restart_from_rest)

    def _transfer(self, loads: np.ndarray, freqs: np.ndarray, at_m: float) -> ReceptanceResult:
        m = self._model
        x = m.node_x_m - m.load_x_m
        node = int(np.argmin(np.abs(x - at_m)))
        dof = m.node_displacement_dofs[node]
        if abs(x[node] - at_m) > 1e-9 * max(1.0, abs(at_m)) or dof < 0:
            raise ConfigError("at_m", at_m, f"a node position from the load, a multiple of "
                              f"{m.geometry.element_length_m:g} m strictly between "
                              f"{x[0]:g} and {x[-1]:g} m")
        H = np.empty((loads.size, freqs.size), dtype=complex)
        for i, p0 in enumerate(loads):
            lin = linearise(m, solve_static(m, p0, self._config.newton))
            H[i] = fe_receptance(lin.system, lin.load_dof, freqs, response_dof=int(dof))
        return ReceptanceResult(method="frequency", at_m=float(x[node]),
                                static_load_N=np.repeat(loads, freqs.size),
                                frequency_Hz=np.tile(freqs, loads.size),
                                receptance_m_per_N=H.ravel(),
                                settled=np.ones(H.size, dtype=bool),
                                features=m.active_features)

    def __repr__(self) -> str:
        g = self._config.geometry
        return (f"Track(bays={g.bays}, pad_spacing_m={g.pad_spacing_m:g}, "
                f"elements_per_bay={g.elements_per_bay}, load_offset_m={g.load_offset_m:g})")


def _vehicle_model(vehicle) -> tuple[VehicleModel, float]:
    """(the assembled model, the leading vehicle's wheel radius in m) of what
    :meth:`Track.vehicle_pass` takes."""
    if isinstance(vehicle, VehicleModel):
        return vehicle, DEFAULT_WHEEL_RADIUS_M
    items = [vehicle] if isinstance(vehicle, (str, Vehicle)) else list(vehicle)
    vs = [v if isinstance(v, Vehicle) else load_vehicle(str(v), "vehicle") for v in items]
    if not vs:
        raise ConfigError("vehicle", vehicle, "a vehicle or a list of vehicles (a train)")
    return assemble(vs), vs[0].params.wheel_radius_m
