"""The sweep's configuration: every ``sweep_node`` parameter as a validated, ROS-free value.

:class:`SweepConfig` is read from a flat ``{"name": value}`` mapping (the YAML's ``sweep_node``
section, the node's parameters, or the command line's overrides); every bad value is a
ConfigError naming the field, the value and the allowed range. Frequencies are either a list
or the range ``frequency.start_Hz:stop_Hz:step_Hz``
(:func:`railpad_sim.sweep.simulation.frequency_range`, the one range rule the command line's
``--freq START:STOP:STEP`` uses too).

A non-empty ``speeds_m_s`` makes the sweep a speed sweep: one moving-wheel pass per (static
wheel load, speed) (:class:`~railpad_sim.sweep.passes.PassPoint`) instead of the receptance
points; ``frequency.*`` and ``amplitude_N`` are then not used. One list switches the kind of
sweep (rather than a ``mode`` beside it) so that no combination of the two can disagree.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from railpad_sim.io.report import check_output_path
from railpad_sim.model.params import ParamGroup, check_number, param
from railpad_sim.solve.steady import SettlingCriteria
from railpad_sim.sweep.pass_session import SPEED_RANGE_M_S, WHEEL_LOAD_RANGE_N
from railpad_sim.sweep.simulation import (
    FREQUENCY_RANGE_HZ,
    LOAD_LIMIT_N,
    MAX_POINTS,
    frequency_range,
)

from ..errors import ConfigError
from .passes import PassPoint
from .points import HarmonicPoint


@dataclasses.dataclass(frozen=True)
class FrequencyRange(ParamGroup):
    """Frequencies ``start, start + step, ...`` up to ``stop`` (included), used when
    ``frequency.list_Hz`` is not set."""

    section = "frequency"
    start_Hz: float = param(10.0, "first frequency of the sweep range (Hz)",
                            low=FREQUENCY_RANGE_HZ[0], high=FREQUENCY_RANGE_HZ[1])
    stop_Hz: float = param(1000.0, "last frequency of the sweep range, included (Hz)",
                           low=FREQUENCY_RANGE_HZ[0], high=FREQUENCY_RANGE_HZ[1])
    step_Hz: float = param(10.0, "step of the sweep range (Hz)", low=0.0, low_open=True,
                           high=FREQUENCY_RANGE_HZ[1])

    def values(self) -> np.ndarray:
        if self.stop_Hz < self.start_Hz:
            raise ConfigError("frequency.stop_Hz", self.stop_Hz,
                              f"a number >= frequency.start_Hz ({self.start_Hz:g})")
        return frequency_range(self.start_Hz, self.stop_Hz, self.step_Hz, "frequency.*")


@dataclasses.dataclass(frozen=True)
class SweepSettings(ParamGroup):
    section = ""
    amplitude_N: float = param(1.0, "harmonic amplitude P1 of every point (N)",
                               low=0.0, low_open=True, high=1e7)
    point_timeout_s: float = param(
        30.0, "longest wait for a track_node: for the first samples under a point's command, "
        "between samples, and for a track_node to (re)appear (s)", low=0.0, low_open=True,
        high=86400.0)
    point_attempts: int = param(3, "tries of one point (on any track_node) before it fails",
                                low=1, high=100)


@dataclasses.dataclass(frozen=True)
class StaticSettling(ParamGroup):
    """Before the first point under a new static load: the load steps from the old P0 to the
    new one and the track rings (most slowly near the pinned-pinned frequency, ~1.4 kHz here,
    where the pads barely move). The sweep holds ``(P0, 0, 0)`` until the load-point
    displacement is steady: over successive windows of ``window_s`` both its spread about the
    window mean and the change of that mean fall below ``settling.tolerance x P1 x`` the
    static compliance ``|dy / dP0|`` of the step ``x`` :data:`STATIC_MARGIN` - i.e. small next to
    the harmonic response it must not disturb - or ``max_s`` of simulated time pass."""

    section = "static_settling"
    max_s: float = param(5.0, "longest simulated time to wait for the transient of a new static "
                              "load before its first point (s); 0 = no wait", low=0.0, high=1e4)
    window_s: float = param(0.02, "window over which that transient is measured (s)",
                            low=0.0, low_open=True, high=10.0)


@dataclasses.dataclass(frozen=True)
class PassSettings(ParamGroup):
    """The wheel command's start of every pass of a speed sweep (the rest of a pass - wheel
    model, wheels, roughness, distance - are the track_node's ``wheel.*`` parameters)."""

    section = "pass"
    start_m: float = param(0.0, "leading wheel's start of every pass (m from the rail's left "
                           "end); 0 = the track_node's default (wheel.margin_bays from the end)",
                           low=0.0, high=1e6)


@dataclasses.dataclass(frozen=True)
class Output(ParamGroup):
    section = "output"
    overwrite: bool = param(False, "true: an existing output.mcap_path is replaced; false: it "
                                   "is an error (railpad-sim sweep --force sets true)")


#: the ringing after a static step must fall below tolerance x P1 x this x static compliance:
#: up to ~1 kHz the load-point receptance stays above ~1/25 of the static (secant) compliance
#: here (the pads act gamma = 3.4 times stiffer dynamically than statically)
STATIC_MARGIN = 0.02

#: parameters that are not ParamGroup fields: name -> (default, description)
LIST_PARAMS = {
    "static_loads_N": ([0.0, 25e3, 50e3, 75e3, 100e3],
                       "static loads P0 of the sweep (N); a list of distinct finite numbers"),
    "frequency.list_Hz": (None, "frequencies of the sweep (Hz), a list of finite numbers > 0; "
                                "when set it replaces frequency.start_Hz/stop_Hz/step_Hz"),
    "speeds_m_s": (None, "speeds of a speed sweep (m/s), a list of numbers from 0.1 to 150; "
                         "when set (not empty) the sweep runs one moving-wheel pass per static "
                         "load x speed instead of the receptance points"),
    "track_namespaces": (["/"], "namespaces of the track_nodes to drive, e.g. ['/a', '/b']; "
                                "'/' is the root namespace"),
}
STRING_PARAMS = {
    "output.mcap_path": ("sweep.mcap", "MCAP file the experiment is recorded into"),
    "output.plot_path": ("", "receptance plot (PNG) written after the sweep; '' = none"),
    "output.csv_path": ("", "receptance CSV written after the sweep; '' = none"),
    "track_config": ("", "parameters YAML describing the track when a track_node does not "
                         "answer its get_parameters service; '' = the packaged config"),
}
GROUPS = (SweepSettings, FrequencyRange, SettlingCriteria, StaticSettling, PassSettings, Output)


def _float_list(name: str, value, allowed: str, low: float, high: float) -> tuple:
    """A non-empty list of finite numbers from ``low`` to ``high``, at most MAX_POINTS."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
        raise ConfigError(name, value, allowed)
    value = list(value)
    if not value or len(value) > MAX_POINTS:
        raise ConfigError(name, value if value else [], allowed)
    try:
        return tuple(check_number(name, v, low=low, high=high) for v in value)
    except ConfigError:
        raise ConfigError(name, value, allowed) from None


def normalize_namespace(ns: str) -> str:
    """``''``/``'/'`` -> ``''`` (root); ``'a/'`` -> ``'/a'``: the prefix of absolute topics."""
    ns = str(ns).strip().strip("/")
    return "/" + ns if ns else ""


@dataclasses.dataclass(frozen=True)
class SweepConfig:
    """Everything the sweep_node reads from its parameters, validated (pure, no ROS)."""

    static_loads_N: tuple
    frequencies_Hz: tuple
    frequency_list_set: bool
    settings: SweepSettings
    frequency_range: FrequencyRange
    settling: SettlingCriteria
    static_settling: StaticSettling
    speeds_m_s: tuple          # () : a receptance sweep
    passes: PassSettings
    namespaces: tuple
    mcap_path: str
    plot_path: str
    csv_path: str
    track_config: str

    @classmethod
    def from_flat(cls, flat: dict) -> SweepConfig:
        """From ``{"name": value}`` as in the YAML's sweep_node section or the node's params;
        absent names take their defaults. Raises ConfigError naming field and allowed range."""
        known = {g.qualified(f.name) for g in GROUPS for f in dataclasses.fields(g)}
        known |= set(LIST_PARAMS) | set(STRING_PARAMS)
        for name in flat:
            if name not in known and not name.startswith("qos_overrides.") \
                    and name != "use_sim_time" and not name.startswith("start_type"):
                raise ConfigError(name, flat[name], "a sweep_node parameter (one of "
                                  + ", ".join(sorted(known)) + ")")
        settings = SweepSettings.from_flat(flat)
        frange = FrequencyRange.from_flat(flat)
        settling = SettlingCriteria.from_flat(flat)
        static_settling = StaticSettling.from_flat(flat)
        passes = PassSettings.from_flat(flat)
        speeds: tuple = ()
        given = flat.get("speeds_m_s")
        if given is not None and not (hasattr(given, "__len__") and len(given) == 0):
            speeds = _float_list("speeds_m_s", given, "a list of numbers from "
                                 f"{SPEED_RANGE_M_S[0]:g} to {SPEED_RANGE_M_S[1]:g} (m/s)",
                                 *SPEED_RANGE_M_S)
        low, high = (WHEEL_LOAD_RANGE_N if speeds else (-LOAD_LIMIT_N, LOAD_LIMIT_N))
        loads = _float_list("static_loads_N", flat.get("static_loads_N",
                                                       LIST_PARAMS["static_loads_N"][0]),
                            f"a non-empty list of numbers from {low:g} to {high:g} (N)"
                            + (" (static wheel loads of a speed sweep)" if speeds else ""),
                            low, high)
        flist = flat.get("frequency.list_Hz")
        freqs: tuple
        if speeds:
            freqs, listed = (), False
        elif flist is None or (hasattr(flist, "__len__") and len(flist) == 0):
            freqs, listed = tuple(float(f) for f in frange.values()), False
        else:
            freqs = _float_list("frequency.list_Hz", flist,
                                f"a non-empty list of numbers from {FREQUENCY_RANGE_HZ[0]:g} to "
                                f"{FREQUENCY_RANGE_HZ[1]:g} (Hz)", *FREQUENCY_RANGE_HZ)
            listed = True
        ns = flat.get("track_namespaces", LIST_PARAMS["track_namespaces"][0])
        allowed = "a non-empty list of distinct namespaces, e.g. ['/'] or ['/a', '/b']"
        if isinstance(ns, str) or not ns or not all(isinstance(n, str) for n in ns):
            raise ConfigError("track_namespaces", ns, allowed)
        namespaces = tuple(normalize_namespace(n) for n in ns)
        if len(set(namespaces)) != len(namespaces) or any(
                not all(c.isalnum() or c in "_/" for c in n) or "//" in n for n in namespaces):
            raise ConfigError("track_namespaces", list(ns), allowed)
        strings = {}
        for name, (default, _) in STRING_PARAMS.items():
            value = flat.get(name, default)
            if not isinstance(value, str):
                raise ConfigError(name, value, "a string (a file path)")
            strings[name] = value
        if not strings["output.mcap_path"]:
            raise ConfigError("output.mcap_path", "", "a file path (not empty)")
        n_points = len(set(loads)) * len(set(speeds or freqs))
        if n_points > MAX_POINTS:
            raise ConfigError("static_loads_N x " + ("speeds_m_s" if speeds else "frequencies"),
                              n_points, f"at most {MAX_POINTS} points in one sweep")
        return cls(static_loads_N=tuple(dict.fromkeys(loads)),
                   frequencies_Hz=tuple(dict.fromkeys(freqs)), frequency_list_set=listed,
                   settings=settings, frequency_range=frange, settling=settling,
                   static_settling=static_settling, speeds_m_s=tuple(dict.fromkeys(speeds)),
                   passes=passes, namespaces=namespaces, mcap_path=strings["output.mcap_path"],
                   plot_path=strings["output.plot_path"], csv_path=strings["output.csv_path"],
                   track_config=strings["track_config"])

    @property
    def kind(self) -> str:
        return "speed" if self.speeds_m_s else "receptance"

    def points(self) -> list:
        """Every (P0, f0) as a :class:`~railpad_sim.sweep.points.HarmonicPoint`, static load by
        static load, frequencies in the given order; of a speed sweep every (P, v) as a
        :class:`~railpad_sim.sweep.passes.PassPoint`, speeds in the given order."""
        if self.speeds_m_s:
            n = len(self.speeds_m_s)
            return [PassPoint(i * n + j, p, v, self.passes.start_m)
                    for i, p in enumerate(self.static_loads_N)
                    for j, v in enumerate(self.speeds_m_s)]
        return [HarmonicPoint(i * len(self.frequencies_Hz) + j, p0, f, self.settings.amplitude_N)
                for i, p0 in enumerate(self.static_loads_N)
                for j, f in enumerate(self.frequencies_Hz)]

    def check_outputs(self, overwrite: bool) -> None:
        """The output files can be written (their folders made); an existing MCAP file only
        with ``overwrite``. ConfigError / RailpadSimError naming the parameter otherwise."""
        check_output_path(self.mcap_path, "output.mcap_path", overwrite=overwrite,
                          create_dir=True)
        for path, name in ((self.plot_path, "output.plot_path"),
                           (self.csv_path, "output.csv_path")):
            if path:
                check_output_path(path, name, plot=name == "output.plot_path", create_dir=True)

    def to_flat(self) -> dict:
        """All sweep parameters (as resolved) for the recording's metadata."""
        out = {}
        for g in (self.settings, self.frequency_range, self.settling, self.static_settling,
                  self.passes):
            out.update(g.to_flat())
        out.update({"static_loads_N": list(self.static_loads_N),
                    "frequency.list_Hz": list(self.frequencies_Hz) if self.frequency_list_set
                    else None,
                    "frequencies_Hz": list(self.frequencies_Hz),
                    "speeds_m_s": list(self.speeds_m_s) or None, "kind": self.kind,
                    "track_namespaces": [n or "/" for n in self.namespaces],
                    "output.mcap_path": self.mcap_path, "output.plot_path": self.plot_path,
                    "output.csv_path": self.csv_path, "track_config": self.track_config,
                    "points": len(self.points())})
        return out
