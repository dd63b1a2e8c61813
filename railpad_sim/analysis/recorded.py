"""A recorded sweep analysed: every point recomputed from its raw samples, compared with the
online results and the frequency-domain solution, the static tables."""
from __future__ import annotations

import math

import numpy as np

from railpad_sim.analysis import dispatch
from railpad_sim.analysis.decay import DecayStream
from railpad_sim.analysis.decode import Settings, namespace_of
from railpad_sim.analysis.passes import PassStream
from railpad_sim.analysis.points import PointSamples
from railpad_sim.analysis.records import (
    COMMAND,
    RESULTS,
    SAMPLES,
    TRACK_TOPICS,
    AnalysisError,
    RunAnalysis,
    StaticTable,
)
from railpad_sim.analysis.text import ns_label, planned_points
from railpad_sim.errors import RailpadSimError
from railpad_sim.io.recording_reader import RecordingStream
from railpad_sim.io.wire import samples as wire_samples
from railpad_sim.io.wire.transfer import TOPIC as TRANSFER_SAMPLES
from railpad_sim.solve.frequency import fe_receptance
from railpad_sim.solve.linear import linearise
from railpad_sim.solve.static import solve_static


class _Points:
    """The analysis's share of the one pass: load-point batches grouped into points as they
    stream in, wheel passes, online results, commands."""

    kinds = frozenset({dispatch.SAMPLES, dispatch.WHEELS, dispatch.RESULTS, dispatch.COMMAND})

    def __init__(self, config_path: str | None):
        self.config_path = config_path
        self.notes: list = []
        self.own_warnings: list = []
        self.settings: Settings | None = None
        self.gaps = wire_samples.GapCheck()
        self.groups: dict = {}        # (namespace, command, load_start_step) -> PointSamples
        self.current: dict = {}       # namespace -> key of the group its batches go to now
        self.done: dict = {}          # key -> (point, why) of a group no more batches go to
        self.damaged: set = set()
        self.damage_after: list = []  # per damaged chunk: namespaces whose next batch is marked
        self.n_damaged = 0
        self.commands_P0: set = set()
        self.results: list = []
        self.loads_by_ns: dict = {}
        self.n_batches = 0
        self.sample_topics: set = set()
        self.wheel_passes = PassStream()   # a pass's batches kept until its final one

    def take(self, kind: str, ns: str, value, stream) -> None:
        if kind == dispatch.SAMPLES:
            self._batch(ns, value, stream)
        elif kind == dispatch.WHEELS:
            self.wheel_passes.add(ns, value)
        elif kind == dispatch.RESULTS:
            self.results.append(value)
        else:
            self.commands_P0.add((ns, value.static_load_N))

    def _batch(self, ns: str, b, stream) -> None:
        if len(stream.damaged_chunks) > self.n_damaged:      # a damaged chunk went by
            self.n_damaged = len(stream.damaged_chunks)
            self.damaged.update(self.current.values())
            self.damage_after.append(set())
        if self.settings is None:
            self.settings = Settings(stream.metadata, self.config_path, self.own_warnings,
                                     self.notes)
        settings = self.settings
        self.n_batches += 1
        self.gaps.add(self._topic(ns), b)
        self.loads_by_ns.setdefault(ns, set()).add(b.static_load_N)
        key = (ns, b.command, b.load_start_step)
        if key in self.done:     # the point was over (its namespace moved on): late samples
            return
        group = self.groups.get(key)
        if group is None:
            group = self.groups[key] = PointSamples(
                ns, b, settings.window, settings.tolerance, settings.criteria,
                settings.wait(ns, b.frequency_Hz) if b.frequency_Hz > 0 else 0.0)
        if self.current.get(ns) != key:
            old = self.current.get(ns)
            if old is not None and old not in self.done:     # that point's samples are over
                self.done[old] = self.groups[old].point()
                self.groups[old] = None
            self.current[ns] = key
        for seen in self.damage_after:
            if ns not in seen:
                seen.add(ns)
                self.damaged.add(key)
        group.add(b)

    @staticmethod
    def _topic(ns: str) -> str:
        return f"{ns}/{SAMPLES}"


def analyze_recording(path, config_path: str | None = None, pads: int = 6) -> RunAnalysis:
    """Read and analyse one recording (see module docstring) as a stream, once: the points,
    the wheel passes and the decay rates (:class:`railpad_sim.analysis.decay.DecayStream`)
    take the same decoded messages (:mod:`railpad_sim.analysis.dispatch`); the memory needed
    is that of one chunk and of the points' windows, whatever the file's length. Raises
    RecordingError / AnalysisError (RailpadSimError) with a one-line message for anything
    unusable."""
    stream = RecordingStream(path, decode=False)
    run, decay = _Points(config_path), DecayStream(config_path)
    bad = dispatch.read_once(stream, [run, decay])
    sample_topics: set = set()          # filled from the topics below
    settings, notes, own_warnings, gaps = run.settings, run.notes, run.own_warnings, run.gaps
    groups, done, damaged = run.groups, run.done, run.damaged
    results, loads_by_ns, commands_P0 = run.results, run.loads_by_ns, run.commands_P0
    n_batches, wheel_passes = run.n_batches, run.wheel_passes
    warnings = list(stream.warnings) + own_warnings
    for topic, (n, why) in bad.items():
        warnings.append(f"{n} message(s) on {topic} skipped: {why}")
    if gaps.gaps:
        warnings.append(f"{gaps.lost} sample(s) missing from the recording in {gaps.gaps} "
                        f"gap(s) of the step numbers")

    if stream.metadata_crc == "mismatch":     # the results would rest on altered metadata
        why = next(w for w in stream.warnings if "changed after it was written" in w)
        raise AnalysisError(f"{stream.path}: {why}; not analysed")
    if stream.metadata_crc == "absent":
        notes.append("the recording's metadata carries no CRC (written before it was "
                     "added): not checked")

    # ---- which topics
    track_ns, result_topics = set(), []
    for topic in stream.topics:
        for suffix in TRACK_TOPICS:
            ns = namespace_of(topic, suffix)
            if ns is not None:
                track_ns.add(ns)
                if suffix == SAMPLES:
                    sample_topics.add(topic)
        if namespace_of(topic, RESULTS) is not None:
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
        notes.append(f"{ns_label(ns)}: a command with static load {p0:g} N was sent but no sample "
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
                       planned_points=planned_points(stream.metadata), passes=passes,
                       decay=_decay(decay, stream.path, counts, warnings))


def _decay(decay: DecayStream, path, counts: dict, warnings: list):
    """The decay rates of a recording with transfer samples (from the same pass), None
    without (or, warned, when they give none: the rest of the analysis stands)."""
    if not any(namespace_of(t, TRANSFER_SAMPLES) is not None for t in counts):
        return None
    try:
        return decay.result(path)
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


