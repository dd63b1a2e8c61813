"""Reading a sweep recording (ROS 2 MCAP) into arrays: no ROS needed."""
from __future__ import annotations

import csv
import dataclasses
import os
from pathlib import Path
from typing import Any

import numpy as np

from railpad_sim.analysis import dispatch
from railpad_sim.analysis.compare import COMPARE_COLUMNS, compare_runs
from railpad_sim.analysis.passes import plot_passes
from railpad_sim.analysis.recorded import analyze_recording as analyze
from railpad_sim.analysis.records import SAMPLES
from railpad_sim.analysis.text import format_comparison, format_run, plot_comparison
from railpad_sim.io import report
from railpad_sim.io.recording_reader import RecordingStream
from railpad_sim.io.wire import samples as wire_samples
from railpad_sim.io.wire.results import FIELDS as RESULT_FIELDS

from .results import ReceptanceResult, _pandas


@dataclasses.dataclass(frozen=True)
class LoadPointSamples:
    """Every recorded load-point sample, one entry per integration step, in recording order.

    ``displacement_m`` is the total load-point displacement (m) after step ``step``, at
    simulated time ``time_s = step dt_s``; the load command in force then is ``static_load_N``,
    ``amplitude_N``, ``frequency_Hz``, started at ``load_start_step``; ``namespace`` the track
    node's ("" for the root namespace).
    """

    namespace: np.ndarray
    step: np.ndarray
    time_s: np.ndarray
    displacement_m: np.ndarray
    static_load_N: np.ndarray
    amplitude_N: np.ndarray
    frequency_Hz: np.ndarray
    load_start_step: np.ndarray

    def to_pandas(self):
        """One row per sample, the fields as columns."""
        return _pandas().DataFrame({f.name: getattr(self, f.name)
                                    for f in dataclasses.fields(self)})


@dataclasses.dataclass(frozen=True)
class SweepResults:
    """The sweep's online results (``/sweep/results``), one entry per point; field names are
    the message layout's (:data:`railpad_sim.io.wire.results.FIELDS`)."""

    static_load_N: np.ndarray
    frequency_Hz: np.ndarray
    amplitude_N: np.ndarray
    amplitude_m_per_N: np.ndarray
    phase_deg: np.ndarray
    periods: np.ndarray
    change: np.ndarray
    settled: np.ndarray

    def to_pandas(self):
        """One row per point, the fields as columns."""
        return _pandas().DataFrame({f.name: getattr(self, f.name)
                                    for f in dataclasses.fields(self)})


@dataclasses.dataclass(frozen=True)
class RecordedRun:
    """A recording read into arrays: ``samples`` (:class:`LoadPointSamples`), ``results``
    (:class:`SweepResults`), ``metadata`` (the ``railpad_sim`` record: sweep and track
    configuration), ``topics`` (name -> message type), ``message_counts`` (name -> count),
    ``truncated`` (the file was cut short) and ``warnings``."""

    path: Path
    samples: LoadPointSamples
    results: SweepResults
    metadata: dict
    topics: dict
    message_counts: dict
    truncated: bool
    warnings: list

    def receptance(self, config_path: str | None = None) -> ReceptanceResult:
        """Amplitude and phase of every (static load, frequency) point recomputed from the raw
        samples (what ``railpad-sim analyze`` does; ``config_path`` is the track assumed when
        the file carries no configuration)."""
        return self.analyze(config_path).receptance

    def analyze(self, config_path: str | None = None, pads: int = 6) -> RecordingAnalysis:
        """:func:`analyze_recording` of this recording's file."""
        return analyze_recording(self.path, config_path, pads)


@dataclasses.dataclass(frozen=True)
class RecordingAnalysis:
    """What ``railpad-sim analyze`` finds in one recording (:func:`analyze_recording`).

    ``receptance``: every (static load, frequency) point recomputed from the raw samples
    (a :class:`ReceptanceResult`, ``method`` "recording"); ``points``: the same points with
    their fit, the online result and the frequency-domain deviation (dicts, the ``--json``
    ``points``); ``static``: the static state per namespace in the form of the paper's Tables
    1 and 2 (dicts); ``passes``: per recorded wheel pass its statistics (dicts: peak and RMS
    contact force N, dynamic amplification, losses of contact, v/d and the spectrum's peak
    Hz, ``docs/contracts.md`` ``pass_json``); ``speed_table``: per (static load, speed) the
    last complete pass; ``max_fe_deviation``: the largest deviations from the frequency
    domain (dict, or None); ``config_source``, ``warnings``, ``notes``, ``truncated`` (the
    file was cut short) and ``damaged`` (a chunk failed its CRC: its points excluded);
    ``decay``: the EN 15461 decay rates from recorded transfer responses (the ``--json``
    ``decay`` object, docs/contracts.md ``decay_json``; None without transfer samples).
    :meth:`to_json` is ``analyze --json``'s object, :meth:`report` its text.
    """

    path: Path
    config_source: str
    receptance: ReceptanceResult
    points: list
    static: list
    passes: list
    speed_table: list
    max_fe_deviation: dict | None
    warnings: list
    notes: list
    truncated: bool
    damaged: bool
    decay: dict | None
    _run: Any = dataclasses.field(repr=False, compare=False)

    @classmethod
    def _of(cls, run) -> RecordingAnalysis:
        pts = run.points
        js = run.to_json()
        return cls(
            path=run.path, config_source=run.config_source,
            receptance=ReceptanceResult(
                method="recording", at_m=0.0,
                static_load_N=np.array([p.static_load_N for p in pts], dtype=float),
                frequency_Hz=np.array([p.frequency_Hz for p in pts], dtype=float),
                receptance_m_per_N=np.array([p.receptance_m_per_N for p in pts],
                                            dtype=complex),
                settled=np.array([p.settled for p in pts], dtype=bool)),
            points=js["points"], static=js["static"], passes=js["passes"],
            speed_table=js["speed_table"], max_fe_deviation=js["max_fe_deviation"],
            warnings=list(run.warnings), notes=list(run.notes), truncated=run.truncated,
            damaged=run.damaged, decay=js["decay"], _run=run)

    # 1e-3: analysis.DEFAULT_ONLINE_TOLERANCE, the CLI's --tolerance default (a test compares)
    def online_differences(self, tolerance: float = 1e-3) -> list:
        """The points whose online result differs from the recomputed one by more than
        ``tolerance`` (relative, complex), as dicts."""
        return [p.to_json() for p in self._run.online_differences(tolerance)]

    def to_json(self, online_tolerance: float = 1e-3) -> dict:
        """The object ``railpad-sim analyze --json`` prints (keys in docs/contracts.md)."""
        return self._run.to_json(online_tolerance)

    def report(self, online_tolerance: float = 1e-3, top: int = 5) -> str:
        """The text ``railpad-sim analyze`` prints (``top``: frequency-domain deviations
        listed)."""
        return format_run(self._run, online_tolerance, top)

    def write_csv(self, path: str) -> None:
        """The recomputed points, columns as ``railpad-sim receptance``'s CSV."""
        report.write_csv(path, *self._run.columns())

    def write_decay_csv(self, path: str) -> None:
        """The EN 15461 decay rates from the recorded transfer responses (``decay``), columns
        as ``railpad-sim decay``'s CSV; ValueError for a recording without them."""
        if self._run.decay is None:
            raise ValueError(f"{self.path} has no transfer samples (a sweep with railpad-sim "
                             "sweep --decay records them)")
        columns = self._run.decay.columns()
        report.write_columns(path, list(columns), list(columns.values()))

    def plot_decay(self, path: str) -> None:
        """The plot of ``analyze --decay-plot PATH``: the decay rates of ``decay`` against the
        band centre, one curve per static load, drawn by the function that draws
        ``railpad-sim decay --plot`` (:func:`railpad_sim.io.report.decay_figure`); ValueError for a
        recording without transfer samples."""
        decay = self._run.decay
        if decay is None:
            raise ValueError(f"{self.path} has no transfer samples (a sweep with railpad-sim "
                             "sweep --decay records them)")
        title = f"track decay rate (EN 15461) from {Path(self.path).name}"
        if decay.unsettled:
            title += f"\n({decay.unsettled} of {decay.points} points NOT settled)"
        report.plot_decay(path, decay, title=title)

    def plot(self, path: str) -> list:
        """The plots of ``analyze --plot PATH``: the receptance (Figure 5 style) at ``path``
        and, with wheel passes, their contact-force spectra with v/d marked beside it
        (``*_passes.png``, or at ``path`` without harmonic points). Returns the paths written;
        a ValueError if there is nothing to plot."""

        run = self._run
        if not run.points and not run.passes:
            raise ValueError(f"{run.path} has no harmonic point or wheel pass to plot")
        out = []
        if run.points:
            report.plot_run(path, run)
            out.append(path)
        if run.passes:
            stem, ext = os.path.splitext(path)
            where = f"{stem}_passes{ext or '.png'}" if run.points else path
            plot_passes(where, run.passes)
            out.append(where)
        return out

    def compare(self, other: RecordingAnalysis) -> RecordingComparison:
        """This run (A) and ``other`` (B) at their common (static load, frequency) points."""
        cmp = compare_runs(self._run, other._run)
        return RecordingComparison(cmp.rows(), list(cmp.notes), cmp)


@dataclasses.dataclass(frozen=True)
class RecordingComparison:
    """Two analysed recordings at their common points (``analyze --compare``): ``rows`` (dicts
    with the columns of docs/contracts.md ``compare_csv``: amplitudes m/N and phases deg of A
    and B, the differences B - A in dB and deg) and ``notes``."""

    rows: list
    notes: list
    _cmp: Any = dataclasses.field(repr=False, compare=False)

    def report(self) -> str:
        """The text ``analyze --compare`` prints."""
        return format_comparison(self._cmp)

    def write_csv(self, path: str) -> None:
        """The rows as CSV (``analyze --compare --csv``)."""

        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(COMPARE_COLUMNS)
            for r in self.rows:
                w.writerow([repr(float(r[c])) for c in COMPARE_COLUMNS])

    def plot(self, path: str) -> None:
        """Both runs' amplitude and phase and their differences (``analyze --compare
        --plot``)."""
        plot_comparison(path, self._cmp)


def analyze_recording(path, config_path: str | None = None, pads: int = 6
                      ) -> RecordingAnalysis:
    """Analyse a sweep recording as ``railpad-sim analyze`` does: every point recomputed from
    the raw load-point samples by the sweep's own decision, checked against the online results
    and the frequency-domain solution of the recorded track configuration (``config_path``:
    the track assumed when the file carries none), the static state (``pads`` pads from the
    load) and every recorded wheel pass. The file is read as a stream. A file that is not a
    recording is a one-line RecordingError or AnalysisError.

    >>> import railpad_sim as rs
    >>> a = rs.analyze_recording("out/sweep.mcap")          # doctest: +SKIP
    >>> print(a.report())                                    # doctest: +SKIP
    """
    return RecordingAnalysis._of(analyze(path, config_path, pads))


class _Table:
    """:func:`read_recording`'s share of its pass over the file: the load-point samples as
    columns, the online results as rows."""

    kinds = frozenset({dispatch.SAMPLES, dispatch.RESULTS})

    def __init__(self):
        self.cols: dict[str, list] = {f.name: [] for f in dataclasses.fields(LoadPointSamples)}
        self.rows: list = []
        self.gaps = wire_samples.GapCheck()

    def take(self, kind: str, ns: str, b, stream) -> None:
        if kind == dispatch.RESULTS:
            self.rows.append(b)
            return
        self.gaps.add(f"{ns}/{SAMPLES}", b)
        n = b.displacement_m.size
        step = b.steps
        for name, value in (("namespace", np.full(n, ns, dtype=object)), ("step", step),
                            ("time_s", step * b.dt_s),
                            ("displacement_m", b.displacement_m),
                            ("static_load_N", np.full(n, b.static_load_N)),
                            ("amplitude_N", np.full(n, b.amplitude_N)),
                            ("frequency_Hz", np.full(n, b.frequency_Hz)),
                            ("load_start_step", np.full(n, b.load_start_step))):
            self.cols[name].append(value)


def read_recording(path) -> RecordedRun:
    """Read a sweep recording (an ``.mcap`` file, or a rosbag2 directory holding one).

    A file that is not an MCAP is a RecordingError (one line); one cut short by a crash is read
    up to its last complete record, with ``truncated`` set and a warning.

    >>> import railpad_sim as rs
    >>> run = rs.read_recording("out/sweep.mcap")            # doctest: +SKIP
    >>> run.samples.to_pandas().groupby("frequency_Hz").size()  # doctest: +SKIP
    """
    stream = RecordingStream(path, decode=False)
    table = _Table()
    bad = dispatch.read_once(stream, [table])
    cols, rows, gaps = table.cols, table.rows, table.gaps
    skipped = {topic: n for topic, (n, _) in bad.items()}
    warnings = list(stream.warnings)
    for topic, n in skipped.items():
        warnings.append(f"{n} message(s) on {topic} are not laid out as railpad_sim's; skipped")
    if gaps.gaps:
        warnings.append(f"{gaps.lost} sample(s) missing in {gaps.gaps} gap(s) of the step "
                        "numbers")
    kinds = {"namespace": object, "step": np.int64, "load_start_step": np.int64}
    samples = LoadPointSamples(**{
        k: np.concatenate(v).astype(kinds.get(k, float)) if v
        else np.empty(0, dtype=kinds.get(k, float)) for k, v in cols.items()})
    results = SweepResults(**{k: np.array([r[k] for r in rows], dtype=float)
                              for k in RESULT_FIELDS})
    results = dataclasses.replace(results, settled=results.settled.astype(bool))
    topics = sorted(stream.topics.items())
    return RecordedRun(path=stream.path, samples=samples, results=results,
                       metadata=dict(stream.metadata),
                       topics={t: i.msg_type for t, i in topics},
                       message_counts={t: i.message_count for t, i in topics},
                       truncated=stream.truncated, warnings=warnings)
