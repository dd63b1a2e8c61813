"""Result objects of the public API: numpy arrays whose names carry their units.

Every result is a frozen dataclass; ``to_pandas()`` gives a DataFrame (pandas is optional: it is
imported only there, and its absence is a one-line error naming what to install).
"""
from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

import numpy as np

from railpad_sim.analysis import pass_summary
from railpad_sim.io import report
from railpad_sim.io.report import CSV_COLUMNS, NONLINEAR_CSV_COLUMNS
from railpad_sim.solve import vehicle_pass
from railpad_sim.solve.receptance import NonlinearReceptanceTable
from railpad_sim.solve.response import TimeHistory
from railpad_sim.solve.steady import ReceptanceView
from railpad_sim.solve.transfer import DecayTable

from ..errors import RailpadSimError


def _pandas():
    try:
        import pandas
    except ImportError:
        raise RailpadSimError("to_pandas() needs pandas: pip install pandas") from None
    return pandas


def _dB(amplitude_m_per_N) -> np.ndarray:
    """20 log10 of an amplitude in m/N: decibels re 1 m/N (-inf for zero)."""
    a = np.asarray(amplitude_m_per_N, dtype=float)
    with np.errstate(divide="ignore"):
        return 20 * np.log10(a)


@dataclasses.dataclass(frozen=True)
class StaticResult:
    """Static equilibrium under one wheel load (paper section 3.4.1, Tables 1 and 2).

    Per pad (arrays of the track's ``n_pads``, left to right): ``pad_x_m`` the position from
    the load (m, negative to its left), ``preload_N`` the total pad force (clip preload plus
    reaction), ``stiffness_N_per_m`` the tangent stiffness k_t at that preload (static, without
    gamma), ``compression_m`` the compression from the clip-preload equilibrium. Per rail node:
    ``node_x_m`` the position from the load (m) and ``displacement_m`` the static displacement
    (m, downwards positive). ``iterations`` and ``residual_N`` are the Newton solve's.
    ``support_force_N`` per sleeper the force (N) its support carries: the ballast's (a
    hanging sleeper's contact) on a ballasted track, the pad's on the slab; ``features`` the
    track's features (:class:`railpad_sim.model.features.FeatureSpan`, () on a uniform track;
    positions from the rail's left end, where pad 0 is).

    >>> import railpad_sim as rs
    >>> st = rs.Track(bays=40).static(100e3)
    >>> round(float(st.preload_N[st.middle_pad]) / 1e3, 1)      # Table 1: 62.57 kN
    62.4
    """

    static_load_N: float
    pad_x_m: np.ndarray
    preload_N: np.ndarray
    stiffness_N_per_m: np.ndarray
    compression_m: np.ndarray
    node_x_m: np.ndarray
    displacement_m: np.ndarray
    iterations: int
    residual_N: float
    middle_pad: int
    support_force_N: np.ndarray | None = None
    features: tuple = ()

    @property
    def load_point_displacement_m(self) -> float:
        """Static displacement (m) of the rail under the load."""
        return float(self.displacement_m[np.argmin(np.abs(self.node_x_m))])

    def pads_from_load(self, count: int | None = None) -> dict[str, np.ndarray]:
        """The pads from the middle pad outwards (the paper's tables): ``x_m``, ``preload_N``,
        ``stiffness_N_per_m``; the first ``count`` of them (all by default)."""
        sel = slice(self.middle_pad, None if count is None else self.middle_pad + count)
        return {"x_m": self.pad_x_m[sel], "preload_N": self.preload_N[sel],
                "stiffness_N_per_m": self.stiffness_N_per_m[sel]}

    def to_json(self) -> dict[str, Any]:
        """The ``railpad-sim static --json`` entry of this load (docs/contracts.md)."""
        pads = self.pads_from_load()
        return {"static_load_N": self.static_load_N, "iterations": self.iterations,
                "features": [f.to_json() for f in self.features],
                "pads": [{"x_m": float(x), "preload_N": float(p), "stiffness_N_per_m": float(k)}
                         for x, p, k in zip(pads["x_m"], pads["preload_N"],
                                            pads["stiffness_N_per_m"])]}

    def to_pandas(self):
        """One row per pad: ``pad_x_m, preload_N, stiffness_N_per_m, compression_m``."""
        return _pandas().DataFrame({"pad_x_m": self.pad_x_m, "preload_N": self.preload_N,
                                    "stiffness_N_per_m": self.stiffness_N_per_m,
                                    "compression_m": self.compression_m})


@dataclasses.dataclass(frozen=True)
class ReceptanceResult(ReceptanceView):
    """Receptance rows: one per (static load, frequency), loads in the order asked.

    ``receptance_m_per_N`` is complex (displacement over force, m/N, for a load
    ``P1 exp(i w t)``); its argument ``phase_deg`` is the phase of the displacement relative to
    the load (negative = lagging). ``at_m`` is where the displacement is taken, from the load
    (m; 0 = the point receptance). ``settled`` is False only for time-domain points that hit
    ``settling.max_periods`` before the tolerance. ``method``: ``frequency``, ``time``, ``ftm``
    or ``recording``.

    >>> import numpy as np, railpad_sim as rs
    >>> h = rs.Track(bays=40).receptance(np.array([100.0, 200.0]))
    >>> h.frequency_Hz.tolist(), h.amplitude_m_per_N.shape
    ([100.0, 200.0], (2,))
    """

    method: str
    at_m: float
    static_load_N: np.ndarray
    frequency_Hz: np.ndarray
    receptance_m_per_N: np.ndarray
    settled: np.ndarray
    #: the track's features (:class:`railpad_sim.model.features.FeatureSpan`; () uniform)
    features: tuple = ()

    @property
    def amplitude_dB_re_1m_per_N(self) -> np.ndarray:
        """20 log10 |H| (dB re 1 m/N), as the paper's Figures 4 and 5 plot it."""
        return _dB(self.amplitude_m_per_N)

    @property
    def static_loads_N(self) -> list[float]:
        """The distinct static loads (N), in the order of the rows."""
        return list(dict.fromkeys(np.asarray(self.static_load_N, dtype=float).tolist()))

    def at_load(self, static_load_N: float) -> ReceptanceResult:
        """The rows of one static load (N)."""
        sel = np.asarray(self.static_load_N) == float(static_load_N)
        if not sel.any():
            raise RailpadSimError(
                f"static_load_N = {static_load_N!r} is not allowed: one of the result's loads "
                f"{', '.join(f'{p:g}' for p in self.static_loads_N)} N")
        return dataclasses.replace(
            self, static_load_N=self.static_load_N[sel], frequency_Hz=self.frequency_Hz[sel],
            receptance_m_per_N=self.receptance_m_per_N[sel], settled=self.settled[sel])

    def _single_load(self, what: str):
        if len(self.static_loads_N) != 1:
            raise RailpadSimError(f"{what} needs the rows of one static load; select one with "
                                  f".at_load(static_load_N) (this result has "
                                  f"{len(self.static_loads_N)})")
        return int(np.argmax(self.amplitude_m_per_N))

    @property
    def peak_frequency_Hz(self) -> float:
        """Frequency (Hz) of the largest amplitude (rows of one static load)."""
        return float(self.frequency_Hz[self._single_load("peak_frequency_Hz")])

    @property
    def peak_amplitude_dB_re_1m_per_N(self) -> float:
        """Largest amplitude (dB re 1 m/N) (rows of one static load)."""
        i = self._single_load("peak_amplitude_dB_re_1m_per_N")
        return float(self.amplitude_dB_re_1m_per_N[i])

    def columns(self) -> dict[str, np.ndarray]:
        """The CSV columns (docs/contracts.md): ``static_load_N, frequency_Hz,
        amplitude_m_per_N, phase_deg``."""
        return {c: np.asarray(getattr(self, c), dtype=float) for c in CSV_COLUMNS}

    def write_csv(self, path: str) -> None:
        """Write :meth:`columns` as the receptance CSV (what ``railpad-sim receptance`` writes)."""
        report.write_csv(path, *self.columns().values())

    def plot(self, path: str, title: str = "") -> None:
        """A Figure 4/5 style PNG: amplitude (dB re 1 m/N) and phase against frequency, one
        line per static load."""
        report.plot(path, report.curves_by_load(self.static_load_N, self.frequency_Hz,
                                                self.amplitude_m_per_N, self.phase_deg,
                                                settled=self.settled),
                    title=title or f"receptance ({self.method})")

    def to_pandas(self):
        """One row per point: the CSV columns plus ``amplitude_dB_re_1m_per_N`` and
        ``settled``."""
        data = self.columns()
        data["amplitude_dB_re_1m_per_N"] = self.amplitude_dB_re_1m_per_N
        data["settled"] = np.asarray(self.settled, dtype=bool)
        return _pandas().DataFrame(data)


def _response_base():
    return TimeHistory


if TYPE_CHECKING:
    from railpad_sim.solve.response import TimeHistory as _ResponseBase
else:
    _ResponseBase = _response_base()


class Response(_ResponseBase):
    """A time history (:class:`railpad_sim.solve.response.TimeHistory`): per output row ``time_s``,
    ``load_N``, ``load_point_displacement_m`` and ``pad_force_N[row, pad]`` (pads at
    ``pad_x_m`` from the load), ``separated_pads``; the static state under the final load
    (``static_pad_force_N``, ``static_displacement_m``) for reference; ``separations``,
    ``newton_iterations_per_substep`` and ``extrapolation`` (nonlinear pads)."""

    def to_pandas(self, pads: int = 2):
        """One row per output time: time, load, load-point displacement, separated pads and the
        force of the ``pads`` pads each side of the load (columns ``pad_force_N@+0.600m``)."""
        near = sorted(np.argsort(np.abs(self.pad_x_m), kind="stable")[:2 * pads + 1],
                      key=lambda j: self.pad_x_m[j])
        data = {"time_s": self.time_s, "load_N": self.load_N,
                "load_point_displacement_m": self.load_point_displacement_m,
                "separated_pads": self.separated_pads}
        data.update({f"pad_force_N@{self.pad_x_m[j]:+.3f}m": self.pad_force_N[:, j]
                     for j in near})
        return _pandas().DataFrame(data)


def _nonlinear_base():
    return NonlinearReceptanceTable


if TYPE_CHECKING:
    from railpad_sim.solve.receptance import NonlinearReceptanceTable as _NonlinearBase
else:
    _NonlinearBase = _nonlinear_base()


@dataclasses.dataclass(frozen=True)
class NonlinearReceptanceResult(_NonlinearBase):
    """Rows of the nonlinear time method, one per (static load, amplitude, frequency):
    ``receptance_m_per_N`` of the fundamental (complex, m/N), ``harmonic2_ratio`` and
    ``harmonic3_ratio`` (amplitudes of the 2nd/3rd harmonic of the displacement over the
    fundamental's), ``settled``, pad ``separations`` and, per row, ``extrapolation`` (where the
    pad law left its fitted 20-80 kN, or None)."""

    def columns(self) -> dict[str, np.ndarray]:
        """The CSV columns of ``railpad-sim receptance --pad-model nonlinear``
        (docs/contracts.md)."""
        values = (self.static_load_N, self.amplitude_N, self.frequency_Hz,
                  self.amplitude_m_per_N, self.phase_deg, self.harmonic2_ratio,
                  self.harmonic3_ratio, self.settled, self.separations)
        return dict(zip(NONLINEAR_CSV_COLUMNS, values))

    def write_csv(self, path: str) -> None:
        """Write :meth:`columns` (what the CLI writes)."""
        cols = self.columns()
        report.write_columns(path, list(cols), list(cols.values()))

    def to_pandas(self):
        """One row per point: the CSV columns."""
        return _pandas().DataFrame(self.columns())


def _decay_base():
    return DecayTable


if TYPE_CHECKING:
    from railpad_sim.solve.transfer import DecayTable as _DecayBase
else:
    _DecayBase = _decay_base()


@dataclasses.dataclass(frozen=True)
class DecayResult(_DecayBase):
    """EN 15461 decay rates: ``decay_rate_dB_per_m[load, band]`` for ``static_load_N`` and the
    nominal one-third-octave centres ``band_Hz``; the mesh used (``elements_per_bay``) and the
    response positions from the excitation (``positions_m``)."""

    def columns(self) -> dict[str, np.ndarray]:
        """The CSV columns of ``railpad-sim decay``: ``band_Hz`` and one
        ``decay_rate_dB_per_m@<P0>N`` per static load."""
        out = {"band_Hz": np.asarray(self.band_Hz, dtype=float)}
        for p0, row in zip(self.static_load_N, self.decay_rate_dB_per_m):
            out[f"decay_rate_dB_per_m@{p0:g}N"] = row
        return out

    def plot(self, path: str, title: str = "") -> None:
        """Decay rate against band, one line per static load (PNG)."""
        report.plot_decay(path, self, title=title or "track decay rate (EN 15461)")

    def to_pandas(self):
        """One row per band: the CSV columns."""
        return _pandas().DataFrame(self.columns())


_PassBase = vehicle_pass.PassResult


@dataclasses.dataclass(frozen=True)
class PassResult(_PassBase):
    """A vehicle pass (:class:`railpad_sim.solve.vehicle_pass.PassResult`): per output row
    ``time_s``, ``speed_m_s`` and per wheel ``wheel_x_m``, ``contact_force_N``,
    ``wheel_displacement_m``, ``rail_displacement_m`` (``[row, wheel]``); per pad ``pad_force_N``
    and ``pad_compression_m`` (``[row, pad]``), the envelope ``pad_peak_force_N`` and
    ``static_pad_force_N``; ``losses_of_contact`` per wheel, ``pad_separations``; with a vehicle
    ``body_acceleration`` (``[row, dof]``, m/s^2 or rad/s^2) of ``body_dof_names``."""

    def summary(self) -> dict:
        """Peak and RMS contact force (N), dynamic amplification over the static load, losses
        of contact, pad separations, peak pad force (N), sleeper-passing frequency v/d (Hz) and
        the contact-force spectrum's peak (Hz): the JSON of ``railpad-sim pass``."""
        return pass_summary.summary(self)

    def spectrum(self) -> tuple[np.ndarray, np.ndarray]:
        """(frequency Hz, one-sided amplitude N) of the leading wheel's contact force."""
        return pass_summary.spectrum(self)

    def write_csv(self, path: str) -> str:
        """The history CSV and the envelope CSV beside it; returns the envelope's path."""
        return pass_summary.write_csv(path, self)

    def plot(self, path: str, title: str = "") -> None:
        """Contact force against distance, its spectrum with v/d, the pad-force envelope."""
        pass_summary.plot(path, self, title)

    def to_pandas(self, wheel: int = 0):
        """One row per output time: time, speed and the columns of wheel ``wheel``."""
        return _pandas().DataFrame({
            "time_s": self.time_s, "speed_m_s": self.speed_m_s,
            "x_m": self.wheel_x_m[:, wheel], "contact_force_N": self.contact_force_N[:, wheel],
            "wheel_displacement_m": self.wheel_displacement_m[:, wheel],
            "rail_displacement_m": self.rail_displacement_m[:, wheel]})
