"""``railpad-sim analyze``: the receptance of a recorded sweep, recomputed from its raw samples.

A sweep recording (MCAP, ROS 2 profile, see :mod:`railpad_sim.recording`) holds, per track
namespace ``<ns>``, the load commands and the load-point samples the track node published
(``<ns>/load_point/samples``, layout in :mod:`railpad_sim.ros.convert`), the online results of
the sweep (``/sweep/results``) and a ``railpad_sim`` metadata record with the configuration.

The analysis trusts only the raw samples:

1. samples are grouped by (namespace, load command, ``load_start_step``): one group per driven
   point; groups with ``P1 != 0`` and ``f0 > 0`` are harmonic points;
2. on each, the sweep's own decision (:class:`railpad_sim.streaming.PointEstimator` with the
   recording's ``settling.*`` and the track's end-reflection wait: the same checks at the same
   steps, so the same numbers and the same "settled"); where that is not possible (no
   criteria in the metadata, or samples that end before a decision), as follows:
   :func:`railpad_sim.steady.fit_harmonic` over the last ``settling.window_periods``
   whole periods (metadata, default 2) on times ``(step - load_start_step) dt`` gives the
   receptance ``H = (A + i B) / P1``; the same fit one period earlier gives the settledness
   ``change = |z1 - z0| / |z1|`` (settled when ``<= settling.tolerance``). Windows are chosen in
   time, so a non-integer number of samples per period is fine;
3. the recomputed points are compared with the online results (differences beyond a
   tolerance are reported) and with the frequency-domain solution of the linearised FE model of
   the stored track configuration (:func:`railpad_sim.frequency.fe_receptance`);
4. the static state of each static load of the run (pad preloads and stiffnesses against pad
   position, the paper's Tables 1 and 2) is recomputed with :func:`solve_static`.

Wheel passes (``<ns>/wheel_pass/samples``, :mod:`railpad_sim.wire_wheels`) are reported per
pass by :mod:`railpad_sim.pass_analysis`: peak and RMS contact force, dynamic amplification,
losses of contact, the contact-force spectrum's peak beside the sleeper-passing frequency v/d
(``--plot``: the spectra with v/d marked). A recording of passes alone is analysed as that.

``--compare A B`` analyses two runs and prints their differences (dB, degrees) at the common
(static load, frequency) points. Everything here is ROS-free (no rclpy, no message packages).
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
import sys
from pathlib import Path
from typing import Any, Optional

import numpy as np

from .errors import RailpadSimError
from .layouts import META_FIELDS, RESULT_FIELDS
from .steady import ReceptanceView
from .wire_wheels import COMMAND_TOPIC as WHEEL_COMMAND, SAMPLES_TOPIC as WHEEL_SAMPLES

SAMPLES = "load_point/samples"
COMMAND = "load_command"
RESULTS = "sweep/results"
#: topic suffixes (after ``<ns>/``) a railpad_sim recording may hold
TRACK_TOPICS = (SAMPLES, COMMAND, "rail/displacement", "pads/force", "rail/node_positions",
                "pads/positions", WHEEL_COMMAND, WHEEL_SAMPLES)

DEFAULT_WINDOW_PERIODS = 2
DEFAULT_TOLERANCE = 1e-4
#: relative difference |H - H_online| / |H_online| beyond which an online result is reported
DEFAULT_ONLINE_TOLERANCE = 1e-3


class AnalysisError(RailpadSimError):
    """A recording cannot be analysed (no railpad_sim topics, nothing in common, ...)."""


# --------------------------------------------------------------------------- data


@dataclasses.dataclass(frozen=True)
class Batch:
    """One decoded load-point sample batch."""

    namespace: str
    first_step: int
    dt_s: float
    load_start_step: int
    static_load_N: float
    amplitude_N: float
    frequency_Hz: float
    displacement_m: np.ndarray

    @property
    def command(self) -> tuple:
        return (self.static_load_N, self.amplitude_N, self.frequency_Hz)


@dataclasses.dataclass
class Point(ReceptanceView):
    """A harmonic load point recomputed from its samples."""

    namespace: str
    static_load_N: float
    amplitude_N: float
    frequency_Hz: float
    load_start_step: int
    dt_s: float
    receptance_m_per_N: complex
    change: float                 # relative change vs the window one period earlier (nan: short)
    periods: float                # load periods covered by the samples
    settled: bool
    n_samples: int
    gaps: int = 0                 # missing steps inside the group
    fe_receptance_m_per_N: Optional[complex] = None
    online: Optional[dict] = None  # the matching /sweep/results entry, if any

    @property
    def samples_per_period(self) -> float:
        return 1.0 / (self.frequency_Hz * self.dt_s)

    def fe_deviation(self) -> Optional[dict]:
        """Amplitude ratio (relative, dB) and phase difference (deg) against the FE solution."""
        if self.fe_receptance_m_per_N is None:
            return None
        ratio = self.receptance_m_per_N / self.fe_receptance_m_per_N
        return {"amplitude_rel": abs(ratio) - 1.0, "amplitude_dB": _dB(abs(ratio)),
                "phase_deg": float(np.degrees(np.angle(ratio))),
                "complex_rel": abs(ratio - 1.0)}

    def online_difference(self) -> Optional[dict]:
        if self.online is None:
            return None
        h_on = self.online["amplitude_m_per_N"] * np.exp(1j * np.radians(self.online["phase_deg"]))
        if not np.isfinite(h_on) or h_on == 0:
            return {"amplitude_rel": math.nan, "phase_deg": math.nan, "complex_rel": math.inf}
        ratio = self.receptance_m_per_N / h_on
        return {"amplitude_rel": abs(ratio) - 1.0, "phase_deg": float(np.degrees(np.angle(ratio))),
                "complex_rel": abs(ratio - 1.0)}

    def to_json(self) -> dict:
        out = {"namespace": self.namespace or "/", "static_load_N": self.static_load_N,
               "amplitude_N": self.amplitude_N, "frequency_Hz": self.frequency_Hz,
               "amplitude_m_per_N": self.amplitude_m_per_N, "phase_deg": self.phase_deg,
               "change": _num(self.change), "settled": self.settled,
               "periods": self.periods, "samples_per_period": self.samples_per_period,
               "n_samples": self.n_samples, "gaps": self.gaps,
               "load_start_step": self.load_start_step, "dt_s": self.dt_s}
        fe = self.fe_deviation()
        if fe is not None:
            out["fe_amplitude_m_per_N"] = abs(self.fe_receptance_m_per_N)
            out["fe_phase_deg"] = float(np.degrees(np.angle(self.fe_receptance_m_per_N)))
            out["fe_deviation"] = {k: _num(v) for k, v in fe.items()}
        if self.online is not None:
            out["online"] = {k: _num(v) for k, v in self.online.items()}
            out["online_difference"] = {k: _num(v) for k, v in self.online_difference().items()}
        return out


@dataclasses.dataclass
class StaticTable:
    """Paper Tables 1 and 2 for one track configuration: rows pads, columns static loads."""

    namespaces: list
    static_loads_N: list
    x_m: list                     # pad position from the load (m), one per row
    preload_N: list               # [row][column], None where the static solve failed
    stiffness_N_per_m: list
    errors: dict                  # static load -> error text

    def to_json(self) -> dict:
        return {"namespaces": [n or "/" for n in self.namespaces],
                "static_loads_N": self.static_loads_N, "x_m": self.x_m,
                "preload_N": self.preload_N, "stiffness_N_per_m": self.stiffness_N_per_m,
                "errors": {repr(k): v for k, v in self.errors.items()}}


@dataclasses.dataclass
class RunAnalysis:
    """Everything ``railpad-sim analyze`` found in one recording."""

    path: Path
    config_source: str
    configs: dict                 # namespace -> TrackConfig
    window_periods: int
    tolerance: float
    namespaces: list
    points: list
    static_tables: list
    online_results: list          # every /sweep/results entry (dicts of RESULT_FIELDS)
    unmatched_online: list
    warnings: list
    notes: list
    truncated: bool
    message_counts: dict
    damaged: bool = False         # a chunk failed its CRC: the points it touched are excluded
    planned_points: Optional[int] = None  # the sweep's points (its metadata), if recorded
    passes: list = dataclasses.field(default_factory=list)   # pass_analysis.PassStatistics

    # ---- derived
    def online_differences(self, tolerance: float = DEFAULT_ONLINE_TOLERANCE) -> list:
        return [p for p in self.points
                if p.online is not None and not (p.online_difference()["complex_rel"] <= tolerance)]

    def fe_deviations(self) -> list:
        """Points with an FE solution, largest complex deviation first."""
        pts = [p for p in self.points if p.fe_receptance_m_per_N is not None]
        return sorted(pts, key=lambda p: -p.fe_deviation()["complex_rel"])

    def max_fe_deviation(self) -> Optional[dict]:
        devs = [p.fe_deviation() for p in self.points if p.fe_receptance_m_per_N is not None]
        if not devs:
            return None
        return {"amplitude_rel": max(abs(d["amplitude_rel"]) for d in devs),
                "amplitude_dB": max(abs(d["amplitude_dB"]) for d in devs),
                "phase_deg": max(abs(d["phase_deg"]) for d in devs),
                "complex_rel": max(d["complex_rel"] for d in devs)}

    def columns(self):
        """CSV columns (static_load_N, frequency_Hz, amplitude_m_per_N, phase_deg)."""
        pts = self.points
        return (np.array([p.static_load_N for p in pts]), np.array([p.frequency_Hz for p in pts]),
                np.array([p.amplitude_m_per_N for p in pts]),
                np.array([p.phase_deg for p in pts]))

    def to_json(self, online_tolerance: float = DEFAULT_ONLINE_TOLERANCE) -> dict:
        return {"file": str(self.path), "truncated": self.truncated,
                "config_source": self.config_source,
                "namespaces": [n or "/" for n in self.namespaces],
                "window_periods": self.window_periods, "settling_tolerance": self.tolerance,
                "message_counts": self.message_counts,
                "points": [p.to_json() for p in self.points],
                "online_results": len(self.online_results),
                "online_differences": [p.to_json() for p in
                                       self.online_differences(online_tolerance)],
                "unmatched_online": [{k: _num(v) for k, v in r.items()}
                                     for r in self.unmatched_online],
                "max_fe_deviation": self.max_fe_deviation(),
                "static": [t.to_json() for t in self.static_tables],
                "passes": [p.to_json() for p in self.passes],
                "warnings": self.warnings, "notes": self.notes}


def _dB(x: float) -> float:
    """20 log10(x): decibels re 1 (m/N or ratio); -inf for a zero amplitude."""
    return 20 * math.log10(x) if x > 0 else -math.inf


def _num(x):
    """JSON-safe float (NaN/inf -> None)."""
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    try:
        x = float(x)
    except (TypeError, ValueError):
        return x
    return x if math.isfinite(x) else None


# --------------------------------------------------------------------------- decoding


def _field(obj: Any, name: str) -> Any:
    return obj[name] if isinstance(obj, dict) else getattr(obj, name)


def parse_batch(namespace: str, msg: Any) -> Batch:
    """A sample batch from a decoded Float64MultiArray (object with ``layout``/``data``, or a
    dict); ValueError if the message is not laid out as one."""
    try:
        dims = list(_field(_field(msg, "layout"), "dim"))
        labels = [str(_field(d, "label")) for d in dims]
        sizes = [int(_field(d, "size")) for d in dims]
        data = np.asarray(_field(msg, "data"), dtype=float)
    except (AttributeError, KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"not a Float64MultiArray ({exc})") from None
    if len(dims) != 2 or labels[0] != "meta" or sizes[0] != len(META_FIELDS):
        raise ValueError(f"layout {list(zip(labels, sizes))} is not [meta(6), displacement_m(n)]")
    if data.size != len(META_FIELDS) + sizes[1]:
        raise ValueError(f"holds {data.size} values, its layout says {6 + sizes[1]}")
    first, dt, start, p0, p1, f0 = data[:6]
    if not (np.all(np.isfinite(data[:6])) and dt > 0):
        raise ValueError(f"bad meta values {data[:6].tolist()}")
    return Batch(namespace, int(round(first)), float(dt), int(round(start)), float(p0),
                 float(p1), float(f0), data[6:])


def parse_result(msg: Any) -> dict:
    """One ``sweep/results`` entry as a dict of :data:`RESULT_FIELDS`."""
    try:
        data = np.asarray(_field(msg, "data"), dtype=float)
    except (AttributeError, KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"not a Float64MultiArray ({exc})") from None
    if data.size < len(RESULT_FIELDS):
        raise ValueError(f"holds {data.size} values, expected {len(RESULT_FIELDS)}")
    return dict(zip(RESULT_FIELDS, (float(v) for v in data[:len(RESULT_FIELDS)])))


def _namespace_of(topic: str, suffix: str) -> Optional[str]:
    """``<ns>`` of ``<ns>/<suffix>`` ("" for the root namespace), or None."""
    if topic == "/" + suffix:
        return ""
    if topic.endswith("/" + suffix) and topic.startswith("/"):
        return topic[:-len(suffix) - 1]
    return None


# --------------------------------------------------------------------------- configuration


def _flat(tree: Any) -> dict:
    from .config import flatten
    if not isinstance(tree, dict):
        return {}
    if "ros__parameters" in tree and isinstance(tree["ros__parameters"], dict):
        tree = tree["ros__parameters"]
    return flatten(tree)


def _configs_from_metadata(metadata: dict, namespaces: list, config_path: Optional[str],
                           notes: list):
    """(namespace -> TrackConfig, description of where it came from)."""
    from .config import TrackConfig, default_config_path, load_track_config
    from .errors import ConfigError
    per_ns = metadata.get("tracks") if isinstance(metadata.get("tracks"), dict) else {}
    track = metadata.get("track")
    if (isinstance(track, dict) and track) or per_ns:
        configs = {}
        try:
            base = TrackConfig.from_flat(_flat(track)) if isinstance(track, dict) and track \
                else None
            own = {ns: per_ns.get(ns if ns else "/", per_ns.get(ns)) for ns in namespaces}
            own = {ns: TrackConfig.from_flat(_flat(v)) for ns, v in own.items()
                   if isinstance(v, dict)}
        except ConfigError as exc:
            raise AnalysisError(f"the track configuration stored in the recording is not "
                                f"usable: {exc}") from None
        for ns in namespaces:
            if ns in own:
                configs[ns] = own[ns]
            elif base is not None:
                configs[ns] = base
            else:
                raise AnalysisError(f"the recording's railpad_sim metadata has no track "
                                    f"configuration for namespace {ns or '/'}")
        return configs, "the recording's railpad_sim metadata"
    source = config_path or default_config_path()
    what = f"--config {config_path}" if config_path else f"the packaged default config {source}"
    notes.append(f"the recording has no railpad_sim track configuration (metadata record "
                 f"'railpad_sim'); using {what}")
    cfg = load_track_config(config_path)
    return {ns: cfg for ns in namespaces}, what


def _criteria_from_metadata(metadata: dict, warnings: list):
    """The recording's full ``settling.*`` criteria (SettlingCriteria), None if not usable."""
    from .errors import ConfigError
    from .steady import SettlingCriteria
    sweep = _flat(metadata.get("sweep", {}))
    flat = {k: v for k, v in sweep.items() if k.startswith("settling.")}
    if not flat:
        return None
    try:
        return SettlingCriteria.from_flat(flat)
    except ConfigError:
        return None


def _settling_from_metadata(metadata: dict, warnings: list) -> tuple[int, float]:
    from .errors import ConfigError
    from .steady import SettlingCriteria
    sweep = _flat(metadata.get("sweep", {}))
    for key in ("sweep_node", ):
        sweep.update(_flat(metadata.get(key, {})))
    flat = {k: v for k, v in sweep.items() if k.startswith("settling.")}
    try:
        crit = SettlingCriteria.from_flat(flat)
    except ConfigError as exc:
        warnings.append(f"settling criteria in the metadata are not usable ({exc}); "
                        f"using window_periods {DEFAULT_WINDOW_PERIODS}, tolerance "
                        f"{DEFAULT_TOLERANCE:g}")
        return DEFAULT_WINDOW_PERIODS, DEFAULT_TOLERANCE
    return crit.window_periods, crit.tolerance


# --------------------------------------------------------------------------- steady state


def steady_point(batches: list, window_periods: int = DEFAULT_WINDOW_PERIODS,
                 tolerance: float = DEFAULT_TOLERANCE, criteria=None,
                 wait_periods: float = 0.0) -> tuple[Optional[Point], Optional[str]]:
    """Receptance of one group of batches (same namespace, command and load_start_step).

    With the sweep's ``criteria`` (SettlingCriteria, from the recording) and the track's end
    reflection wait, the point is decided exactly as the sweep decided it: the same checks at
    the same steps (:class:`railpad_sim.streaming.PointEstimator`), so a point the sweep
    settled is settled here, with the same numbers. Without them, or where the samples end
    before a decision (an interrupted run), it fits over the last ``window_periods`` whole
    periods of load time and over the same window one period earlier. Returns (point, None) or
    (None, reason it cannot be fitted).
    """
    from .steady import fit_harmonic
    b0 = batches[0]
    f0, p1, dt = b0.frequency_Hz, b0.amplitude_N, b0.dt_s
    steps = np.concatenate([b.first_step + np.arange(b.displacement_m.size) for b in batches])
    y = np.concatenate([b.displacement_m for b in batches])
    order = np.argsort(steps, kind="stable")
    steps, y = steps[order], y[order]
    keep = np.ones(steps.size, dtype=bool)
    keep[1:] = np.diff(steps) != 0          # duplicates (re-sent batches): keep the first
    steps, y = steps[keep], y[keep]
    steps_rel = steps - b0.load_start_step
    sel = steps_rel >= 0
    steps_rel, y = steps_rel[sel], y[sel]
    if steps_rel.size < 8:
        return None, f"only {steps_rel.size} samples"
    gaps = int(np.sum(np.diff(steps_rel) - 1))
    t = steps_rel * dt
    period = 1.0 / f0
    eps = 1e-6 * dt
    t_end = t[-1]
    periods = t_end / period
    win = window_periods * period
    spp = period / dt
    if t_end + eps < win or spp * window_periods < 4:
        return None, (f"only {periods:.3g} load periods recorded, a fit needs "
                      f"{window_periods}" if spp * window_periods >= 4 else
                      f"only {spp:.3g} samples per period")
    last = t > t_end - win + eps
    z1, _ = fit_harmonic(t[last], y[last], f0)
    if t_end + eps >= win + period:
        prev = (t > t_end - win - period + eps) & (t <= t_end - period + eps)
        z0, _ = fit_harmonic(t[prev], y[prev], f0)
        change = abs(z1 - z0) / max(abs(z1), 1e-300)
    else:
        change = math.nan
    receptance, settled = z1 / p1, bool(change <= tolerance)
    if criteria is not None:
        from .streaming import PointEstimator
        ss = PointEstimator(f0, p1, dt, b0.load_start_step, criteria, wait_periods).add(
            steps_rel + b0.load_start_step, y)
        if ss is not None:          # decided where (and as) the sweep decided
            receptance, change, settled = ss.receptance_m_per_N, ss.change, ss.settled
            periods = float(ss.periods)
    return Point(namespace=b0.namespace, static_load_N=b0.static_load_N, amplitude_N=p1,
                 frequency_Hz=f0, load_start_step=b0.load_start_step, dt_s=dt,
                 receptance_m_per_N=receptance, change=change, periods=periods,
                 settled=settled, n_samples=int(steps_rel.size), gaps=gaps), None


# --------------------------------------------------------------------------- analysis


def analyze_recording(path, config_path: Optional[str] = None, pads: int = 6) -> RunAnalysis:
    """Read and analyse one recording (see module docstring). Raises RecordingError /
    AnalysisError (RailpadSimError) with a one-line message for anything unusable."""
    from .recording import read_recording
    rec = read_recording(path)
    warnings = list(rec.warnings)
    notes: list = []

    # ---- which topics
    sample_topics, track_ns, result_topics = {}, set(), []
    for topic in rec.topics:
        for suffix in TRACK_TOPICS:
            ns = _namespace_of(topic, suffix)
            if ns is not None:
                track_ns.add(ns)
                if suffix == SAMPLES:
                    sample_topics[topic] = ns
        if _namespace_of(topic, RESULTS) is not None:
            result_topics.append(topic)
    cut = f" ({rec.warning})" if rec.truncated else ""
    if not track_ns and not result_topics:
        found = ", ".join(sorted(rec.topics)) or "no topics at all"
        raise AnalysisError(f"{rec.path} has none of the railpad_sim topics "
                            f"(<ns>/{SAMPLES}, <ns>/{COMMAND}, /{RESULTS}); found: {found}{cut}")
    from .pass_analysis import passes_in_recording
    passes = passes_in_recording(rec, warnings)
    if not sample_topics and passes:         # wheel passes only: no receptance to recompute
        counts = {t: info.message_count for t, info in sorted(rec.topics.items())}
        return RunAnalysis(path=rec.path, config_source="", configs={}, window_periods=0,
                           tolerance=0.0, namespaces=sorted({p.namespace for p in passes}),
                           points=[], static_tables=[], online_results=[],
                           unmatched_online=[], warnings=warnings, notes=notes,
                           truncated=rec.truncated, message_counts=counts,
                           damaged=bool(rec.damaged_chunks), passes=passes)
    if not sample_topics:
        raise AnalysisError(f"{rec.path} has no <ns>/{SAMPLES} topic: nothing to recompute "
                            f"the receptance from (topics: {', '.join(sorted(rec.topics))}){cut}")

    # ---- decode batches and results
    batches, bad = [], {}
    commands_P0 = set()
    results = []
    times = []                    # log time (ns) of each batch
    for m in rec.messages:
        if m.message is None:
            continue
        if m.topic in sample_topics:
            try:
                batches.append(parse_batch(sample_topics[m.topic], m.message))
                times.append(m.log_time_ns)
            except ValueError as exc:
                bad.setdefault(m.topic, [0, str(exc)])[0] += 1
        elif m.topic in result_topics:
            try:
                results.append(parse_result(m.message))
            except ValueError as exc:
                bad.setdefault(m.topic, [0, str(exc)])[0] += 1
        elif _namespace_of(m.topic, COMMAND) is not None:
            try:
                commands_P0.add((_namespace_of(m.topic, COMMAND), float(_field(m.message, "x"))))
            except (AttributeError, KeyError, TypeError, ValueError):
                bad.setdefault(m.topic, [0, "not a geometry_msgs/msg/Vector3"])[0] += 1
    for topic, (n, why) in bad.items():
        warnings.append(f"{n} message(s) on {topic} skipped: {why}")
    if not batches:
        raise AnalysisError(f"{rec.path} has no readable load-point sample batches on "
                            f"{', '.join(sorted(sample_topics))}{cut}")

    namespaces = sorted({b.namespace for b in batches})
    configs, source = _configs_from_metadata(rec.metadata, namespaces, config_path, notes)
    window, tol = _settling_from_metadata(rec.metadata, warnings)
    criteria = _criteria_from_metadata(rec.metadata, warnings)
    if criteria is None:            # as for the track: the packaged (or --config) file's
        from .config import load_settling
        criteria = load_settling(config_path)
        window, tol = criteria.window_periods, criteria.tolerance
        notes.append("the recording has no settling.* criteria; points are decided by those "
                     f"of {'--config ' + config_path if config_path else 'the packaged config'}")
    waits = {}                      # namespace -> ReflectionWaits of its track
    if criteria is not None:
        from .steady import ReflectionWaits
        for ns, cfg in configs.items():
            try:
                waits[ns] = ReflectionWaits(cfg.model(), criteria)
            except RailpadSimError:
                pass

    # ---- group and fit
    groups: dict = {}
    for b in batches:
        groups.setdefault((b.namespace, b.command, b.load_start_step), []).append(b)
    damaged = _damaged_groups(batches, times, rec.damaged_chunks)
    points = []
    superseded = 0
    # in order of arrival: a restarted track_node counts steps from 0 again, so a later run of
    # the same command can have a smaller load_start_step than the one it supersedes
    keys = sorted(groups, key=lambda k: k[0])      # stable: arrival order within a namespace
    last = {(k[0], k[1]): i for i, k in enumerate(keys)}
    for i, (ns, cmd, start) in enumerate(keys):
        group = groups[(ns, cmd, start)]
        p0, p1, f0 = cmd
        if p1 == 0 or f0 <= 0:
            continue
        if last[(ns, cmd)] != i:
            superseded += 1          # the same command sent again: the last run counts
            continue
        if (ns, cmd, start) in damaged:
            warnings.append(f"{ns or '/'}: point P0 {p0:g} N, P1 {p1:g} N, f0 {f0:g} Hz "
                            f"(from step {start}) excluded: some of its samples were in a "
                            "damaged chunk")
            continue
        dts = {b.dt_s for b in group}
        if len(dts) > 1:
            warnings.append(f"{ns or '/'}: P0 {p0:g} N, f0 {f0:g} Hz: batches disagree on dt_s "
                            f"({sorted(dts)}); using {group[0].dt_s:g} s")
        point, why = steady_point(group, window, tol, criteria,
                                  waits[ns](f0) if ns in waits else 0.0)
        if point is None:
            warnings.append(f"{ns or '/'}: point P0 {p0:g} N, P1 {p1:g} N, f0 {f0:g} Hz "
                            f"(from step {start}) skipped: {why}")
            continue
        if point.gaps:
            warnings.append(f"{ns or '/'}: point P0 {p0:g} N, f0 {f0:g} Hz: {point.gaps} "
                            f"sample(s) missing")
        points.append(point)
    points.sort(key=lambda p: (p.namespace, p.static_load_N, p.frequency_Hz, p.load_start_step))
    if superseded:
        notes.append(f"{superseded} run(s) of a command were cut short by the same command "
                     "sent again; only the last run of each is analysed")
    if not points:
        warnings.append("no harmonic load point (P1 != 0, f0 > 0) with enough samples")
    unsettled = [p for p in points if not p.settled]
    if unsettled:
        warnings.append(f"{len(unsettled)} of {len(points)} point(s) not settled to "
                        f"{tol:g} (see the 'change' column)")

    unmatched = _match_online(points, results)
    _add_fe(points, configs, warnings)

    loads_by_ns: dict = {}
    for b in batches:
        loads_by_ns.setdefault(b.namespace, set()).add(b.static_load_N)
    never = sorted({(ns, p0) for ns, p0 in commands_P0
                    if ns in loads_by_ns and p0 not in loads_by_ns[ns]})
    for ns, p0 in never:
        notes.append(f"{_ns(ns)}: a command with static load {p0:g} N was sent but no sample "
                     "was taken under it (rejected by the track node, or the run ended)")
    if len(namespaces) == 1:        # results carry no namespace
        loads_by_ns[namespaces[0]].update(r["static_load_N"] for r in results)
    tables = _static_tables(configs, loads_by_ns, pads)
    counts = {t: info.message_count for t, info in sorted(rec.topics.items())}
    return RunAnalysis(path=rec.path, config_source=source, configs=configs,
                       window_periods=window, tolerance=tol, namespaces=namespaces,
                       points=points, static_tables=tables, online_results=results,
                       unmatched_online=unmatched, warnings=warnings, notes=notes,
                       truncated=rec.truncated, message_counts=counts,
                       damaged=bool(rec.damaged_chunks),
                       planned_points=_planned_points(rec.metadata), passes=passes)


def _damaged_groups(batches, times, damaged_chunks) -> set:
    """Keys (namespace, command, load_start_step) of the points that may have had samples in
    a damaged chunk: per namespace, those of the last batch before and the first after it
    (a namespace's batches are consecutive, so a point reaching into it is one of them)."""
    out: set = set()
    for _, t0, t1 in damaged_chunks:
        before: dict = {}
        after: dict = {}
        for b, t in zip(batches, times):
            if t < t0 and (b.namespace not in before or t >= before[b.namespace][0]):
                before[b.namespace] = (t, b)
            if t > t1 and (b.namespace not in after or t < after[b.namespace][0]):
                after[b.namespace] = (t, b)
        for _, b in list(before.values()) + list(after.values()):
            out.add((b.namespace, b.command, b.load_start_step))
    return out


def _same(a: float, b: float) -> bool:
    return abs(a - b) <= 1e-9 * max(abs(a), abs(b), 1.0)


def _match_online(points: list, results: list) -> list:
    """Attach each online result to the recomputed point it belongs to (same P0, f0 and P1;
    the nearest receptance when several namespaces ran the same point). Returns the results
    that match no point."""
    unmatched = []
    free = list(points)
    for r in results:
        cands = [p for p in free if _same(p.static_load_N, r["static_load_N"])
                 and _same(p.frequency_Hz, r["frequency_Hz"])
                 and (not math.isfinite(r["amplitude_N"])
                      or _same(p.amplitude_N, r["amplitude_N"]))]
        if not cands:
            unmatched.append(r)
            continue
        h_on = r["amplitude_m_per_N"] * np.exp(1j * np.radians(r["phase_deg"]))
        best = min(cands, key=lambda p: abs(p.receptance_m_per_N - h_on)
                   if np.isfinite(h_on) else 0.0)
        best.online = r
        free.remove(best)
    return unmatched


def _add_fe(points: list, configs: dict, warnings: list) -> None:
    """Frequency-domain receptance of the linearised FE model at every point."""
    from .frequency import fe_receptance
    from .linear import linearise
    from .static import solve_static
    cache: dict = {}
    for p in points:
        cfg = configs[p.namespace]
        key = (cfg, p.static_load_N)
        if key not in cache:
            model = cfg.model()
            try:
                cache[key] = linearise(model, solve_static(model, p.static_load_N, cfg.newton))
            except RailpadSimError as exc:
                cache[key] = None
                warnings.append(f"no frequency-domain comparison at P0 {p.static_load_N:g} N: "
                                f"{exc}")
        lin = cache[key]
        if lin is not None:
            p.fe_receptance_m_per_N = complex(fe_receptance(lin.system, lin.load_dof,
                                                            [p.frequency_Hz])[0])


def _static_tables(configs: dict, loads_by_ns: dict, pads: int) -> list:
    """One Tables 1/2 pair per distinct track configuration."""
    from .static import solve_static
    by_config: dict = {}
    for ns, cfg in configs.items():
        entry = by_config.setdefault(cfg, (cfg, [], set()))
        entry[1].append(ns)
        entry[2].update(loads_by_ns.get(ns, ()))
    tables = []
    for cfg, nss, loads in by_config.values():
        model = cfg.model()
        mid = model.middle_pad
        rows = list(range(mid, min(mid + pads, model.n_pads)))
        loads = sorted(loads)
        pre = [[None] * len(loads) for _ in rows]
        stiff = [[None] * len(loads) for _ in rows]
        errors = {}
        for c, p0 in enumerate(loads):
            try:
                st = solve_static(model, p0, cfg.newton)
            except RailpadSimError as exc:
                errors[p0] = str(exc)
                continue
            for r, j in enumerate(rows):
                pre[r][c] = float(st.preload_N[j])
                stiff[r][c] = float(st.stiffness_N_per_m[j])
        tables.append(StaticTable(namespaces=sorted(nss), static_loads_N=loads,
                                  x_m=[float(model.pad_x_m[j] - model.load_x_m) for j in rows],
                                  preload_N=pre, stiffness_N_per_m=stiff, errors=errors))
    return tables


# --------------------------------------------------------------------------- comparison


@dataclasses.dataclass
class Comparison:
    a: RunAnalysis
    b: RunAnalysis
    pairs: list                   # (point A, point B), sorted by (load, frequency)
    notes: list

    def rows(self) -> list:
        out = []
        for pa, pb in self.pairs:
            ratio = pb.receptance_m_per_N / pa.receptance_m_per_N
            out.append({"static_load_N": pa.static_load_N, "frequency_Hz": pa.frequency_Hz,
                        "amplitude_A_m_per_N": pa.amplitude_m_per_N, "phase_A_deg": pa.phase_deg,
                        "amplitude_B_m_per_N": pb.amplitude_m_per_N, "phase_B_deg": pb.phase_deg,
                        "difference_dB": _dB(abs(ratio)),
                        "difference_deg": float(np.degrees(np.angle(ratio)))})
        return out


COMPARE_COLUMNS = ("static_load_N", "frequency_Hz", "amplitude_A_m_per_N", "phase_A_deg",
                   "amplitude_B_m_per_N", "phase_B_deg", "difference_dB", "difference_deg")


def _settledness(p: Point) -> tuple:
    """Sort key: settled points first, then by change (nan = too short, last)."""
    return (not p.settled, math.isnan(p.change), p.change if not math.isnan(p.change) else 0.0)


def _by_key(run: RunAnalysis, notes: list, label: str) -> dict:
    """(P0, f0) -> point; with several points per key (namespaces, repeats) the best settled."""
    out: dict = {}
    dup = 0
    for p in run.points:
        key = (round(p.static_load_N, 6), round(p.frequency_Hz, 9))
        if key in out:
            dup += 1
            if _settledness(p) < _settledness(out[key]):
                out[key] = p
        else:
            out[key] = p
    if dup:
        notes.append(f"run {label} has {dup} repeated (static load, frequency) point(s) "
                     f"(several namespaces or repeats); the best settled one is compared")
    return out


def compare_runs(a: RunAnalysis, b: RunAnalysis) -> Comparison:
    notes: list = []
    ka, kb = _by_key(a, notes, "A"), _by_key(b, notes, "B")
    common = sorted(set(ka) & set(kb))
    if not common:
        raise AnalysisError(f"{a.path} and {b.path} have no (static load, frequency) point in "
                            f"common")
    only = len(set(ka) ^ set(kb))
    if only:
        notes.append(f"{only} point(s) are in only one of the runs and are not compared")
    return Comparison(a, b, [(ka[k], kb[k]) for k in common], notes)


# --------------------------------------------------------------------------- text output


def _ns(ns: str) -> str:
    return ns or "/"


def format_static(table: StaticTable) -> list:
    lines = [f"static state (solve_static on the stored track configuration; namespaces "
             f"{', '.join(_ns(n) for n in table.namespaces)})"]
    head = "  " + f"{'x (m)':>7}" + "".join(f"{p / 1e3:>10g} kN" for p in table.static_loads_N)
    for title, values, scale, fmt in (
            ("Table 1: pad preload (kN) by pad position from the load (rows) and static "
             "load (columns)", table.preload_N, 1e-3, "{:13.2f}"),
            ("Table 2: pad stiffness k_t (MN/m) by pad position from the load (rows) and "
             "static load (columns)", table.stiffness_N_per_m, 1e-6, "{:13.2f}")):
        lines += ["", title, head]
        for x, row in zip(table.x_m, values):
            lines.append("  " + f"{x:7.2f}" + "".join(
                fmt.format(v * scale) if v is not None else f"{'n/a':>13}" for v in row))
    for p0, err in table.errors.items():
        lines.append(f"  P0 {p0:g} N: {err}")
    return lines


def format_run(run: RunAnalysis, online_tolerance: float = DEFAULT_ONLINE_TOLERANCE,
               top: int = 5) -> str:
    from .pass_analysis import format_passes
    lines = [f"recording {run.path}" + (" (truncated)" if run.truncated else "")]
    if run.passes and not run.points and not run.online_results:
        return "\n".join(lines + format_passes(run.passes))
    lines.append(f"  track configuration: {run.config_source}")
    lines.append(f"  namespaces: {', '.join(_ns(n) for n in run.namespaces)}; "
                 f"{len(run.points)} harmonic point(s); fit over the last "
                 f"{run.window_periods} period(s), settled when change <= {run.tolerance:g}")
    for note in run.notes:
        lines.append(f"  note: {note}")
    if run.points:
        lines += ["", "points recomputed from the load-point samples:",
                  f"  {'ns':<10} {'P0 (kN)':>8} {'f0 (Hz)':>9} {'amp (m/N)':>11} "
                  f"{'amp (dB)':>9} {'phase':>8} {'samples/T':>9} {'periods':>8} "
                  f"{'change':>9} {'settled':>7} {'FE dev %':>9} {'FE dev deg':>10}"]
        for p in run.points:
            fe = p.fe_deviation()
            lines.append(
                f"  {_ns(p.namespace):<10} {p.static_load_N / 1e3:8g} {p.frequency_Hz:9.4g} "
                f"{p.amplitude_m_per_N:11.4e} {_dB(p.amplitude_m_per_N):9.2f} "
                f"{p.phase_deg:8.2f} {p.samples_per_period:9.2f} {p.periods:8.1f} "
                f"{p.change:9.2e} {'yes' if p.settled else 'NO':>7} "
                + (f"{100 * fe['amplitude_rel']:9.3f} {fe['phase_deg']:10.3f}" if fe else
                   f"{'n/a':>9} {'n/a':>10}"))
    # online results
    lines.append("")
    if not run.online_results:
        lines.append("online results: none recorded (no /sweep/results)")
    else:
        diffs = run.online_differences(online_tolerance)
        matched = sum(p.online is not None for p in run.points)
        lines.append(f"online results: {len(run.online_results)} recorded, {matched} matched to "
                     f"recomputed points; {len(diffs)} differ by more than "
                     f"{online_tolerance:g} (relative, complex)")
        for p in diffs:
            d = p.online_difference()
            lines.append(f"  {_ns(p.namespace)} P0 {p.static_load_N / 1e3:g} kN, f0 "
                         f"{p.frequency_Hz:g} Hz: online {p.online['amplitude_m_per_N']:.5e} m/N "
                         f"{p.online['phase_deg']:.3f} deg, recomputed {p.amplitude_m_per_N:.5e}"
                         f" m/N {p.phase_deg:.3f} deg (amplitude {100 * d['amplitude_rel']:+.3f} "
                         f"%, phase {d['phase_deg']:+.3f} deg)")
        for r in run.unmatched_online:
            lines.append(f"  online result P0 {r['static_load_N']:g} N, f0 "
                         f"{r['frequency_Hz']:g} Hz has no recorded samples")
    # FE comparison
    worst = run.max_fe_deviation()
    lines.append("")
    if worst is None:
        lines.append("frequency-domain comparison: none (no point could be compared)")
    else:
        lines.append(f"frequency-domain comparison (fe_receptance of the linearised model): "
                     f"largest deviations amplitude {100 * worst['amplitude_rel']:.3f} % "
                     f"({worst['amplitude_dB']:.3f} dB), phase {worst['phase_deg']:.3f} deg")
        for p in run.fe_deviations()[:top]:
            d = p.fe_deviation()
            lines.append(f"  {_ns(p.namespace)} P0 {p.static_load_N / 1e3:g} kN, f0 "
                         f"{p.frequency_Hz:g} Hz: amplitude {100 * d['amplitude_rel']:+.3f} % "
                         f"({d['amplitude_dB']:+.4f} dB), phase {d['phase_deg']:+.3f} deg"
                         + ("" if p.settled else " (not settled)"))
    for t in run.static_tables:
        lines.append("")
        lines += format_static(t)
    if run.passes:
        lines += [""] + format_passes(run.passes)
    return "\n".join(lines)


def format_comparison(cmp: Comparison) -> str:
    rows = cmp.rows()
    lines = [f"A: {cmp.a.path} ({cmp.a.config_source})",
             f"B: {cmp.b.path} ({cmp.b.config_source})"]
    for note in cmp.notes:
        lines.append(f"note: {note}")
    lines += ["", f"differences B - A at {len(rows)} common point(s):",
              f"  {'P0 (kN)':>8} {'f0 (Hz)':>9} {'A (dB)':>9} {'B (dB)':>9} {'dB':>8} "
              f"{'A (deg)':>9} {'B (deg)':>9} {'deg':>8}"]
    for r in rows:
        lines.append(f"  {r['static_load_N'] / 1e3:8g} {r['frequency_Hz']:9.4g} "
                     f"{_dB(r['amplitude_A_m_per_N']):9.2f} "
                     f"{_dB(r['amplitude_B_m_per_N']):9.2f} "
                     f"{r['difference_dB']:+8.3f} {r['phase_A_deg']:9.2f} "
                     f"{r['phase_B_deg']:9.2f} {r['difference_deg']:+8.3f}")
    big_db = max(rows, key=lambda r: abs(r["difference_dB"]))
    big_deg = max(rows, key=lambda r: abs(r["difference_deg"]))
    lines.append(f"largest difference: {big_db['difference_dB']:+.3f} dB at P0 "
                 f"{big_db['static_load_N'] / 1e3:g} kN, {big_db['frequency_Hz']:g} Hz; "
                 f"{big_deg['difference_deg']:+.3f} deg at P0 "
                 f"{big_deg['static_load_N'] / 1e3:g} kN, {big_deg['frequency_Hz']:g} Hz")
    for label, run in (("A", cmp.a), ("B", cmp.b)):
        for t in run.static_tables:
            lines += ["", f"run {label}:"] + format_static(t)
    return "\n".join(lines)


# --------------------------------------------------------------------------- plots


def _planned_points(metadata: dict) -> Optional[int]:
    """The number of points the recorded sweep planned (its metadata 'sweep.points')."""
    sweep = metadata.get("sweep")
    n = sweep.get("points") if isinstance(sweep, dict) else None
    return n if isinstance(n, int) and n > 0 else None


def plot_comparison(path: str, cmp: Comparison) -> None:
    """Amplitude and phase of both runs (A solid, B dashed) and their differences."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = cmp.rows()
    loads = list(dict.fromkeys(r["static_load_N"] for r in rows))
    fig, axes = plt.subplots(2, 2, sharex=True, figsize=(12, 7))
    (ax_a, ax_d), (ax_p, ax_q) = axes
    for i, p0 in enumerate(loads):
        sel = sorted((r for r in rows if r["static_load_N"] == p0),
                     key=lambda r: r["frequency_Hz"])
        f = [r["frequency_Hz"] for r in sel]
        color = f"C{i % 10}"
        lab = f"P0 = {p0 / 1e3:g} kN"
        ax_a.plot(f, [_dB(r["amplitude_A_m_per_N"]) for r in sel], "-", color=color,
                  label=lab + " (A)")
        ax_a.plot(f, [_dB(r["amplitude_B_m_per_N"]) for r in sel], "--",
                  color=color, label=lab + " (B)")
        ax_p.plot(f, [r["phase_A_deg"] for r in sel], "-", color=color)
        ax_p.plot(f, [r["phase_B_deg"] for r in sel], "--", color=color)
        ax_d.plot(f, [r["difference_dB"] for r in sel], "-o", ms=3, color=color, label=lab)
        ax_q.plot(f, [r["difference_deg"] for r in sel], "-o", ms=3, color=color)
    ax_a.set_ylabel("amplitude (dB re 1 m/N)")
    ax_p.set_ylabel("phase (deg)")
    ax_d.set_ylabel("B - A (dB)")
    ax_q.set_ylabel("B - A (deg)")
    for ax in (ax_p, ax_q):
        ax.set_xlabel("frequency (Hz)")
    for ax in axes.ravel():
        ax.grid(True, alpha=0.3)
    ax_a.legend(fontsize=7)
    ax_d.legend(fontsize=7)
    ax_a.set_title(f"A: {Path(cmp.a.path).name} (solid), B: {Path(cmp.b.path).name} (dashed)")
    ax_d.set_title("differences B - A")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


# --------------------------------------------------------------------------- command line


def _output(kind: str, path: str, write) -> None:
    from .cli import UsageError
    try:
        write()
    except OSError as exc:
        raise UsageError(f"argument --{kind}: cannot write {path} "
                         f"({exc.strerror or exc})") from None


def _print(text: str) -> None:
    """Print to stdout; a closed pipe (``| head``) ends the output quietly."""
    try:
        print(text, flush=True)
    except BrokenPipeError:
        devnull = open(os.devnull, "w")
        os.dup2(devnull.fileno(), sys.stdout.fileno())


def _warn(run_label: str, run: RunAnalysis) -> None:
    for w in run.warnings:
        print(f"railpad-sim: warning: {run_label}{w}", file=sys.stderr)


#: exit code of ``analyze`` when a chunk of a recording failed its CRC (its points excluded)
EXIT_DAMAGED = 1


def cmd_analyze(args) -> int:
    from .cli import UsageError
    from . import report
    if args.top < 0:
        raise UsageError(f"argument --top: {args.top} is not allowed: an integer >= 0")
    if args.pads < 1:
        raise UsageError(f"argument --pads: {args.pads} is not allowed: an integer >= 1")
    for path, arg in ((args.csv, "--csv"), (args.plot, "--plot")):
        if path:        # before the reading and solving, not after
            report.check_output_path(path, arg, plot=arg == "--plot")
    if args.compare:
        if args.run:
            raise UsageError(f"argument --compare: not allowed with RUN.mcap ({args.run}); "
                             "give either RUN.mcap or --compare A.mcap B.mcap")
        a = analyze_recording(args.compare[0], args.config, args.pads)
        b = analyze_recording(args.compare[1], args.config, args.pads)
        _warn("A: ", a)
        _warn("B: ", b)
        cmp = compare_runs(a, b)
        if args.csv:
            def write():
                import csv
                with open(args.csv, "w", newline="") as fh:
                    w = csv.writer(fh)
                    w.writerow(COMPARE_COLUMNS)
                    for r in cmp.rows():
                        w.writerow([repr(float(r[c])) for c in COMPARE_COLUMNS])
            _output("csv", args.csv, write)
        if args.plot:
            _output("plot", args.plot, lambda: plot_comparison(args.plot, cmp))
        if args.json:
            _print(json.dumps({"A": a.to_json(args.tolerance), "B": b.to_json(args.tolerance),
                              "differences": cmp.rows(), "notes": cmp.notes}))
        else:
            _print(format_comparison(cmp))
        return EXIT_DAMAGED if a.damaged or b.damaged else 0
    if not args.run:
        raise UsageError("argument RUN.mcap: required (or --compare A.mcap B.mcap)")
    run = analyze_recording(args.run, args.config, args.pads)
    _warn("", run)
    cols = run.columns()
    if args.csv:
        _output("csv", args.csv, lambda: report.write_csv(args.csv, *cols))
    if args.plot:
        from .pass_analysis import plot_passes
        if not run.points and not run.passes:
            raise UsageError(f"argument --plot: {run.path} has no harmonic point or wheel "
                             "pass to plot")
        if run.points:
            _output("plot", args.plot, lambda: report.plot_run(args.plot, run))
        if run.passes:      # beside the receptance plot, or in its place
            stem, ext = os.path.splitext(args.plot)
            where = f"{stem}_passes{ext or '.png'}" if run.points else args.plot
            _output("plot", where, lambda: plot_passes(where, run.passes))
    if args.json:
        _print(json.dumps(run.to_json(args.tolerance)))
    else:
        _print(format_run(run, args.tolerance, args.top))
    return EXIT_DAMAGED if run.damaged else 0


def register(sub):
    """Add the ``analyze`` subcommand to ``railpad-sim``'s subparsers."""
    a = sub.add_parser(
        "analyze", help="recompute and check the receptance of a recorded sweep (MCAP)",
        description="Recompute amplitude and phase of every (static load, frequency) point of a "
                    "sweep recording from its raw load-point samples, compare them with the "
                    "online results and the frequency-domain solution, and report the static "
                    "state (pad preloads and stiffnesses, paper Tables 1 and 2); per recorded "
                    "wheel pass, the peak and RMS contact force, the dynamic amplification "
                    "and the contact-force spectrum against the sleeper-passing frequency v/d.",
        usage="railpad-sim analyze RUN.mcap [--csv FILE] [--plot FILE] [--json] [--pads K]\n"
              "                          [--tolerance REL] [--top N]\n"
              "       railpad-sim analyze --compare A.mcap B.mcap [--csv FILE] [--plot FILE] "
              "[--json]")
    a.add_argument("run", nargs="?", metavar="RUN.mcap",
                   help="recording (an .mcap file or a rosbag2 directory holding one)")
    a.add_argument("--compare", nargs=2, metavar=("A.mcap", "B.mcap"),
                   help="compare two runs at their common (static load, frequency) points")
    a.add_argument("--csv", metavar="FILE",
                   help="write the recomputed points (columns as 'receptance'; with --compare: "
                        "both runs and their differences)")
    a.add_argument("--plot", metavar="FILE", help="write a PNG plot here (wheel passes: their "
                   "contact-force spectra with v/d marked, in *_passes.png beside a "
                   "receptance plot)")
    a.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    a.add_argument("--pads", type=int, default=6, metavar="K",
                   help="pads from the load in the static tables (default 6)")
    a.add_argument("--tolerance", type=_positive("tolerance"), default=DEFAULT_ONLINE_TOLERANCE,
                   metavar="REL", help="relative difference from the online results that is "
                                       f"reported (default {DEFAULT_ONLINE_TOLERANCE:g})")
    a.add_argument("--top", type=int, default=5, metavar="N",
                   help="largest frequency-domain deviations listed (default 5)")
    from .cli import add_config_option
    add_config_option(a)
    a.set_defaults(func=cmd_analyze)


def _positive(name: str):
    def parse(text: str) -> float:
        import argparse
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not (math.isfinite(value) and value > 0):
            raise argparse.ArgumentTypeError(f"{text!r} is not allowed: a finite number > 0")
        return value
    parse.__name__ = name
    return parse
