"""``railpad-sim analyze``: the receptance of a recorded sweep, recomputed from its raw samples.

A sweep recording (MCAP, ROS 2 profile, see :mod:`railpad_sim.recording`) holds, per track
namespace ``<ns>``, the load commands and the load-point samples the track node published
(``<ns>/load_point/samples``, layout in :mod:`railpad_sim.wire.samples`), the online results of
the sweep (``/sweep/results``) and a ``railpad_sim`` metadata record with the configuration.

The analysis trusts only the raw samples, read as a stream (:class:`railpad_sim.recording.
RecordingStream`: the memory of one chunk and of the points' windows, whatever the file's
length) and decoded by :mod:`railpad_sim.wire` (message layouts 2 and 1):

1. samples are grouped by (namespace, load command, ``load_start_step``): one group per driven
   point; groups with ``P1 != 0`` and ``f0 > 0`` are harmonic points; gaps in the step numbers
   are counted (:class:`railpad_sim.wire.samples.GapCheck`) and warned about;
2. on each, the sweep's own decision: the samples go batch by batch, as the sweep fed them,
   into :class:`railpad_sim.streaming.PointEstimator` (the one settling engine,
   :mod:`railpad_sim.settling`) with the recording's ``settling.*`` (or the packaged or
   ``--config`` file's) and the track's end-reflection wait: the same checks at the same
   steps, so the same numbers and the same "settled". Where the samples end before a decision
   (an interrupted run): :func:`railpad_sim.steady.fit_harmonic` over the last
   ``settling.window_periods`` whole periods on times ``(step - load_start_step) dt`` gives
   the receptance ``H = (A + i B) / P1``; the same fit one period earlier gives the
   settledness ``change = |z1 - z0| / |z1|`` (settled when ``<= settling.tolerance``). Windows
   are chosen in time, so a non-integer number of samples per period is fine;
3. the recomputed points are compared with the online results (differences beyond a
   tolerance are reported) and with the frequency-domain solution of the linearised FE model of
   the stored track configuration (:func:`railpad_sim.frequency.fe_receptance`);
4. the static state of each static load of the run (pad preloads and stiffnesses against pad
   position, the paper's Tables 1 and 2) is recomputed with :func:`solve_static`.

Wheel passes (``<ns>/wheel_pass/samples``, :mod:`railpad_sim.wire.wheels`) are reported per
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
from typing import Any

import numpy as np

from .errors import RailpadSimError
from .steady import ReceptanceView, SteadyState
from .wire import results as wire_results
from .wire import samples as wire_samples
from .wire.transfer import TOPIC as TRANSFER_SAMPLES
from .wire.wheels import COMMAND_TOPIC as WHEEL_COMMAND
from .wire.wheels import SAMPLES_TOPIC as WHEEL_SAMPLES

SAMPLES = wire_samples.TOPIC
COMMAND = "load_command"
RESULTS = wire_results.TOPIC
#: topic suffixes (after ``<ns>/``) a railpad_sim recording may hold
TRACK_TOPICS = (SAMPLES, COMMAND, "rail/displacement", "pads/force", "rail/node_positions",
                "pads/positions", WHEEL_COMMAND, WHEEL_SAMPLES, TRANSFER_SAMPLES)

DEFAULT_WINDOW_PERIODS = 2
DEFAULT_TOLERANCE = 1e-4
#: relative difference |H - H_online| / |H_online| beyond which an online result is reported
DEFAULT_ONLINE_TOLERANCE = 1e-3


class AnalysisError(RailpadSimError):
    """A recording cannot be analysed (no railpad_sim topics, nothing in common, ...)."""


# --------------------------------------------------------------------------- data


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
    #: the samples stop before the sweep's decision (an interrupted run): fitted over the
    #: last ones; unless that fit settled, "not run" (to its end), not "not settled"
    cut_short: bool = False
    fe_receptance_m_per_N: complex | None = None
    online: dict | None = None  # the matching /sweep/results entry, if any

    @property
    def samples_per_period(self) -> float:
        return 1.0 / (self.frequency_Hz * self.dt_s)

    def fe_deviation(self) -> dict | None:
        """Amplitude ratio (relative, dB) and phase difference (deg) against the FE solution."""
        if self.fe_receptance_m_per_N is None:
            return None
        ratio = self.receptance_m_per_N / self.fe_receptance_m_per_N
        return {"amplitude_rel": abs(ratio) - 1.0, "amplitude_dB": _dB(abs(ratio)),
                "phase_deg": float(np.degrees(np.angle(ratio))),
                "complex_rel": abs(ratio - 1.0)}

    def online_difference(self) -> dict | None:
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
               "cut_short": self.cut_short,
               "periods": self.periods, "samples_per_period": self.samples_per_period,
               "n_samples": self.n_samples, "gaps": self.gaps,
               "load_start_step": self.load_start_step, "dt_s": self.dt_s}
        fe = self.fe_deviation()
        if fe is not None:
            assert self.fe_receptance_m_per_N is not None     # fe_deviation() needs it
            out["fe_amplitude_m_per_N"] = abs(self.fe_receptance_m_per_N)
            out["fe_phase_deg"] = float(np.degrees(np.angle(self.fe_receptance_m_per_N)))
            out["fe_deviation"] = {k: _num(v) for k, v in fe.items()}
        if self.online is not None:
            diff = self.online_difference()
            assert diff is not None                     # it is None only without online
            out["online"] = {k: _num(v) for k, v in self.online.items()}
            out["online_difference"] = {k: _num(v) for k, v in diff.items()}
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
    planned_points: int | None = None  # the sweep's points (its metadata), if recorded
    passes: list = dataclasses.field(default_factory=list)   # pass_analysis.PassStatistics
    #: EN 15461 decay rates from recorded transfer samples (decay_analysis.RecordedDecay)
    decay: Any = None

    def speed_rows(self) -> list:
        """The table over speeds: per (static load, speed) the last complete pass without
        missing steps (:func:`railpad_sim.pass_analysis.speed_rows`)."""
        from .pass_analysis import speed_rows
        return speed_rows(p.to_json() for p in self.passes
                          if p.complete and not p.missing_steps)

    # ---- derived
    def online_differences(self, tolerance: float = DEFAULT_ONLINE_TOLERANCE) -> list:
        return [p for p in self.points
                if p.online is not None and not (p.online_difference()["complex_rel"] <= tolerance)]

    def fe_deviations(self) -> list:
        """Points with an FE solution, largest complex deviation first."""
        pts = [p for p in self.points if p.fe_receptance_m_per_N is not None]
        return sorted(pts, key=lambda p: -p.fe_deviation()["complex_rel"])

    def max_fe_deviation(self) -> dict | None:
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
                "speed_table": self.speed_rows(),
                "decay": None if self.decay is None else self.decay.to_json(),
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


def _decode(stream, m, read_cdr, read_msg):
    """A recorded message read by a wire module: from its CDR bytes, else (another
    encoding) from mcap_ros2's decoding of it; ValueError if neither reads it."""
    try:
        return read_cdr(m.data)
    except ValueError as exc:
        msg = stream.decoded(m)
        if msg is None:
            raise ValueError(str(exc)) from None
        return read_msg(msg)


def _namespace_of(topic: str, suffix: str) -> str | None:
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


def _configs_from_metadata(metadata: dict, namespaces: list, config_path: str | None,
                           notes: list):
    """(namespace -> TrackConfig, description of where it came from)."""
    from .config import TrackConfig, default_config_path, load_track_config
    from .errors import ConfigError
    tracks = metadata.get("tracks")
    per_ns = tracks if isinstance(tracks, dict) else {}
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


class PointSamples:
    """The samples of one point (namespace, command, ``load_start_step``) as they stream in.

    With the sweep's ``criteria`` (SettlingCriteria, from the recording) and the track's end
    reflection wait, the samples go batch by batch into the sweep's own estimator
    (:class:`railpad_sim.streaming.PointEstimator`), so that a point the sweep settled is
    settled here, with the same numbers. Without them, or where the samples end before a
    decision (an interrupted run), :meth:`point` fits over the last ``window_periods`` whole
    periods of load time and over the same window one period earlier, from the tail of
    samples kept for it: the memory is bounded by the windows, not by the point's length.
    Steps at or before the latest one seen are taken as re-sent and dropped; steps missing
    are counted (``gaps``).
    """

    def __init__(self, namespace: str, batch, window_periods: int = DEFAULT_WINDOW_PERIODS,
                 tolerance: float = DEFAULT_TOLERANCE, criteria=None,
                 wait_periods: float = 0.0):
        self.namespace, self.batch0 = namespace, batch
        self.window_periods, self.tolerance = window_periods, tolerance
        f0, p1, dt = batch.frequency_Hz, batch.amplitude_N, batch.dt_s
        harmonic = p1 != 0 and f0 > 0
        self.estimator = None
        if criteria is not None and harmonic:
            from .streaming import PointEstimator
            self.estimator = PointEstimator(f0, p1, dt, batch.load_start_step, criteria,
                                            wait_periods)
        # relative steps the end-of-samples fit reaches back from the last one
        self.reach = int(math.ceil((window_periods + 1) / (f0 * dt))) + 2 if harmonic else 0
        self.steps = np.empty(0, dtype=np.int64)
        self.y = np.empty(0)
        self.count = 0
        self.first: int | None = None
        self.last: int | None = None
        self.result: SteadyState | None = None

    def add(self, batch) -> None:
        r = batch.steps - self.batch0.load_start_step
        keep = r >= 0 if self.last is None else r > self.last
        if not keep.all():
            r, y = r[keep], batch.displacement_m[keep]
        else:
            y = batch.displacement_m
        if r.size == 0:
            return
        if self.first is None:
            self.first = int(r[0])
        self.last = int(r[-1])
        self.count += int(r.size)
        if self.estimator is not None and self.result is None:
            self.result = self.estimator.add(r + self.batch0.load_start_step, y)
            if self.result is not None:     # decided: the end-of-samples fit is not needed
                self.estimator, self.reach = None, 0
        if self.result is not None:
            self.steps, self.y = self.steps[-8:], self.y[-8:]
            return
        steps, ys = np.concatenate([self.steps, r]), np.concatenate([self.y, y])
        cut = np.searchsorted(steps, self.last - self.reach)
        self.steps, self.y = steps[cut:], ys[cut:]

    @property
    def gaps(self) -> int:
        if self.first is None or self.last is None:     # both set by the first samples
            return 0
        return self.last - self.first + 1 - self.count

    def point(self) -> tuple[Point | None, str | None]:
        """(point, None), or (None, the reason it cannot be fitted)."""
        b0 = self.batch0
        f0, p1, dt = b0.frequency_Hz, b0.amplitude_N, b0.dt_s
        if p1 == 0 or f0 <= 0:
            return None, "not a harmonic point"
        if self.count < 8:
            return None, f"only {self.count} samples"
        ss = self.result
        cut_short = False
        if ss is not None:          # decided where (and as) the sweep decided
            receptance, change, settled = ss.receptance_m_per_N, ss.change, ss.settled
            periods = float(ss.periods)
        else:
            cut_short = self.estimator is not None      # the sweep's criteria, undecided
            fitted = self._fit_end()
            if isinstance(fitted, str):
                return None, fitted
            receptance, change, settled, periods = fitted
        return Point(namespace=self.namespace, static_load_N=b0.static_load_N, amplitude_N=p1,
                     frequency_Hz=f0, load_start_step=b0.load_start_step, dt_s=dt,
                     receptance_m_per_N=receptance, change=change, periods=periods,
                     settled=settled, n_samples=self.count, gaps=self.gaps,
                     cut_short=cut_short), None

    def _fit_end(self):
        """(receptance, change, settled, periods) of the end-of-samples fit, or why not."""
        from .steady import fit_harmonic
        b0 = self.batch0
        f0, p1, dt = b0.frequency_Hz, b0.amplitude_N, b0.dt_s
        t, y = self.steps * dt, self.y
        period = 1.0 / f0
        eps = 1e-6 * dt
        t_end = t[-1]
        periods = t_end / period
        window_periods = self.window_periods
        win = window_periods * period
        spp = period / dt
        if t_end + eps < win or spp * window_periods < 4:
            return (f"only {periods:.3g} load periods recorded, a fit needs "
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
        return z1 / p1, change, bool(change <= self.tolerance), periods


def steady_point(namespace: str, batches: list, window_periods: int = DEFAULT_WINDOW_PERIODS,
                 tolerance: float = DEFAULT_TOLERANCE, criteria=None,
                 wait_periods: float = 0.0) -> tuple[Point | None, str | None]:
    """Receptance of one group of sample batches (same namespace, command and
    load_start_step; :class:`railpad_sim.wire.samples.SampleBatch`), taken in step order:
    :class:`PointSamples` fed with them."""
    batches = sorted(batches, key=lambda b: b.first_step)
    acc = PointSamples(namespace, batches[0], window_periods, tolerance, criteria,
                       wait_periods)
    for b in batches:
        acc.add(b)
    return acc.point()


# --------------------------------------------------------------------------- analysis


class _Settings:
    """The track configurations, settling criteria and reflection waits of a recording, from
    its metadata (known from its first record on), made per namespace as namespaces appear."""

    def __init__(self, metadata: dict, config_path: str | None, warnings: list,
                 notes: list):
        self.metadata, self.config_path = metadata, config_path
        self.warnings, self.notes = warnings, notes
        self.configs: dict = {}
        self.waits: dict = {}
        self.source = ""
        self.window, self.tolerance = _settling_from_metadata(metadata, warnings)
        self.criteria = _criteria_from_metadata(metadata, warnings)
        if self.criteria is None:       # as for the track: the packaged (or --config) file's
            from .config import load_settling
            self.criteria = load_settling(config_path)
            self.window, self.tolerance = self.criteria.window_periods, self.criteria.tolerance
            where = f"--config {config_path}" if config_path else "the packaged config"
            notes.append("the recording has no settling.* criteria; points are decided by "
                         f"those of {where}")

    def config(self, namespace: str):
        """The namespace's TrackConfig (AnalysisError if the recording's is not usable)."""
        if namespace not in self.configs:
            notes: list = []
            configs, self.source = _configs_from_metadata(self.metadata, [namespace],
                                                          self.config_path, notes)
            self.notes.extend(n for n in notes if n not in self.notes)
            self.configs.update(configs)
            from .steady import ReflectionWaits
            try:
                self.waits[namespace] = ReflectionWaits(configs[namespace].model(),
                                                        self.criteria)
            except RailpadSimError:
                pass
        return self.configs[namespace]

    def wait(self, namespace: str, frequency_Hz: float) -> float:
        """Periods to wait for the end reflections of the namespace's track (0 if unknown)."""
        self.config(namespace)
        waits = self.waits.get(namespace)
        return waits(frequency_Hz) if waits is not None else 0.0


def analyze_recording(path, config_path: str | None = None, pads: int = 6) -> RunAnalysis:
    """Read and analyse one recording (see module docstring) as a stream: the memory needed
    is that of one chunk and of the points' windows, whatever the file's length. Raises
    RecordingError / AnalysisError (RailpadSimError) with a one-line message for anything
    unusable."""
    from .recording import RecordingStream
    stream = RecordingStream(path, decode=False)
    notes: list = []
    own_warnings: list = []
    settings: _Settings | None = None
    gaps = wire_samples.GapCheck()

    groups: dict = {}             # (namespace, command, load_start_step) -> PointSamples
    current: dict = {}            # namespace -> key of the group its batches go to now
    done: dict = {}               # key -> (point, why) of a group no more batches go to
    damaged: set = set()
    damage_after: list = []       # per damaged chunk: namespaces whose next batch is marked
    n_damaged = 0
    bad: dict = {}
    commands_P0 = set()
    results = []
    loads_by_ns: dict = {}
    n_batches = 0
    sample_topics: set = set()
    from .pass_analysis import PassStream
    wheel_passes = PassStream()   # a pass's batches kept until its final one
    for m in stream:
        if len(stream.damaged_chunks) > n_damaged:      # a damaged chunk just went by
            n_damaged = len(stream.damaged_chunks)
            damaged.update(current.values())
            damage_after.append(set())
        ns = _namespace_of(m.topic, SAMPLES)
        if ns is not None:
            sample_topics.add(m.topic)
            try:
                b = _decode(stream, m, wire_samples.from_cdr, wire_samples.from_msg)
            except ValueError as exc:
                bad.setdefault(m.topic, [0, str(exc)])[0] += 1
                continue
            if settings is None:
                settings = _Settings(stream.metadata, config_path, own_warnings, notes)
            n_batches += 1
            gaps.add(m.topic, b)
            loads_by_ns.setdefault(ns, set()).add(b.static_load_N)
            key = (ns, b.command, b.load_start_step)
            if key in done:         # the point was over (its namespace moved on): late samples
                continue
            group = groups.get(key)
            if group is None:
                group = groups[key] = PointSamples(
                    ns, b, settings.window, settings.tolerance, settings.criteria,
                    settings.wait(ns, b.frequency_Hz) if b.frequency_Hz > 0 else 0.0)
            if current.get(ns) != key:
                old = current.get(ns)
                if old is not None and old not in done:     # that point's samples are over
                    done[old] = groups[old].point()
                    groups[old] = None
                current[ns] = key
            for seen in damage_after:
                if ns not in seen:
                    seen.add(ns)
                    damaged.add(key)
            group.add(b)
        elif (wheel_ns := _namespace_of(m.topic, WHEEL_SAMPLES)) is not None:
            from .wire import wheels as wire_wheels
            try:
                wheel_passes.add(wheel_ns, _decode(
                    stream, m, wire_wheels.samples_from_cdr, wire_wheels.samples_from_msg))
            except ValueError as exc:
                bad.setdefault(m.topic, [0, str(exc)])[0] += 1
        elif _namespace_of(m.topic, RESULTS) is not None:
            try:
                results.append(_decode(stream, m, wire_results.from_cdr,
                                       wire_results.from_msg))
            except ValueError as exc:
                bad.setdefault(m.topic, [0, str(exc)])[0] += 1
        elif (command_ns := _namespace_of(m.topic, COMMAND)) is not None:
            from .wire import command as wire_command
            try:
                cmd = _decode(stream, m, wire_command.from_cdr, wire_command.from_msg)
                commands_P0.add((command_ns, cmd.static_load_N))
            except ValueError:
                bad.setdefault(m.topic, [0, "not a geometry_msgs/msg/Vector3"])[0] += 1
    warnings = list(stream.warnings) + own_warnings
    for topic, (n, why) in bad.items():
        warnings.append(f"{n} message(s) on {topic} skipped: {why}")
    if gaps.gaps:
        warnings.append(f"{gaps.lost} sample(s) missing from the recording in {gaps.gaps} "
                        f"gap(s) of the step numbers")

    # ---- which topics
    track_ns, result_topics = set(), []
    for topic in stream.topics:
        for suffix in TRACK_TOPICS:
            ns = _namespace_of(topic, suffix)
            if ns is not None:
                track_ns.add(ns)
                if suffix == SAMPLES:
                    sample_topics.add(topic)
        if _namespace_of(topic, RESULTS) is not None:
            result_topics.append(topic)
    cut = f" ({stream.warning})" if stream.truncated else ""
    if not track_ns and not result_topics:
        found = ", ".join(sorted(stream.topics)) or "no topics at all"
        raise AnalysisError(f"{stream.path} has none of the railpad_sim topics "
                            f"(<ns>/{SAMPLES}, <ns>/{COMMAND}, /{RESULTS}); found: {found}{cut}")
    passes = wheel_passes.statistics(warnings)
    if not sample_topics and passes:         # wheel passes only: no receptance to recompute
        counts = {t: info.message_count for t, info in sorted(stream.topics.items())}
        return RunAnalysis(path=stream.path, config_source="", configs={}, window_periods=0,
                           tolerance=0.0, namespaces=sorted({p.namespace for p in passes}),
                           points=[], static_tables=[], online_results=[],
                           unmatched_online=[], warnings=warnings, notes=notes,
                           truncated=stream.truncated, message_counts=counts,
                           damaged=bool(stream.damaged_chunks), passes=passes)
    if not sample_topics:
        raise AnalysisError(f"{stream.path} has no <ns>/{SAMPLES} topic: nothing to recompute "
                            f"the receptance from (topics: {', '.join(sorted(stream.topics))})"
                            f"{cut}")
    if not n_batches:
        raise AnalysisError(f"{stream.path} has no readable load-point sample batches on "
                            f"{', '.join(sorted(sample_topics))}{cut}")
    assert settings is not None         # made with the first batch
    namespaces = sorted(loads_by_ns)
    for ns in namespaces:
        settings.config(ns)
    configs, source = settings.configs, settings.source
    window, tol = settings.window, settings.tolerance

    # ---- the points
    points = []
    superseded = 0
    # in order of arrival: a restarted track_node counts steps from 0 again, so a later run of
    # the same command can have a smaller load_start_step than the one it supersedes
    keys = sorted(groups, key=lambda k: k[0])      # stable: arrival order within a namespace
    last = {(k[0], k[1]): i for i, k in enumerate(keys)}
    for i, key in enumerate(keys):
        ns, cmd, start = key
        p0, p1, f0 = cmd.static_load_N, cmd.amplitude_N, cmd.frequency_Hz
        if p1 == 0 or f0 <= 0:
            continue
        if last[(ns, cmd)] != i:
            superseded += 1          # the same command sent again: the last run counts
            continue
        if key in damaged:
            warnings.append(f"{ns or '/'}: point P0 {p0:g} N, P1 {p1:g} N, f0 {f0:g} Hz "
                            f"(from step {start}) excluded: some of its samples were in a "
                            "damaged chunk")
            continue
        point, why = done[key] if key in done else groups[key].point()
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
    if not points and not passes:      # a speed sweep's recording has passes instead
        warnings.append("no harmonic load point (P1 != 0, f0 > 0) with enough samples")
    unsettled = [p for p in points if not p.settled and not p.cut_short]
    if unsettled:
        warnings.append(f"{len(unsettled)} of {len(points)} point(s) not settled to "
                        f"{tol:g} (see the 'change' column)")
    cut_points = [p for p in points if p.cut_short and not p.settled]
    if cut_points:
        warnings.append(f"{len(cut_points)} of {len(points)} point(s) not run to their end (the "
                        "samples stop before the sweep's decision: an interrupted run); "
                        "'not run' in the table, fitted over their last samples")

    unmatched = _match_online(points, results)
    _add_fe(points, configs, warnings)

    never = sorted({(ns, p0) for ns, p0 in commands_P0
                    if ns in loads_by_ns and p0 not in loads_by_ns[ns]})
    for ns, p0 in never:
        notes.append(f"{_ns(ns)}: a command with static load {p0:g} N was sent but no sample "
                     "was taken under it (rejected by the track node, or the run ended)")
    if len(namespaces) == 1:        # results carry no namespace
        loads_by_ns[namespaces[0]].update(r["static_load_N"] for r in results)
    tables = _static_tables(configs, loads_by_ns, pads)
    counts = {t: info.message_count for t, info in sorted(stream.topics.items())}
    return RunAnalysis(path=stream.path, config_source=source, configs=configs,
                       window_periods=window, tolerance=tol, namespaces=namespaces,
                       points=points, static_tables=tables, online_results=results,
                       unmatched_online=unmatched, warnings=warnings, notes=notes,
                       truncated=stream.truncated, message_counts=counts,
                       damaged=bool(stream.damaged_chunks),
                       planned_points=_planned_points(stream.metadata), passes=passes,
                       decay=_decay(path, config_path, counts, warnings))


def _decay(path, config_path, counts: dict, warnings: list):
    """The decay rates of a recording with transfer samples (a second pass over the file,
    :func:`railpad_sim.decay_analysis.recorded_decay`), None without (or, warned, when they
    give none: the rest of the analysis stands)."""
    if not any(_namespace_of(t, TRANSFER_SAMPLES) is not None for t in counts):
        return None
    from .decay_analysis import recorded_decay
    try:
        return recorded_decay(path, config_path)
    except RailpadSimError as exc:
        warnings.append(f"no decay rate: {exc}")
        return None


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
        pre: list[list[float | None]] = [[None] * len(loads) for _ in rows]
        stiff: list[list[float | None]] = [[None] * len(loads) for _ in rows]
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


def _settled_text(p: Point, long: bool = False) -> str:
    """The table's word for a point: yes, NO (not settled), or not run (cut short)."""
    if p.settled:
        return "yes"
    return "not run" if p.cut_short else ("not settled" if long else "NO")


def format_run(run: RunAnalysis, online_tolerance: float = DEFAULT_ONLINE_TOLERANCE,
               top: int = 5) -> str:
    from .pass_analysis import format_passes, format_speed_table
    lines = [f"recording {run.path}" + (" (truncated)" if run.truncated else "")]
    if run.passes and not run.points and not run.online_results:
        return "\n".join(lines + format_passes(run.passes) + [""]
                         + format_speed_table(run.speed_rows()))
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
                f"{p.change:9.2e} {_settled_text(p):>7} "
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
                         + ("" if p.settled else f" ({_settled_text(p, long=True)})"))
    for t in run.static_tables:
        lines.append("")
        lines += format_static(t)
    if run.passes:
        lines += [""] + format_passes(run.passes) + [""] + format_speed_table(run.speed_rows())
    if run.decay is not None:
        lines += [""] + run.decay.format()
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


def _planned_points(metadata: dict) -> int | None:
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
    from .cli_args import UsageError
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


def _warn(run_label: str, run) -> None:
    for w in run.warnings:
        print(f"railpad-sim: warning: {run_label}{w}", file=sys.stderr)


#: exit code of ``analyze`` when a chunk of a recording failed its CRC (its points excluded)
EXIT_DAMAGED = 1


def cmd_analyze(args) -> int:
    """``railpad-sim analyze``: through the public API (:func:`railpad_sim.analyze_recording`,
    :class:`railpad_sim.RecordingAnalysis`)."""
    from .api import analyze_recording
    from .cli_args import UsageError
    from .report import check_output_path
    if args.top < 0:
        raise UsageError(f"argument --top: {args.top} is not allowed: an integer >= 0")
    if args.pads < 1:
        raise UsageError(f"argument --pads: {args.pads} is not allowed: an integer >= 1")
    for path, arg in ((args.csv, "--csv"), (args.plot, "--plot"),
                      (args.decay_csv, "--decay-csv"), (args.decay_plot, "--decay-plot")):
        if path:        # before the reading and solving, not after
            check_output_path(path, arg, plot=arg in ("--plot", "--decay-plot"))
    if args.compare:
        for path, arg in ((args.decay_csv, "--decay-csv"), (args.decay_plot, "--decay-plot")):
            if path:
                raise UsageError(f"argument {arg}: not allowed with --compare")
        if args.run:
            raise UsageError(f"argument --compare: not allowed with RUN.mcap ({args.run}); "
                             "give either RUN.mcap or --compare A.mcap B.mcap")
        a = analyze_recording(args.compare[0], args.config, args.pads)
        b = analyze_recording(args.compare[1], args.config, args.pads)
        _warn("A: ", a)
        _warn("B: ", b)
        cmp = a.compare(b)
        if args.csv:
            _output("csv", args.csv, lambda: cmp.write_csv(args.csv))
        if args.plot:
            _output("plot", args.plot, lambda: cmp.plot(args.plot))
        if args.json:
            _print(json.dumps({"A": a.to_json(args.tolerance), "B": b.to_json(args.tolerance),
                              "differences": cmp.rows, "notes": cmp.notes}))
        else:
            _print(cmp.report())
        return EXIT_DAMAGED if a.damaged or b.damaged else 0
    if not args.run:
        raise UsageError("argument RUN.mcap: required (or --compare A.mcap B.mcap)")
    run = analyze_recording(args.run, args.config, args.pads)
    _warn("", run)
    if args.csv:
        _output("csv", args.csv, lambda: run.write_csv(args.csv))
    for path, arg in ((args.decay_csv, "--decay-csv"), (args.decay_plot, "--decay-plot")):
        if path and run.decay is None:
            raise UsageError(f"argument {arg}: {run.path} has no transfer samples "
                             "(a sweep with railpad-sim sweep --decay records them)")
    if args.decay_csv:
        _output("decay-csv", args.decay_csv, lambda: run.write_decay_csv(args.decay_csv))
    if args.decay_plot:
        _output("decay-plot", args.decay_plot, lambda: run.plot_decay(args.decay_plot))
    if args.plot:
        if not run.points and not run.passes:
            raise UsageError(f"argument --plot: {run.path} has no harmonic point or wheel "
                             "pass to plot")
        _output("plot", args.plot, lambda: run.plot(args.plot))
    if args.json:
        _print(json.dumps(run.to_json(args.tolerance)))
    else:
        _print(run.report(args.tolerance, args.top))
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
              "                          [--tolerance REL] [--top N] [--decay-csv FILE]\n"
              "                          [--decay-plot FILE]\n"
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
    a.add_argument("--decay-csv", metavar="FILE", help="write the EN 15461 decay rates of a "
                   "recording with transfer samples (railpad-sim sweep --decay), columns as "
                   "'decay'")
    a.add_argument("--decay-plot", metavar="FILE", help="plot those decay rates (dB/m) against "
                   "the one-third-octave band centre, one curve per static load, as 'decay "
                   "--plot' draws them")
    a.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    a.add_argument("--pads", type=int, default=6, metavar="K",
                   help="pads from the load in the static tables (default 6)")
    a.add_argument("--tolerance", type=_positive("tolerance"), default=DEFAULT_ONLINE_TOLERANCE,
                   metavar="REL", help="relative difference from the online results that is "
                                       f"reported (default {DEFAULT_ONLINE_TOLERANCE:g})")
    a.add_argument("--top", type=int, default=5, metavar="N",
                   help="largest frequency-domain deviations listed (default 5)")
    from .cli_args import add_config_option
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
