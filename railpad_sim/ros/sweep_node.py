"""``sweep_node``: the paper's receptance experiment over live ``track_node`` processes.

For every static load P0 and frequency f0 it sends the load command ``(P0, P1, f0)`` to a
track_node, collects the load-point samples taken under that command, decides steady state by
the ``settling.*`` criteria, publishes amplitude and phase on ``sweep/results`` and records every
topic of the experiment into one MCAP file. Several track_nodes (one namespace each) share the
points through a work queue; a node that stops answering has its point handed on.

Exit code: 0 all points done (unsettled ones are listed as warnings), 1 points failed (listed),
2 bad parameters, 130 interrupted (SIGINT / SIGTERM; the MCAP is closed with what it holds).
"""
from __future__ import annotations

import dataclasses
import math
import os
import signal
import sys
import time

import numpy as np

import rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.clock import Clock as SteadyClock, ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import parameter_value_to_python
from rclpy.serialization import deserialize_message
from rcl_interfaces.msg import ParameterDescriptor, ParameterEvent
from rclpy.qos import qos_profile_parameter_events
from rcl_interfaces.srv import GetParameters
from geometry_msgs.msg import Vector3
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64, Float64MultiArray

from ..config import (TRACK_GROUPS, TrackConfig, check_known, default_config_path,
                      load_section)
from ..errors import ConfigError, RailpadSimError
from ..params import ParamGroup, check_number, param
from ..simulation import (FREQUENCY_RANGE_HZ, LOAD_LIMIT_N, MAX_POINTS, LoadCommand,
                          check_command, frequency_range)
from ..steady import ReflectionWaits, SettlingCriteria, SteadyState
from .. import streaming
from ..streaming import PointEstimator
from . import logs, qos
from .domain import init_rclpy
from ..wire import command as wire_command, results as wire_results, samples as wire_samples
from .params import declare_groups, flat_values

EXIT_OK, EXIT_FAILED, EXIT_CONFIG, EXIT_INTERRUPTED = 0, 1, 2, 130
PARAMETER_EVENTS = "/parameter_events"
#: a finished point's progress line is logged at INFO at most this often (wall s; each one at
#: DEBUG): a fast sweep finishes hundreds of points a second
PROGRESS_EVERY_S = 0.5
#: the supervision runs every 0.1 s: a pause of the sweep_node's own longer than this is its
#: own stall, not a track_node's silence
OWN_STALL_S = 1.0


# =============================================================================== configuration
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
GROUPS = (SweepSettings, FrequencyRange, SettlingCriteria, StaticSettling, Output)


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
class Point:
    index: int
    static_load_N: float
    frequency_Hz: float

    def label(self) -> str:
        return f"P0 {self.static_load_N / 1e3:g} kN, {self.frequency_Hz:g} Hz"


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
    namespaces: tuple
    mcap_path: str
    plot_path: str
    csv_path: str
    track_config: str

    @classmethod
    def from_flat(cls, flat: dict) -> "SweepConfig":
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
        loads = _float_list("static_loads_N", flat.get("static_loads_N",
                                                       LIST_PARAMS["static_loads_N"][0]),
                            f"a non-empty list of numbers from {-LOAD_LIMIT_N:g} to "
                            f"{LOAD_LIMIT_N:g} (N)", -LOAD_LIMIT_N, LOAD_LIMIT_N)
        flist = flat.get("frequency.list_Hz")
        if flist is None or (hasattr(flist, "__len__") and len(flist) == 0):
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
        n_points = len(set(loads)) * len(set(freqs))
        if n_points > MAX_POINTS:
            raise ConfigError("static_loads_N x frequencies", n_points,
                              f"at most {MAX_POINTS} points in one sweep")
        return cls(static_loads_N=tuple(dict.fromkeys(loads)),
                   frequencies_Hz=tuple(dict.fromkeys(freqs)), frequency_list_set=listed,
                   settings=settings, frequency_range=frange, settling=settling,
                   static_settling=static_settling,
                   namespaces=namespaces, mcap_path=strings["output.mcap_path"],
                   plot_path=strings["output.plot_path"], csv_path=strings["output.csv_path"],
                   track_config=strings["track_config"])

    def points(self) -> list:
        """Every (P0, f0), static load by static load, frequencies in the given order."""
        return [Point(i * len(self.frequencies_Hz) + j, p0, f)
                for i, p0 in enumerate(self.static_loads_N)
                for j, f in enumerate(self.frequencies_Hz)]

    def to_flat(self) -> dict:
        """All sweep parameters (as resolved) for the recording's metadata."""
        out = {}
        for g in (self.settings, self.frequency_range, self.settling, self.static_settling):
            out.update(g.to_flat())
        out.update({"static_loads_N": list(self.static_loads_N),
                    "frequency.list_Hz": list(self.frequencies_Hz) if self.frequency_list_set
                    else None,
                    "frequencies_Hz": list(self.frequencies_Hz),
                    "track_namespaces": [n or "/" for n in self.namespaces],
                    "output.mcap_path": self.mcap_path, "output.plot_path": self.plot_path,
                    "output.csv_path": self.csv_path, "track_config": self.track_config,
                    "points": len(self.static_loads_N) * len(self.frequencies_Hz)})
        return out


# =============================================================================== steady state
class StaticSettler:
    """Waits out the transient of a static load step (see :class:`StaticSettling`)."""

    def __init__(self, dt_s: float, load_start_step: int, step_N: float, y_before_m: float,
                 scale_N: float, window_s: float, max_s: float):
        self.dt_s, self.load_start_step = dt_s, int(load_start_step)
        self.n = max(8, int(round(window_s / dt_s)))
        self.max_steps = int(round(max_s / dt_s))
        self.step_N, self.y_before, self.scale = abs(step_N), y_before_m, scale_N
        self.r = np.empty(0, dtype=np.int64)
        self.y = np.empty(0)
        self.prev_mean = None
        self.amplitude_m = math.inf
        self.threshold_m = math.nan
        self.t_s = 0.0
        self.done = self.settled = False

    def add(self, steps, y) -> bool:
        """Add samples; True once the transient has decayed (or max_s has passed)."""
        r = np.asarray(steps, dtype=np.int64) - self.load_start_step
        keep = r >= 1
        self.r = np.concatenate([self.r, r[keep]])
        self.y = np.concatenate([self.y, np.asarray(y, dtype=float)[keep]])
        while not self.done and self.y.size >= self.n:
            w, end = self.y[:self.n], int(self.r[self.n - 1])
            self.r, self.y = self.r[self.n:], self.y[self.n:]
            mean = float(w.mean())
            spread = float(np.max(np.abs(w - mean)))
            drift = abs(mean - self.prev_mean) if self.prev_mean is not None else math.inf
            self.prev_mean = mean
            compliance = abs(mean - self.y_before) / self.step_N if self.step_N > 0 else 0.0
            self.threshold_m = self.scale * compliance
            self.amplitude_m = max(spread, drift)
            self.t_s = end * self.dt_s
            self.settled = self.amplitude_m <= self.threshold_m
            self.done = self.settled or end >= self.max_steps
        return self.done


# =============================================================================== track links
def track_node_param_groups():
    from .track_node import ALL_GROUPS
    return ALL_GROUPS


class TrackLink:
    """One track_node (namespace) as the sweep sees it."""

    def __init__(self, ns: str):
        self.ns = ns
        self.name = ns or "/"
        self.pub = None
        self.point: Point | None = None
        self.command: LoadCommand | None = None    # the command expected in the samples now
        self.harmonic: LoadCommand | None = None   # the point's own command
        self.phase = "measure"                     # or "settle": waiting out a static step
        self.settler: StaticSettler | None = None
        self.settle_from: tuple = (0.0, 0.0)       # (P0, displacement) before the step
        self.seen_p0: float | None = None          # P0 of the latest samples
        self.last_y = 0.0
        self.estimator: PointEstimator | None = None
        self.sent_at = 0.0          # monotonic time of the last send of the current command
        self.sends = 0
        self.last_match: float | None = None
        self.last_sample: float | None = None
        self.last_step: int | None = None
        self.lost_at = -math.inf
        self.silent = False
        self.p0: float | None = None
        self.direction = 1
        self.lost_samples = 0
        self.restarts = 0
        self.publishers: frozenset = frozenset()   # DDS ids of the samples' publishers
        self.done = 0
        self.source = "yaml"
        self.track: dict = {}
        self.node_params: dict = {}
        self.dt_s: float | None = None
        self.min_steps_per_period: int | None = None
        self.restart_from_rest = False    # its command.restart_from_rest: points from rest
        self.changed: str | None = None   # its model changed during the sweep: how (retired)
        self.model = None                 # its TrackModel (False: not valid), made at start-up
        self.waits: ReflectionWaits | None = None   # of that model, per frequency

    def topic(self, name: str) -> str:
        return f"{self.ns}/{name}"


def _log_fallback(level: str, text: str):
    print(f"[{level.upper()}] [sweep_node]: {text}", file=sys.stderr, flush=True)


class SweepNode(Node):
    def __init__(self, **kwargs):
        super().__init__("sweep_node", **kwargs)
        # validate the given values first: a bad one is named with its allowed range, before
        # rclpy's own descriptor check can refuse it less clearly
        given = {name: p.value for name, p in getattr(self, "_parameter_overrides", {}).items()}
        known = {g.qualified(f.name) for g in GROUPS for f in dataclasses.fields(g)}
        SweepConfig.from_flat({k: v for k, v in given.items()
                               if k in known or k in LIST_PARAMS or k in STRING_PARAMS})
        declare_groups(self, GROUPS)
        for name, (default, description) in LIST_PARAMS.items():
            self.declare_parameter(name, default, ParameterDescriptor(
                description=description, dynamic_typing=True))
        for name, (default, description) in STRING_PARAMS.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=description))
        check_known({n: v for n, v in sorted(given.items()) if not self.has_parameter(n)},
                    None)
        flat = flat_values(self, GROUPS)
        for name in list(LIST_PARAMS) + list(STRING_PARAMS):
            flat[name] = self.get_parameter(name).value
        self.cfg = SweepConfig.from_flat(flat)
        from ..report import check_output_path
        check_output_path(self.cfg.mcap_path, "output.mcap_path",
                          overwrite=Output.from_flat(flat).overwrite, create_dir=True)
        for path, name in ((self.cfg.plot_path, "output.plot_path"),
                           (self.cfg.csv_path, "output.csv_path")):
            if path:
                check_output_path(path, name, plot=name == "output.plot_path", create_dir=True)
        self.settings = self.cfg.settings
        self.timeout = self.settings.point_timeout_s
        self.resend_s = min(2.0, max(0.3, self.timeout / 6.0))
        self.alive_s = max(1.0, min(self.timeout, 3.0))

        self.points = self.cfg.points()
        self.pending: list[Point] = list(self.points)
        self.attempts = {p.index: 0 for p in self.points}
        self.results: dict[int, tuple] = {}      # index -> (result dict, namespace)
        self.failed: dict[int, str] = {}
        self.links = [TrackLink(ns) for ns in self.cfg.namespaces]
        self.rec = None
        self.recording = False
        self.published = {}                       # topic -> messages published by this node
        self.lost_samples = 0
        self.beyond_warned: set[int] = set()       # points warned of reflections > max_periods
        self.finished = False
        self.exit_code: int | None = None
        self.t_start = time.monotonic()
        self.t_ready = self.t_start                # timeouts count from here (after warm-up)
        self.t_first_command: float | None = None     # monotonic s
        self.t_last_result: float | None = None
        self.cpu_first_command = self.cpu_last_result = 0.0   # process_time() s, all threads
        self.idle_since = self.t_start
        self._last_flush = self.t_start
        self._last_supervise: float | None = None   # monotonic s of the last supervision
        self._progress_at = -math.inf
        self.results_topic = self.resolve_topic_name("sweep/results")
        self.info(f"sweep of {len(self.points)} points ({len(self.cfg.static_loads_N)} static "
                  f"loads x {len(self.cfg.frequencies_Hz)} frequencies, P1 "
                  f"{self.settings.amplitude_N:g} N) on {len(self.links)} track_node(s) "
                  f"{[l.name for l in self.links]}; recording to {self.cfg.mcap_path}")

    # -- logging that survives the context's shutdown ----------------------------------------
    def info(self, text):
        self._log(logs.INFO, "info", text)

    def warn(self, text):
        self._log(logs.WARN, "warn", text)

    def error(self, text):
        self._log(logs.ERROR, "error", text)

    def _log(self, severity, level: str, text: str):
        """Through the node's logger while the context is up; after a signal has shut it down
        (the closing report of an interrupted sweep) on stderr in the same form, since rcl
        could no longer publish the line to /rosout."""
        if not self.context.ok():
            if severity != logs.DEBUG:
                _log_fallback(level, text)
            return
        try:
            logs.log(self.get_logger(), severity, text)
        except Exception:
            if severity != logs.DEBUG:
                _log_fallback(level, text)

    # -- start-up: discover the track_nodes, read their parameters, open the recording --------
    def start(self, executor) -> None:
        # compiled while the track_nodes come up, not when the first samples arrive; the
        # timeouts count from its end
        seconds = streaming.warmup()
        if seconds is None:
            self.info(f"settling checks run on numpy ({streaming.REASON})")
        elif seconds > 1.0:
            self.info(f"settling checks compiled in {seconds:.1f} s (cached on disk from now on)")
        self.t_ready = self.idle_since = time.monotonic()
        names = [g.qualified(f.name) for g in track_node_param_groups()
                 for f in dataclasses.fields(g) if "description" in f.metadata]
        clients = {l.ns: self.create_client(GetParameters, l.topic("track_node/get_parameters"))
                   for l in self.links}
        deadline = self.t_ready + self.timeout
        self.info(f"waiting up to {self.timeout:g} s for the track_node(s) "
                  f"{[l.name for l in self.links]}")
        while time.monotonic() < deadline:
            ready = [c.service_is_ready() for c in clients.values()]
            if all(ready):
                break
            if any(ready):     # the others get a few more seconds, not the whole timeout
                deadline = min(deadline, time.monotonic() + 3.0)
            executor.spin_once(timeout_sec=0.05)
        futures = {ns: c.call_async(GetParameters.Request(names=names))
                   for ns, c in clients.items() if c.service_is_ready()}
        answer_deadline = max(deadline, time.monotonic() + min(self.timeout, 5.0))
        while time.monotonic() < answer_deadline and not all(f.done() for f in futures.values()):
            executor.spin_once(timeout_sec=0.05)
        yaml_flat = None
        for link in self.links:
            fut = futures.get(link.ns)
            values = None
            if fut is not None and fut.done() and fut.result() is not None:
                got = [parameter_value_to_python(v) for v in fut.result().values]
                if len(got) == len(names) and all(v is not None for v in got):
                    values = dict(zip(names, got))
            if values is None:
                if yaml_flat is None:
                    yaml_flat = load_section(self.cfg.track_config or default_config_path(),
                                             "track_node")
                values, link.source = yaml_flat, "yaml"
                why = "did not answer" if fut is None or not fut.done() else "answered oddly"
                self.warn(f"track_node {link.name}: get_parameters {why}; the recording's "
                          f"track description comes from "
                          f"{self.cfg.track_config or default_config_path()}")
            else:
                link.source = "live"
            self._read_track_params(link, values)
            self._prepare(link)
            self.destroy_client(clients[link.ns])
        tracks = {json_key(l.track) for l in self.links}
        if len(tracks) > 1:
            self.warn("the track_nodes do not all model the same track: results from different "
                      "namespaces are not comparable")
        self._open_recording()

    def _read_track_params(self, link: TrackLink, values: dict):
        from .track_node import Integration, NODE_GROUPS
        try:
            link.track = TrackConfig.from_flat(values).to_flat()
        except RailpadSimError as exc:
            self.warn(f"track_node {link.name}: its track parameters are not valid ({exc})")
            link.track = {k: v for k, v in values.items()
                          if any(k.startswith(g.section + ".") for g in TRACK_GROUPS)}
        node = {"namespace": link.name, "source": link.source}
        for g in (Integration,) + tuple(NODE_GROUPS):
            for f in dataclasses.fields(g):
                key = g.qualified(f.name)
                node[key] = values.get(key, f.default)
        link.node_params = node
        try:
            integ = Integration.from_flat(values)
            link.dt_s, link.min_steps_per_period = integ.dt_s, integ.min_steps_per_period
        except RailpadSimError:
            link.dt_s = link.min_steps_per_period = None
        link.restart_from_rest = link.source == "live" and \
            values.get("command.restart_from_rest") is True
        if link.source == "live" and (values.get("publish.end_batch_when_settled") is True or
                                      (values.get("command.hold_when_settled_s") or 0) > 0):
            try:
                theirs = SettlingCriteria.from_flat(values)
            except RailpadSimError:
                theirs = None
            if theirs != self.cfg.settling:
                self.warn(f"track_node {link.name} ends its batches or holds where ITS "
                          f"settling.* find a point steady ({theirs}), and those differ from "
                          f"the sweep's ({self.cfg.settling}): points hand over late (up to "
                          "command.hold_when_settled_s each); give both nodes the same "
                          "settling.*, as railpad-sim sweep and the launch file do")
        if link.source != "live":
            self.warn(f"track_node {link.name}: whether it restarts each command from rest is "
                      "not known (no parameters answer): treated as carrying its motion over")
        elif not link.restart_from_rest:
            self.warn(f"track_node {link.name} carries its motion over from one command to the "
                      "next (command.restart_from_rest is not true): each point starts from "
                      "the previous one's state, so results depend on the order and the node "
                      "that ran them, and a new static load waits for its ringing to decay")

    def _metadata(self) -> dict:
        first = self.links[0]
        return {"track": first.track, "track_node": first.node_params,
                "tracks": {l.name: l.track for l in self.links},
                "track_nodes": {l.name: {"source": l.source, "track": l.track,
                                         "track_node": l.node_params} for l in self.links},
                "sweep": self.cfg.to_flat(),
                "result_fields": list(wire_results.FIELDS),
                "started_unix_s": time.time()}

    def _open_recording(self):
        from ..recording import McapRecorder
        path = self.cfg.mcap_path
        folder = os.path.dirname(os.path.abspath(path))
        os.makedirs(folder, exist_ok=True)
        self.rec = McapRecorder(path, self._metadata())
        rec = self.rec
        for link in self.links:
            depth = int(link.node_params.get("publish.qos_depth", 1000))
            link.cmd_topic = link.topic("load_command")
            rec.add_topic(link.cmd_topic, "geometry_msgs/msg/Vector3", qos.COMMAND)
            link.pub = self.create_publisher(Vector3, link.cmd_topic, qos.COMMAND)
            self.published[link.cmd_topic] = 0
            t = link.topic("load_point/samples")
            rec.add_topic(t, "std_msgs/msg/Float64MultiArray", qos.samples(depth))
            self.create_subscription(Float64MultiArray, t,
                                     lambda raw, l=link, t=t: self._on_samples(l, t, raw),
                                     qos.samples(max(depth, 1000)), raw=True)
            for name, q, msg_type, cls in (
                    ("rail/displacement", qos.SNAPSHOT, "std_msgs/msg/Float64MultiArray",
                     Float64MultiArray),
                    ("pads/force", qos.SNAPSHOT, "std_msgs/msg/Float64MultiArray",
                     Float64MultiArray),
                    ("rail/node_positions", qos.LATCHED, "std_msgs/msg/Float64MultiArray",
                     Float64MultiArray),
                    ("pads/positions", qos.LATCHED, "std_msgs/msg/Float64MultiArray",
                     Float64MultiArray),
                    ("status/real_time_factor", qos.STATUS, "std_msgs/msg/Float64", Float64)):
                self._record_topic(link.topic(name), msg_type, cls, q)
            # moving wheels (railpad_sim.wire.wheels): recorded once a pass runs
            for name, q, msg_type, cls in (
                    ("wheel_command", qos.COMMAND, "geometry_msgs/msg/Vector3", Vector3),
                    ("wheel_pass/samples", qos.samples(depth), "std_msgs/msg/Float64MultiArray",
                     Float64MultiArray)):
                self._record_topic(link.topic(name), msg_type, cls, q, when_present=True)
        # one track node publishes /clock; of several, each one in a namespace publishes its
        # own <ns>/clock (the launchers remap it so that their simulated times do not
        # interleave on one topic) and one in the root namespace /clock: only those are
        # recorded (no empty /clock channel)
        clocks = ["/clock" if len(self.links) == 1 or not link.ns else link.topic("clock")
                  for link in self.links]
        for topic in dict.fromkeys(clocks):
            self._record_topic(topic, "rosgraph_msgs/msg/Clock", Clock, qos.clock())
        # a model change on a track_node mid-sweep (another participant's set_parameters) is
        # recorded and fails the points it touches: never a silent change of the results
        rec.add_topic(PARAMETER_EVENTS, "rcl_interfaces/msg/ParameterEvent",
                      qos_profile_parameter_events)
        self.create_subscription(ParameterEvent, PARAMETER_EVENTS, self._on_parameter_event,
                                 qos_profile_parameter_events, raw=True)
        rec.add_topic(self.results_topic, "std_msgs/msg/Float64MultiArray", qos.STATUS)
        self.pub_results = self.create_publisher(Float64MultiArray, "sweep/results", qos.STATUS)
        self.published[self.results_topic] = 0
        self.recording = True
        # timeouts are wall time: with use_sim_time the ROS clock follows a track node's /clock,
        # which stands still while it holds a settled point
        self.create_timer(0.1, self._supervise,
                          clock=SteadyClock(clock_type=ClockType.STEADY_TIME))

    def _record_topic(self, topic, msg_type, cls, profile, when_present: bool = False):
        """Record ``topic``; ``when_present``: its channel is added with its first message (no
        empty channel in a recording without it)."""
        if not when_present:
            self.rec.add_topic(topic, msg_type, profile)

        def write(raw, t=topic):
            if when_present and self.recording:
                self.rec.add_topic(t, msg_type, profile)     # again: a no-op
            self._write(t, raw)
        self.create_subscription(cls, topic, write, profile, raw=True)

    def _write(self, topic: str, raw: bytes, t_ns: int | None = None):
        if self.recording:
            self.rec.write_raw(topic, raw, time.time_ns() if t_ns is None else t_ns)

    def _on_parameter_event(self, raw: bytes):
        self._write(PARAMETER_EVENTS, raw)
        if self.finished:
            return
        event = deserialize_message(raw, ParameterEvent)
        from .track_node import MODEL_GROUPS
        prefixes = tuple(g.section + "." for g in MODEL_GROUPS)
        for link in self.links:
            if event.node != f"{link.ns}/track_node" or link.changed is not None:
                continue
            changes = [f"{p.name} = {parameter_value_to_python(p.value)!r}"
                       for p in list(event.changed_parameters) + list(event.new_parameters)
                       if p.name.startswith(prefixes)]
            changes += [f"{p.name} deleted" for p in event.deleted_parameters
                        if p.name.startswith(prefixes)]
            if changes:
                self._retire(link, ", ".join(changes))

    def _retire(self, link: TrackLink, changes: str):
        """A track_node's model changed during the sweep: its point in progress fails, it gets
        no more points (the recorded description is no longer its model)."""
        link.changed = changes
        why = (f"track_node {link.name} changed its model during the sweep ({changes}; "
               "recorded on /parameter_events): its results would no longer be those of the "
               "recorded track")
        self.error(why + "; it gets no more points")
        if link.point is not None:
            point = link.point
            link.point = link.command = link.harmonic = link.estimator = link.settler = None
            self._fail(point, why)
        if all(l.changed is not None for l in self.links):
            for point in list(self.pending):
                self.pending.remove(point)
                self._fail(point, why)
        self._check_done()

    # -- samples ------------------------------------------------------------------------------
    def _on_samples(self, link: TrackLink, topic: str, raw: bytes):
        self._write(topic, raw)
        if self.finished:
            return
        try:
            try:
                b = wire_samples.from_cdr(raw)
            except ValueError:              # another encoding: the full deserialisation
                b = wire_samples.from_msg(deserialize_message(raw, Float64MultiArray))
        except ValueError as exc:
            self.warn(f"{topic}: {exc}")
            return
        now = time.monotonic()
        n = int(b.displacement_m.size)
        if link.last_step is None:
            link.publishers = self._publisher_ids(topic)
        elif wire_samples.step_gap(link.last_step, b) != 0:
            expected = link.last_step + 1
            # a new publisher (restarted track_node) starts its own step count; its first
            # batches may have gone out before it discovered us: that is no loss
            if b.first_step < expected or self._new_publisher(link, topic):
                link.restarts += 1
                self.info(f"track_node {link.name}: steps start again at {b.first_step} "
                          "(restarted or reset)")
                if link.point is not None and b.command != link.command:
                    link.seen_p0 = b.command.static_load_N    # its start-up load
                    link.last_y = float(b.displacement_m[-1])
                    self._start_point(link, link.point, now)
            else:
                gap = wire_samples.step_gap(link.last_step, b)
                link.lost_samples += gap
                self.lost_samples += gap
                self.warn(f"{topic}: {gap} sample(s) lost (steps {expected}..{b.first_step - 1}"
                          f" never arrived); {self.lost_samples} lost in all")
        link.last_step = b.first_step + n - 1
        link.last_sample = now
        if link.silent and now > link.lost_at:
            link.silent = False
            self.info(f"track_node {link.name} is answering again")
        link.seen_p0 = b.command.static_load_N
        link.last_y = float(b.displacement_m[-1])
        if link.point is None or b.command != link.command:
            return
        link.last_match = now
        if link.phase == "settle":
            self._settle(link, b, now)
            return
        est = link.estimator
        if est is None or est.load_start_step != b.load_start_step:
            link.estimator = est = PointEstimator(
                link.point.frequency_Hz, self.settings.amplitude_N, b.dt_s, b.load_start_step,
                self.cfg.settling, self._reflection_wait(link, link.point.frequency_Hz))
        ss = est.add(b.steps, b.displacement_m)
        if ss is not None:
            self._complete(link, ss)

    def _waits_of(self, link: TrackLink) -> ReflectionWaits | None:
        """The reflection waits of the link's track (None if its track parameters are not
        valid: warned once)."""
        if link.model is None:
            try:
                link.model = TrackConfig.from_flat(link.track).model()
            except RailpadSimError as exc:
                link.model = False
                self.warn(f"track_node {link.name}: no wait for end reflections, its track "
                          f"parameters are not valid ({exc})")
        if link.model is False:
            return None
        if link.waits is None:
            link.waits = ReflectionWaits(link.model, self.cfg.settling)
        return link.waits

    def _prepare(self, link: TrackLink):
        """What the link's points will need, computed before the first command (while the other
        track_nodes may still be coming up) rather than between its samples: the reflection
        wait and the estimator's window projection of every frequency."""
        waits = self._waits_of(link)
        if waits is not None:
            for f in self.cfg.frequencies_Hz:
                waits(float(f))
        if link.dt_s is not None:
            streaming.prepare(self.cfg.frequencies_Hz, link.dt_s, self.cfg.settling)

    def _reflection_wait(self, link: TrackLink, frequency_Hz: float) -> float:
        """Periods to wait for the end reflections of the link's track (0 if its track
        parameters are not valid: warned at start-up); a wait beyond ``settling.max_periods``
        is warned about, its point will be reported unsettled."""
        waits = self._waits_of(link)
        if waits is None:
            return 0
        wait = waits(frequency_Hz)
        if wait > self.cfg.settling.max_periods and link.point.index not in self.beyond_warned:
            self.beyond_warned.add(link.point.index)
            self.warn(f"{link.point.label()}: the track's end reflections take "
                      f"{wait:g} periods to come back and decay (more than settling.max_periods"
                      f" = {self.cfg.settling.max_periods}; a longer or better damped track "
                      "settles sooner): the point will be reported not settled")
        return wait

    def _publisher_ids(self, topic: str) -> frozenset:
        try:
            return frozenset(bytes(i.endpoint_gid) for i in
                             self.get_publishers_info_by_topic(topic))
        except Exception:      # graph query refused (shutting down): treat as unchanged
            return frozenset()

    def _new_publisher(self, link: TrackLink, topic: str) -> bool:
        ids = self._publisher_ids(topic)
        new = bool(ids - link.publishers)
        link.publishers = ids
        return new

    # -- points -------------------------------------------------------------------------------
    def _send(self, link: TrackLink, now: float):
        raw = wire_command.to_cdr(link.command)
        link.pub.publish(raw)
        self._write(link.cmd_topic, raw)
        self.published[link.cmd_topic] += 1
        link.sent_at, link.sends = now, link.sends + 1
        if self.t_first_command is None:
            self.t_first_command = now
            self.cpu_first_command = time.process_time()

    def _settle(self, link: TrackLink, b, now: float):
        st = link.settler
        if st is None or st.load_start_step != b.load_start_step:
            p0_before, y_before = link.settle_from
            st = link.settler = StaticSettler(
                b.dt_s, b.load_start_step, link.command.static_load_N - p0_before, y_before,
                self.cfg.settling.tolerance * self.settings.amplitude_N * STATIC_MARGIN,
                self.cfg.static_settling.window_s, self.cfg.static_settling.max_s)
        if not st.add(b.steps, b.displacement_m):
            return
        text = (f"track_node {link.name}: static load {link.command.static_load_N / 1e3:g} kN "
                f"after {st.t_s:.2f} s simulated: transient {st.amplitude_m:.1e} m")
        if st.settled:
            self.info(text + f" (< {st.threshold_m:.1e} m)")
        else:
            self.warn(text + f", still above {st.threshold_m:.1e} m at static_settling.max_s; "
                             "measuring anyway")
        link.phase, link.command, link.settler = "measure", link.harmonic, None
        link.last_match, link.sends = None, 0
        self._send(link, now)

    def _start_point(self, link: TrackLink, point: Point, now: float):
        """Send the point's command, after a static settle if its P0 is a new one."""
        link.point, link.estimator, link.settler = point, None, None
        link.harmonic = LoadCommand(point.static_load_N, self.settings.amplitude_N,
                                    point.frequency_Hz)
        if (self.cfg.static_settling.max_s > 0 and link.seen_p0 is not None
                and point.static_load_N != link.seen_p0 and not link.restart_from_rest):
            link.phase = "settle"
            link.command = LoadCommand(point.static_load_N, 0.0, 0.0)
            link.settle_from = (link.seen_p0, link.last_y)
        else:
            link.phase, link.command = "measure", link.harmonic
        link.last_match, link.sends = None, 0
        link.p0 = point.static_load_N
        self._send(link, now)

    def _assign(self, link: TrackLink, now: float) -> bool:
        while self.pending:
            point = self.pending.pop(self._pick(link))
            cmd = LoadCommand(point.static_load_N, self.settings.amplitude_N, point.frequency_Hz)
            if link.dt_s is not None:
                reason = check_command(cmd, link.dt_s, link.min_steps_per_period or 1)
                if reason:
                    self._fail(point, f"track_node {link.name} would reject it: {reason}")
                    continue
            self.attempts[point.index] += 1
            self._start_point(link, point, now)
            return True
        return False

    def _pick(self, link: TrackLink) -> int:
        """Where in ``pending`` the next point for ``link`` is: same P0 as its last while any
        remain (no re-linearising); else a P0 no other track_node works on, the one with most
        points left; else share the largest group, working from its other end."""
        same = [i for i, p in enumerate(self.pending) if p.static_load_N == link.p0]
        if same:
            return same[0] if link.direction > 0 else same[-1]
        groups: dict[float, list] = {}
        for i, p in enumerate(self.pending):
            groups.setdefault(p.static_load_N, []).append(i)
        taken = {l.p0 for l in self.links if l is not link and l.point is not None}
        free = [g for p0, g in groups.items() if p0 not in taken]
        link.direction = 1 if free else -1
        group = max(free or groups.values(), key=len)
        return group[0] if link.direction > 0 else group[-1]

    def _complete(self, link: TrackLink, ss: SteadyState):
        point = link.point
        link.point = link.command = link.harmonic = link.estimator = link.settler = None
        link.done += 1
        result = {"static_load_N": point.static_load_N, "frequency_Hz": point.frequency_Hz,
                  "amplitude_N": self.settings.amplitude_N,
                  "amplitude_m_per_N": ss.amplitude_m_per_N, "phase_deg": ss.phase_deg,
                  "periods": ss.periods, "change": ss.change, "settled": ss.settled}
        self.results[point.index] = (result, link.name)
        self.t_last_result = time.monotonic()
        self.cpu_last_result = time.process_time()
        raw = wire_results.to_cdr(result)
        self.pub_results.publish(raw)
        self._write(self.results_topic, raw)
        self.published[self.results_topic] += 1
        self._progress(f"{point.label()}: {result['amplitude_m_per_N']:.5e} m/N, "
                       f"{result['phase_deg']:.2f} "
                       f"deg after {ss.periods} periods"
                       + ("" if ss.settled else f" (NOT settled: change {ss.change:.2g})")
                       + f" on {link.name}", always=not ss.settled)
        now = time.monotonic()
        if not self._assign(link, now):
            self._check_done()

    def _fail(self, point: Point, reason: str):
        self.failed[point.index] = reason
        self.error(f"point {point.label()} failed: {reason}")
        self._progress(f"{point.label()}: failed", always=True)

    def _progress(self, text: str, always: bool = False):
        """The line of a finished point: at INFO for the last point, an unsettled or failed
        one, and otherwise at most every :data:`PROGRESS_EVERY_S`; at DEBUG in between."""
        done = len(self.results) + len(self.failed)
        total = len(self.points)
        now = time.monotonic()
        severity = logs.DEBUG
        if always or done == total or now - self._progress_at >= PROGRESS_EVERY_S:
            severity, self._progress_at = logs.INFO, now
        elapsed = now - self.t_start
        eta = elapsed / done * (total - done) if done else float("nan")
        self._log(severity, "debug" if severity == logs.DEBUG else "info",
                  f"[{done}/{total}] {text}; {elapsed:.1f} s elapsed, ETA {eta:.1f} s")

    def _requeue(self, link: TrackLink, why: str):
        point = link.point
        link.point = link.command = link.harmonic = link.estimator = link.settler = None
        if self.attempts[point.index] >= self.settings.point_attempts:
            self._fail(point, f"{why}; tried {self.attempts[point.index]} time(s)")
        else:
            self.pending.append(point)
            self.pending.sort(key=lambda p: p.index)
            self.warn(f"{why}: point {point.label()} goes back to the queue "
                      f"(attempt {self.attempts[point.index]} of {self.settings.point_attempts})")

    # -- supervision (timer) ------------------------------------------------------------------
    def _ready(self, link: TrackLink, now: float) -> bool:
        return (link.changed is None and link.pub.get_subscription_count() > 0 and link.last_sample is not None
                and link.last_sample > link.lost_at and now - link.last_sample < self.alive_s)

    def _own_stall(self, now: float) -> None:
        """Timeouts count only time the sweep could observe: when the sweep_node itself did
        not run (stopped, starved of CPU) for over :data:`OWN_STALL_S`, every wait is moved on
        by that time rather than charged to the track_nodes."""
        last, self._last_supervise = self._last_supervise, now
        if last is None or now - last < OWN_STALL_S:
            return
        gap = now - last
        for link in self.links:
            link.sent_at += gap
            for name in ("last_match", "last_sample"):
                if getattr(link, name) is not None:
                    setattr(link, name, getattr(link, name) + gap)
        self.idle_since += gap
        self.t_ready += gap
        self.warn(f"sweep_node itself did not run for {gap:.1f} s (stopped or starved of CPU): "
                  "its timeouts do not count that time")

    def _supervise(self):
        if self.finished:
            return
        now = time.monotonic()
        self._own_stall(now)
        for link in self.links:
            if link.point is not None:
                self._watch(link, now)
            elif (not link.silent and link.last_sample is not None
                  and now - link.last_sample > self.timeout):
                link.silent, link.lost_at = True, now
                self.warn(f"track_node {link.name} is not answering: no samples for "
                          f"{now - link.last_sample:.1f} s")
            elif (not link.silent and link.last_sample is None
                  and now - self.t_ready > self.timeout):
                link.silent = True
                self.warn(f"track_node {link.name} has not appeared within {self.timeout:g} s "
                          f"(no samples on {link.topic('load_point/samples')}); the others go on")
        for link in self.links:
            if link.point is None and self.pending and self._ready(link, now):
                self._assign(link, now)
        busy = any(l.point is not None for l in self.links)
        if not self.pending or busy or any(self._ready(l, now) for l in self.links):
            self.idle_since = now
        elif now - self.idle_since > self.timeout:
            names = [l.name for l in self.links]
            why = (f"no track_node answered within {self.timeout:g} s (namespaces {names}; "
                   "is track_node running, on this ROS_DOMAIN_ID?)")
            # each timeout without any track_node is one attempt of every waiting point
            self.idle_since = now
            left = 0
            for point in list(self.pending):
                self.attempts[point.index] += 1
                if self.attempts[point.index] >= self.settings.point_attempts:
                    self.pending.remove(point)
                    self._fail(point, f"{why}; tried {self.attempts[point.index]} time(s)")
                else:
                    left += 1
            if left:
                self.warn(f"{why}: {left} point(s) wait for another timeout (point_attempts "
                          f"{self.settings.point_attempts})")
        if now - self._last_flush > 2.0 and self.recording:
            self._last_flush = now
            self.rec.flush(timeout=0.0)
        self._check_done()

    def _watch(self, link: TrackLink, now: float):
        """Re-send a command that shows no effect; hand a point on when its node goes quiet."""
        if link.last_match is None:
            since_send = now - link.sent_at
            flowing = link.last_sample is not None and link.last_sample > link.sent_at + 0.1
            if link.sends >= 3 and flowing and since_send > self.resend_s:
                self._requeue(link, f"track_node {link.name} keeps stepping under another load "
                                    "and ignores the command (rejected? see the track_node's "
                                    "log)")
                return
            if since_send > self.resend_s and link.sends < 3 and \
                    link.pub.get_subscription_count() > 0:
                self._send(link, now)
                return
        last = max(link.sent_at, link.last_match or 0.0)
        if now - last > self.timeout:
            link.silent, link.lost_at = True, now
            what = "no samples under the command" if link.last_match is None else \
                "samples stopped"
            self.error(f"track_node {link.name} is not answering: {what} for "
                       f"{now - last:.1f} s (timeout {self.timeout:g} s)")
            self._requeue(link, f"track_node {link.name} not answering")

    def _check_done(self):
        if not self.finished and not self.pending and all(l.point is None for l in self.links):
            self.finish()

    # -- the end --------------------------------------------------------------------------------
    def finish(self, interrupted: bool = False) -> int:
        """Close the recording, report, write plot/CSV; idempotent; returns the exit code."""
        if self.exit_code is not None:
            return self.exit_code
        self.finished = True
        self.recording = False
        if self.rec is not None:
            for _ in range(3):
                try:
                    self.rec.close()
                    break
                except KeyboardInterrupt:
                    continue
        done, total = len(self.results), len(self.points)
        elapsed = time.monotonic() - self.t_start
        unfinished = [p for p in self.points if p.index not in self.results
                      and p.index not in self.failed]
        unsettled = [p for p in self.points if p.index in self.results
                     and not self.results[p.index][0]["settled"]]
        state = "interrupted" if interrupted else "finished"
        working = ""
        if self.t_first_command is not None and self.t_last_result is not None:
            working = (f" ({self.t_last_result - self.t_first_command:.1f} s from the first "
                       "command to the last result, "
                       f"{self.cpu_last_result - self.cpu_first_command:.2f} s of sweep_node CPU)")
        self.info(f"sweep {state}: {done} of {total} points done in {elapsed:.1f} s{working}, "
                  f"{len(self.failed)} failed" + (f", {len(unfinished)} not run"
                                                  if unfinished else ""))
        per_node = ", ".join(f"{l.name}: {l.done}" for l in self.links)
        self.info(f"points per track_node: {per_node}")
        if self.rec is not None:
            counts = self.rec.message_counts
            self.info(f"recording {self.rec.path}: {sum(counts.values())} messages on "
                      f"{len(counts)} topics; published by the sweep: " + ", ".join(
                          f"{t} {n}" for t, n in self.published.items()))
            problems = []
            if self.lost_samples:
                problems.append(f"{self.lost_samples} load-point sample(s) never arrived ("
                                + ", ".join(f"{l.name}: {l.lost_samples}" for l in self.links
                                            if l.lost_samples) + ")")
            if self.rec.dropped:
                problems.append(f"{self.rec.dropped} message(s) dropped by the recorder")
            if self.rec.error is not None:
                problems.append(f"the recorder failed: {self.rec.error}")
            if problems:
                self.error("recording is incomplete: " + "; ".join(problems))
            else:
                self.info("recording complete: no samples lost, nothing dropped")
        if unsettled:
            self.warn(f"{len(unsettled)} point(s) did not settle within "
                      f"settling.max_periods = {self.cfg.settling.max_periods}: "
                      + "; ".join(p.label() for p in unsettled))
        if self.failed:
            self.error(f"{len(self.failed)} point(s) failed: " + "; ".join(
                f"{self.points[i].label()} ({why})" for i, why in sorted(self.failed.items())))
        self._write_reports()
        if interrupted:
            self.exit_code = EXIT_INTERRUPTED
        elif self.failed or unfinished or (self.rec is not None and self.rec.error is not None):
            self.exit_code = EXIT_FAILED
        else:
            self.exit_code = EXIT_OK
        return self.exit_code

    def _write_reports(self):
        if not (self.cfg.csv_path or self.cfg.plot_path) or not self.results:
            return
        from .. import report
        rows = [self.results[i][0] for i in sorted(self.results)]
        cols = [np.array([r[k] for r in rows]) for k in
                ("static_load_N", "frequency_Hz", "amplitude_m_per_N", "phase_deg")]
        try:
            if self.cfg.csv_path:
                report.write_csv(self.cfg.csv_path, *cols)
                self.info(f"wrote {self.cfg.csv_path}")
            if self.cfg.plot_path:
                report.plot(self.cfg.plot_path, report.curves_by_load(*cols),
                            title="load-point receptance (sweep_node, time domain)")
                self.info(f"wrote {self.cfg.plot_path}")
        except (OSError, ValueError) as exc:
            self.error(f"cannot write the report: {exc}")


def json_key(d: dict) -> str:
    import json
    return json.dumps(d, sort_keys=True, default=str)


# =============================================================================== main
def _ignore_signals():
    """Once interrupted, a second SIGINT / SIGTERM must not cut the closing of the file short."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            signal.signal(sig, signal.SIG_IGN)
        except (ValueError, OSError):
            pass


def make_executor():
    """rclpy's EventsExecutor where it exists (several times fewer CPU cycles per received
    message than the SingleThreadedExecutor: the sample streams of several track_nodes arrive
    here), else the SingleThreadedExecutor."""
    try:
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    except (ImportError, AttributeError, RuntimeError):
        return SingleThreadedExecutor()


def main(args=None) -> int:
    if not init_rclpy("sweep_node", args):
        return EXIT_CONFIG
    node = None
    executor = make_executor()
    code = EXIT_FAILED
    try:
        node = SweepNode()
        executor.add_node(node)
        node.start(executor)
        while not node.finished:
            executor.spin_once(timeout_sec=0.1)
        code = node.finish()
    except (ConfigError, InvalidParameterTypeException, InvalidParameterValueException) as exc:
        print(f"sweep_node: error: {exc}", file=sys.stderr)
        if node is not None:
            node.finish()
        code = EXIT_CONFIG
    except RailpadSimError as exc:
        print(f"sweep_node: error: {exc}", file=sys.stderr)
        code = node.finish() if node is not None else EXIT_FAILED
        code = code or EXIT_FAILED
    except (KeyboardInterrupt, ExternalShutdownException):
        _ignore_signals()
        code = node.finish(interrupted=True) if node is not None else EXIT_INTERRUPTED
    except BaseException:
        if node is not None and not rclpy.ok():   # cut short by SIGTERM / shutdown mid-call
            _ignore_signals()
            code = node.finish(interrupted=True)
        else:
            if node is not None:
                node.finish()
            raise
    finally:
        if node is not None:
            node.finish(interrupted=True)         # no-op unless something above escaped
            try:
                executor.shutdown(timeout_sec=0.5)
                node.destroy_node()
            except Exception:
                pass
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
