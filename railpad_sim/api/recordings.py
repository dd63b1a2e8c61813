"""Reading a sweep recording (ROS 2 MCAP) into arrays: no ROS needed."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ..wire.results import FIELDS as RESULT_FIELDS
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
    the message layout's (:data:`railpad_sim.wire.results.FIELDS`)."""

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
        from ..analysis import analyze_recording
        run = analyze_recording(self.path, config_path)
        pts = run.points
        return ReceptanceResult(
            method="recording", at_m=0.0,
            static_load_N=np.array([p.static_load_N for p in pts], dtype=float),
            frequency_Hz=np.array([p.frequency_Hz for p in pts], dtype=float),
            receptance_m_per_N=np.array([p.receptance_m_per_N for p in pts], dtype=complex),
            settled=np.array([p.settled for p in pts], dtype=bool))


def read_recording(path) -> RecordedRun:
    """Read a sweep recording (an ``.mcap`` file, or a rosbag2 directory holding one).

    A file that is not an MCAP is a RecordingError (one line); one cut short by a crash is read
    up to its last complete record, with ``truncated`` set and a warning.

    >>> import railpad_sim as rs
    >>> run = rs.read_recording("out/sweep.mcap")            # doctest: +SKIP
    >>> run.samples.to_pandas().groupby("frequency_Hz").size()  # doctest: +SKIP
    """
    from ..analysis import RESULTS, SAMPLES, _decode, _namespace_of
    from ..recording import RecordingStream
    from ..wire import results as wire_results
    from ..wire import samples as wire_samples
    stream = RecordingStream(path, decode=False)
    cols: dict[str, list] = {f.name: [] for f in dataclasses.fields(LoadPointSamples)}
    rows = []
    skipped: dict[str, int] = {}
    gaps = wire_samples.GapCheck()
    for m in stream:
        ns = _namespace_of(m.topic, SAMPLES)
        try:
            if ns is not None:
                b = _decode(stream, m, wire_samples.from_cdr, wire_samples.from_msg)
                gaps.add(m.topic, b)
                n = b.displacement_m.size
                step = b.steps
                for name, value in (("namespace", np.full(n, ns, dtype=object)), ("step", step),
                                    ("time_s", step * b.dt_s),
                                    ("displacement_m", b.displacement_m),
                                    ("static_load_N", np.full(n, b.static_load_N)),
                                    ("amplitude_N", np.full(n, b.amplitude_N)),
                                    ("frequency_Hz", np.full(n, b.frequency_Hz)),
                                    ("load_start_step", np.full(n, b.load_start_step))):
                    cols[name].append(value)
            elif _namespace_of(m.topic, RESULTS) is not None:
                rows.append(_decode(stream, m, wire_results.from_cdr, wire_results.from_msg))
        except ValueError:
            skipped[m.topic] = skipped.get(m.topic, 0) + 1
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
