"""``Track``: the public entry to the model, built from a config file or from keywords."""
from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np

from ..config import TRACK_GROUPS, TrackConfig, load_track_config
from ..errors import ConfigError
from ..track import TrackModel
from .results import ReceptanceResult, Response, StaticResult

#: the receptance methods: the linearised FE model solved directly (``frequency``), stepped to
#: steady state (``time``), or the continuous-beam closed form (``ftm``, zero load only)
METHODS = ("frequency", "time", "ftm")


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


class Track:
    """The track of the paper (60E1 rail on studded pads, every parameter in
    ``config/track.yaml``), built from keywords that override the defaults or from a file.

    Keywords are the parameter names of ``config/track.yaml`` without their section, units in
    the name: ``bays``, ``elements_per_bay``, ``pad_spacing_m``, ``load_offset_m``,
    ``bending_stiffness_N_m2``, ``mass_per_length_kg_per_m``, ``a1_kN_per_mm`` ...
    (:attr:`parameter_names`), or with it (``**{"static_solver.max_iterations": 80}``), which
    a name two sections share needs. A bad value is a ConfigError naming the field, the value
    and the allowed range.

    >>> import railpad_sim as rs
    >>> track = rs.Track(bays=40, pad_spacing_m=0.6)
    >>> track.config.geometry.bays, round(track.cut_on_frequency_Hz)
    (40, 218)
    """

    def __init__(self, config: TrackConfig | None = None, **parameters):
        config = config if config is not None else TrackConfig()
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
        from ..frequency import cut_on_frequency_Hz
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
        from ..static import solve_static
        m = self._model
        st = solve_static(m, static_load_N, self._config.newton)
        return StaticResult(
            static_load_N=st.static_load_N, pad_x_m=m.pad_x_m - m.load_x_m,
            preload_N=st.preload_N, stiffness_N_per_m=st.stiffness_N_per_m,
            compression_m=st.pad_compression_m, node_x_m=m.node_x_m - m.load_x_m,
            displacement_m=m.node_displacements_m(st.u_m), iterations=st.iterations,
            residual_N=st.residual_N, middle_pad=m.middle_pad)

    def receptance(self, frequency_Hz, static_load_N: float | Sequence[float] = 0.0,
                   method: str = "frequency", at_m: float = 0.0, settling=None,
                   progress: Callable[[int, int], None] | None = None) -> ReceptanceResult:
        """Receptance (m/N) at each frequency (Hz, > 0) for each static load (N; one value or
        a sequence), the track linearised about each load's static state.

        ``method``: ``frequency`` (direct solve), ``time`` (Bathe stepping to steady state,
        the ``settling`` criteria, default :class:`~railpad_sim.steady.SettlingCriteria`;
        ``progress(done, total)`` after each batch), ``ftm`` (continuous beam, zero load).
        ``at_m``: where the displacement is taken, from the load (m, on a node); 0 gives the
        point receptance, anything else the transfer receptance (``frequency`` method only).

        >>> import railpad_sim as rs
        >>> h = rs.Track(bays=40).receptance([150.0, 250.0], static_load_N=[0, 100e3])
        >>> h.static_loads_N, len(h.frequency_Hz)
        ([0.0, 100000.0], 4)
        """
        from ..receptance import compute
        from ..steady import SettlingCriteria
        if method not in METHODS:
            raise ConfigError("method", method, "one of " + ", ".join(METHODS))
        freqs = np.atleast_1d(np.asarray(frequency_Hz, dtype=float))
        if freqs.ndim != 1 or freqs.size == 0 or not np.all(np.isfinite(freqs)) \
                or np.any(freqs <= 0):
            raise ConfigError("frequency_Hz", np.asarray(frequency_Hz).tolist(),
                              "a non-empty sequence of finite frequencies > 0 (Hz)")
        loads = np.atleast_1d(np.asarray(static_load_N, dtype=float))
        at_m = float(at_m)
        if at_m == 0.0:
            table = compute(self._config, loads, freqs, method, settling or SettlingCriteria(),
                            progress)
            return ReceptanceResult(method=method, at_m=0.0, static_load_N=table.static_load_N,
                                    frequency_Hz=table.frequency_Hz,
                                    receptance_m_per_N=table.receptance_m_per_N,
                                    settled=table.settled)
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
        from ..response import run
        th = run(self._config, load_history, duration_s, dt_s, output_every, progress)
        return Response(**{f.name: getattr(th, f.name) for f in dataclasses.fields(th)})

    def _transfer(self, loads: np.ndarray, freqs: np.ndarray, at_m: float) -> ReceptanceResult:
        from ..frequency import fe_receptance
        from ..linear import linearise
        from ..static import solve_static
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
                                settled=np.ones(H.size, dtype=bool))

    def __repr__(self) -> str:
        g = self._config.geometry
        return (f"Track(bays={g.bays}, pad_spacing_m={g.pad_spacing_m:g}, "
                f"elements_per_bay={g.elements_per_bay}, load_offset_m={g.load_offset_m:g})")
