"""What an analysed recording holds: topics, defaults, the point, the static table and the run
(results of :mod:`railpad_sim.analysis.recorded`)."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np

from railpad_sim.analysis.passes import speed_rows
from railpad_sim.errors import RailpadSimError
from railpad_sim.io.wire import results as wire_results
from railpad_sim.io.wire import samples as wire_samples
from railpad_sim.io.wire.transfer import TOPIC as TRANSFER_SAMPLES
from railpad_sim.io.wire.wheels import COMMAND_TOPIC as WHEEL_COMMAND
from railpad_sim.io.wire.wheels import SAMPLES_TOPIC as WHEEL_SAMPLES
from railpad_sim.solve.steady import ReceptanceView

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
        return {"amplitude_rel": abs(ratio) - 1.0, "amplitude_dB": to_dB(abs(ratio)),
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
        missing steps (:func:`railpad_sim.analysis.passes.speed_rows`)."""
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


def to_dB(x: float) -> float:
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


