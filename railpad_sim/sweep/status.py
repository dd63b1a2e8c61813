"""The health of a running sweep as one :class:`railpad_sim.sweep.track_status.Status` (ROS-free).

sweep_node publishes it inside ``/diagnostics`` (diagnostic_msgs/DiagnosticArray) about once a
second. Level: ERROR once a point failed or the recorder failed; WARN while samples were lost,
the recorder dropped messages, a point had to be repeated or another participant commanded a
track_node; OK otherwise.
"""
from __future__ import annotations

from railpad_sim.sweep.track_status import ERROR, OK, WARN, Status, format_value

from .scheduler import Sweep

KEYS = ("points", "points_done", "points_in_progress", "points_pending", "points_failed",
        "points_unsettled", "retries", "foreign_commands", "lost_samples",
        "recorder_dropped", "recorder_error", "elapsed_s", "eta_s")


def sweep_status(sweep: Sweep, now: float, recorder_dropped: int = 0,
                 recorder_error: object | None = None) -> Status:
    unsettled = sum(not sweep.points[i].settled(r) for i, (r, _) in sweep.results.items())
    values = [("points", len(sweep.points)), ("points_done", len(sweep.results)),
              ("points_in_progress", sweep.in_progress), ("points_pending", len(sweep.pending)),
              ("points_failed", len(sweep.failed)), ("points_unsettled", unsettled),
              ("retries", sweep.retries), ("foreign_commands", sweep.foreign_commands),
              ("lost_samples", sweep.lost_samples), ("recorder_dropped", int(recorder_dropped)),
              ("recorder_error", "" if recorder_error is None else str(recorder_error)),
              ("elapsed_s", float(now - sweep.t_start)), ("eta_s", float(sweep.eta_s(now)))]
    errors, warnings = [], []
    if sweep.failed:
        errors.append(f"{len(sweep.failed)} point(s) failed")
    if recorder_error is not None:
        errors.append(f"the recorder failed: {recorder_error}")
    if sweep.lost_samples:
        warnings.append(f"{sweep.lost_samples} sample(s) lost")
    if recorder_dropped:
        warnings.append(f"{recorder_dropped} message(s) dropped by the recorder")
    if sweep.retries:
        warnings.append(f"{sweep.retries} retr{'y' if sweep.retries == 1 else 'ies'}")
    if sweep.foreign_commands:
        warnings.append(f"{sweep.foreign_commands} command(s) from another participant")
    level = ERROR if errors else WARN if warnings else OK
    done = len(sweep.results) + len(sweep.failed)
    state = "complete" if sweep.complete else "running"
    message = "; ".join(errors + warnings) or f"{state}: {done} of {len(sweep.points)} points"
    return Status(level, message.replace("\n", " "), tuple((k, format_value(v)) for k, v in values))
