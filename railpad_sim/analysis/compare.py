"""Two analysed runs compared at their common (static load, frequency) points."""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from railpad_sim.analysis.records import AnalysisError, Point, RunAnalysis, to_dB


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
                        "difference_dB": to_dB(abs(ratio)),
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


