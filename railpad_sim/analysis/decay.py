"""The EN 15461 track decay rate of a recorded sweep whose track_node published transfer samples.

A sweep on a track_node with ``publish.decay_positions`` records, beside the load-point samples,
the rail displacement at the decay-rate positions (``<ns>/transfer/samples``,
:mod:`railpad_sim.io.wire.transfer`). :func:`recorded_decay` reads them as a stream (one chunk and
the points' windows in memory) and, trusting only the raw samples as ``analyze`` does:

1. decides each harmonic point (namespace, load command, ``load_start_step``) on its load-point
   samples by the sweep's own estimator (:class:`railpad_sim.solve.streaming.PointEstimator`, the
   recording's ``settling.*`` and the track's end-reflection wait, as
   :mod:`railpad_sim.cli.analyze` does): the same deciding check as the sweep;
2. fits every position's transfer receptance over that check's window
   (:class:`railpad_sim.solve.streaming.TransferFollower`, the sweep's own extraction);
3. per static load (over all namespaces), groups the frequencies into one-third-octave bands
   and sums by :func:`railpad_sim.solve.transfer.band_decay_rates` - the one summation of the
   frequency-domain ``railpad-sim decay``;
4. compares the transfer receptances with the online ones (``/sweep/transfer_results``), if
   recorded, relative to each point's load-point receptance.

A band's value is the mean ``|A|^2`` over the sweep's frequencies in it: ``railpad-sim decay``
averages :data:`railpad_sim.solve.transfer.POINTS_PER_BAND` log-spaced ones (what ``railpad-sim
sweep --decay`` runs by default), a coarser grid gives a coarser band average (the count per band is
reported). ROS-free.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from railpad_sim.analysis import dispatch
from railpad_sim.analysis.decode import Settings as _Settings
from railpad_sim.errors import RailpadSimError
from railpad_sim.io.recording_reader import RecordingStream
from railpad_sim.solve.streaming import PointEstimator, TransferFollower
from railpad_sim.solve.transfer import POINTS_PER_BAND, band_decay_rates, nominal_band


@dataclasses.dataclass
class RecordedDecay:
    """Decay rates of a recording: ``decay_rate_dB_per_m[load, band]`` (NaN where a band has no
    frequency of that load), the sweep frequencies in each (``frequencies_per_band``), the
    positions (m from the load point), the points used and how they compare online."""

    static_load_N: np.ndarray
    band_Hz: np.ndarray                  # nominal centres
    decay_rate_dB_per_m: np.ndarray
    frequencies_per_band: np.ndarray
    positions_m: np.ndarray
    points: int
    unsettled: int
    online_difference: float | None      # max |H - H_online| / |H_load point| (None: none)
    notes: list

    def columns(self) -> dict:
        """The CSV columns of ``railpad-sim decay``: ``band_Hz`` and one
        ``decay_rate_dB_per_m@<P0>N`` per static load."""
        out = {"band_Hz": np.asarray(self.band_Hz, dtype=float)}
        for p0, row in zip(self.static_load_N, self.decay_rate_dB_per_m):
            out[f"decay_rate_dB_per_m@{p0:g}N"] = row
        return out

    def to_json(self) -> dict:
        def num(v):
            v = float(v)
            return v if math.isfinite(v) else None
        return {"static_load_N": [float(p) for p in self.static_load_N],
                "band_Hz": [float(b) for b in self.band_Hz],
                "decay_rate_dB_per_m": [[num(v) for v in row]
                                        for row in self.decay_rate_dB_per_m],
                "frequencies_per_band": [[int(v) for v in row]
                                         for row in self.frequencies_per_band],
                "positions_m": [float(x) for x in self.positions_m],
                "points": self.points, "unsettled": self.unsettled,
                "online_difference": None if self.online_difference is None
                else num(self.online_difference),
                "notes": list(self.notes)}

    def format(self) -> list:
        """Text lines: the table of bands x static loads."""
        lines = [f"track decay rate (EN 15461) from the recorded transfer responses: "
                 f"{self.points} point(s), {self.positions_m.size} positions to "
                 f"{self.positions_m.max():g} m"
                 + ("" if not self.unsettled else f", {self.unsettled} NOT settled")]
        if self.online_difference is not None:
            lines.append(f"  online transfer results: largest difference "
                         f"{self.online_difference:.2e} (relative to the load-point receptance)")
        lines.append(f"  {'band (Hz)':>9} " + " ".join(
            f"{f'{p / 1e3:g} kN (dB/m)':>16}" for p in self.static_load_N) + "  frequencies")
        for j, band in enumerate(self.band_Hz):
            lines.append(f"  {band:9g} " + " ".join(
                f"{v:16.4f}" if math.isfinite(v) else f"{'n/a':>16}"
                for v in self.decay_rate_dB_per_m[:, j])
                + "  " + "/".join(str(int(n)) for n in self.frequencies_per_band[:, j]))
        lines += [f"  note: {n}" for n in self.notes]
        return lines


class _Point:
    """One harmonic point's load-point decision and transfer fit, as the samples stream in."""

    def __init__(self, estimator):
        self.est = estimator
        self.follower: TransferFollower | None = TransferFollower(
            estimator.schedule, estimator.load_start_step, estimator.amplitude_N)
        self.ss = None
        self.fitted = None          # (x, H, change) at the deciding check

    def load(self, b) -> None:
        if self.ss is None:
            self.ss = self.est.add(b.steps, b.displacement_m)
            if self.ss is None and self.follower is not None:
                self.follower.trim(self.est.next)
        self._fit()

    def transfer(self, b) -> None:
        if self.follower is not None:
            self.follower.add(b.steps, b.displacement_m, b.x_m)
            if self.ss is None:
                self.follower.trim(self.est.next)
            self._fit()

    def _fit(self, end: bool = False) -> None:
        f = self.follower
        if self.ss is not None and f is not None and (end or f.covers(self.ss.periods)):
            self.fitted = f.at(self.ss.periods)
            if self.fitted is not None:      # done: no more samples kept
                self.follower = None

    def finish(self):
        """(SteadyState, (x, H, change)) once decided and fitted, else None."""
        if self.follower is not None:
            self._fit(end=True)
        return (self.ss, self.fitted) if self.ss is not None and self.fitted is not None \
            else None


def _band_index(f: np.ndarray) -> np.ndarray:
    """n of the one-third-octave band ``[fc 10^-0.05, fc 10^0.05)``, ``fc = 1000 10^(n/10)``."""
    return np.floor(10 * np.log10(np.asarray(f, dtype=float) / 1000.0) + 0.5).astype(int)


class DecayStream:
    """The decay analysis's share of a pass over a recording (:mod:`railpad_sim.analysis.
    dispatch`): harmonic points decided on their load-point samples, their transfer samples
    fitted, the online transfer results kept; :meth:`result` once the pass is over."""

    kinds = frozenset({dispatch.SAMPLES, dispatch.TRANSFER, dispatch.TRANSFER_RESULTS})

    def __init__(self, config_path: str | None = None):
        self.config_path = config_path
        self.warnings: list = []
        self.notes: list = []
        self.settings: _Settings | None = None
        self.points: dict = {}        # (ns, command, load_start_step) -> _Point
        self.online: dict = {}        # (P0, f, x) -> H online
        self.any_transfer = False

    def take(self, kind: str, ns: str, value, stream) -> None:
        if kind == dispatch.TRANSFER_RESULTS:
            r = value
            self.online[(r["static_load_N"], r["frequency_Hz"], r["x_m"])] = \
                r["amplitude_m_per_N"] * np.exp(1j * np.radians(r["phase_deg"]))
            return
        b = value
        c = b.command
        if not (c.amplitude_N != 0 and c.frequency_Hz > 0):
            return
        self.any_transfer = self.any_transfer or kind == dispatch.TRANSFER
        if self.settings is None:
            self.settings = _Settings(stream.metadata, self.config_path, self.warnings,
                                      self.notes)
        settings = self.settings
        key = (ns, c, b.load_start_step)
        point = self.points.get(key)
        if point is None:
            point = self.points[key] = _Point(PointEstimator(
                c.frequency_Hz, c.amplitude_N, b.dt_s, b.load_start_step, settings.criteria,
                settings.wait(ns, c.frequency_Hz)))
        (point.load if kind == dispatch.SAMPLES else point.transfer)(b)

    def result(self, path) -> RecordedDecay | None:
        """The decay rates (None without transfer samples); RecordingDecayError when the
        transfer samples give none."""
        return _rates(path, self)


def recorded_decay(path, config_path: str | None = None) -> RecordedDecay | None:
    """The decay rates of the recording at ``path`` (see the module docstring); None when it
    holds no transfer samples. RecordingError / AnalysisError for an unusable file."""
    stream = RecordingStream(path, decode=False)
    decay = DecayStream(config_path)
    dispatch.read_once(stream, [decay])
    return decay.result(path)


def _rates(path, decay: DecayStream) -> RecordedDecay | None:
    points, online, warnings, notes = decay.points, decay.online, decay.warnings, decay.notes
    any_transfer = decay.any_transfer
    if not any_transfer:
        return None
    table: dict = {}              # P0 -> {f: (H, settled)}
    positions = None
    used = unsettled = 0
    worst: float | None = None
    for (space, c, _), point in points.items():
        got = point.finish()
        if got is None:
            continue
        ss, (x, H, _) = got
        if positions is None:
            positions = x
        elif x.size != positions.size or not np.allclose(x, positions, rtol=0, atol=1e-9):
            notes.append(f"{space or '/'} P0 {c.static_load_N:g} N, {c.frequency_Hz:g} Hz: "
                         "transfer positions differ from the others; left out")
            continue
        table.setdefault(c.static_load_N, {})[c.frequency_Hz] = H
        used += 1
        unsettled += not ss.settled
        for xi, h in zip(x, H):
            h_on = online.get((c.static_load_N, c.frequency_Hz, float(xi)))
            if h_on is not None:
                d = abs(h - h_on) / max(abs(H[0]), 1e-300)
                worst = d if worst is None or not d <= worst else worst
    if positions is None or not table:
        raise RecordingDecayError(f"{path}: transfer samples recorded, but no harmonic point "
                                  "was decided on its load-point samples")
    if abs(positions[0]) > 1e-12:
        raise RecordingDecayError(f"{path}: the first transfer position is {positions[0]:g} m, "
                                  "not the load point (0 m): the EN 15461 sum needs it")
    loads = np.array(sorted(table))
    freqs = np.array(sorted({f for row in table.values() for f in row}))
    bands = np.unique(_band_index(freqs))
    fc = 1000.0 * 10.0 ** (bands / 10.0)
    rates = np.full((loads.size, fc.size), np.nan)
    counts = np.zeros((loads.size, fc.size), dtype=int)
    for i, p0 in enumerate(loads):
        f = np.array(sorted(table[p0]))
        rates[i], counts[i] = band_decay_rates(f, np.array([table[p0][v] for v in f]),
                                               positions, fc)
    few = sorted({nominal_band(fc[j]) for j in range(fc.size)
                  if counts[:, j].min() < POINTS_PER_BAND})
    if few:
        notes.append(f"bands {', '.join(f'{b:g}' for b in few)} Hz hold fewer than "
                     f"{POINTS_PER_BAND} sweep frequencies (railpad-sim decay averages "
                     f"{POINTS_PER_BAND} log-spaced ones per band; railpad-sim sweep --decay "
                     "runs those)")
    return RecordedDecay(static_load_N=loads, band_Hz=np.array([nominal_band(v) for v in fc]),
                         decay_rate_dB_per_m=rates, frequencies_per_band=counts,
                         positions_m=np.asarray(positions, dtype=float), points=used,
                         unsettled=unsettled, online_difference=worst,
                         notes=warnings + notes)


class RecordingDecayError(RailpadSimError):
    """A recording's transfer samples cannot give a decay rate."""
