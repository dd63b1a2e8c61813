"""The end of a sweep: its closing lines, its exit code and the CSV / plot (receptance, or
for a speed sweep the dynamic amplification over speed)."""
from __future__ import annotations

import dataclasses
import os
import time

import numpy as np

from railpad_sim.analysis import passes as pa
from railpad_sim.io import report

from .scheduler import ERROR, INFO, WARN, Sweep

EXIT_OK, EXIT_FAILED, EXIT_CONFIG, EXIT_INTERRUPTED = 0, 1, 2, 130


@dataclasses.dataclass(frozen=True)
class RecordingState:
    """What the recorder says at the end (None fields: no recording)."""

    path: str | os.PathLike
    message_counts: dict
    dropped: int
    error: object | None
    published: dict                # topic -> messages the sweep published

    @classmethod
    def closed(cls, rec, published: dict) -> RecordingState:
        """Close the recorder ``rec`` (McapRecorder; a second signal during the close does not
        stop it) and take its final state."""
        for _ in range(3):
            try:
                rec.close()
                break
            except KeyboardInterrupt:
                continue
        return cls(rec.path, rec.message_counts, rec.dropped, rec.error, published)


def recording_metadata(sweep: Sweep, result_fields: list) -> dict:
    """The recording's metadata: each track_node's description and the sweep's parameters."""
    tracks, first = sweep.tracks, sweep.tracks[0]
    return {"track": first.track, "track_node": first.node_params,
            "tracks": {t.name: t.track for t in tracks},
            "track_nodes": {t.name: {"source": t.source, "track": t.track,
                                     "track_node": t.node_params} for t in tracks},
            "sweep": sweep.cfg.to_flat(), "result_fields": list(result_fields),
            "started_unix_s": time.time()}


def closing(sweep: Sweep, now: float, interrupted: bool,
            recording: RecordingState | None) -> tuple[list, int]:
    """The closing lines ``[(severity, text)]`` of the sweep and its exit code."""
    lines = []
    points = sweep.points
    done, total = len(sweep.results), len(points)
    unfinished = [p for p in points if p.index not in sweep.results
                  and p.index not in sweep.failed]
    unsettled = [p for p in points if p.index in sweep.results
                 and not p.settled(sweep.results[p.index][0])]
    state = "interrupted" if interrupted else "finished"
    working = ""
    if sweep.t_first_command is not None and sweep.t_last_result is not None:
        working = (f" ({sweep.t_last_result - sweep.t_first_command:.1f} s from the first "
                   "command to the last result, "
                   f"{sweep.cpu_last_result - sweep.cpu_first_command:.2f} s of sweep_node CPU)")
    lines.append((INFO, f"sweep {state}: {done} of {total} points done in "
                        f"{now - sweep.t_start:.1f} s{working}, {len(sweep.failed)} failed"
                        + (f", {len(unfinished)} not run" if unfinished else "")))
    lines.append((INFO, "points per track_node: "
                        + ", ".join(f"{t.name}: {t.done}" for t in sweep.tracks)))
    if sweep.retries or sweep.foreign_commands:
        lines.append((WARN, f"{sweep.retries} point attempt(s) repeated; "
                            f"{sweep.foreign_commands} load command(s) from another participant"))
    if recording is not None:
        counts = recording.message_counts
        lines.append((INFO, f"recording {recording.path}: {sum(counts.values())} messages on "
                            f"{len(counts)} topics; published by the sweep: " + ", ".join(
                                f"{t} {n}" for t, n in recording.published.items())))
        problems = []
        if sweep.lost_samples:
            problems.append(f"{sweep.lost_samples} sample(s) (load point, wheel passes) never "
                            "arrived ("
                            + ", ".join(f"{t.name}: {t.lost_samples}" for t in sweep.tracks
                                        if t.lost_samples) + ")")
        if recording.dropped:
            problems.append(f"{recording.dropped} message(s) dropped by the recorder")
        if recording.error is not None:
            problems.append(f"the recorder failed: {recording.error}")
        if problems:
            lines.append((ERROR, "recording is incomplete: " + "; ".join(problems)))
        else:
            lines.append((INFO, "recording complete: no samples lost, nothing dropped"))
    if unsettled:
        lines.append((WARN, f"{len(unsettled)} point(s) did not settle within "
                            f"settling.max_periods = {sweep.cfg.settling.max_periods}: "
                            + "; ".join(p.label() for p in unsettled)))
    if sweep.failed:
        lines.append((ERROR, f"{len(sweep.failed)} point(s) failed: " + "; ".join(
            f"{points[i].label()} ({why})" for i, why in sorted(sweep.failed.items()))))
    if interrupted:
        code = EXIT_INTERRUPTED
    elif sweep.failed or unfinished or (recording is not None and recording.error is not None):
        code = EXIT_FAILED
    else:
        code = EXIT_OK
    return lines, code


def write_outputs(sweep: Sweep) -> list:
    """The receptance CSV and plot of ``sweep.cfg`` (where set); of a speed sweep the table
    over speeds and the dynamic amplification against speed. Returns the lines to log."""
    cfg = sweep.cfg
    if not (cfg.csv_path or cfg.plot_path) or not sweep.results:
        return []
    rows = [sweep.results[i][0] for i in sorted(sweep.results)]
    if cfg.speeds_m_s:
        return _write(((cfg.csv_path, pa.write_speed_csv), (cfg.plot_path, pa.plot_speed_sweep)),
                      rows)
    cols = [np.array([r[k] for r in rows]) for k in
            ("static_load_N", "frequency_Hz", "amplitude_m_per_N", "phase_deg")]
    return _write(((cfg.csv_path, lambda path, _: report.write_csv(path, *cols)),
                   (cfg.plot_path, lambda path, _: report.plot(
                       path, report.curves_by_load(*cols),
                       title="load-point receptance (sweep_node, time domain)"))), rows)


def _write(outputs, rows) -> list:
    """``writer(path, rows)`` for each ``(path, writer)`` with a path; the lines to log."""
    lines = []
    try:
        for path, writer in outputs:
            if path:
                writer(path, rows)
                lines.append((INFO, f"wrote {path}"))
    except (OSError, ValueError) as exc:
        lines.append((ERROR, f"cannot write the report: {exc}"))
    return lines
