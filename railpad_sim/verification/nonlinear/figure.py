"""Nonlinear pads, case 9: the figure of ``make figure-nonlinear``."""
from __future__ import annotations

import dataclasses

import numpy as np

from ...api import Track
from ..case import Outcome, Table

# -- 9. the figure of make figure-nonlinear --------------------------------------------------

#: the figure's static load, the amplitudes recomputed here (of its 1, 10, 30 kN) and its
#: frequency grid (Hz; the Makefile's --freq 10:100:10 125:1000:25)
FIGURE_STATIC_N = 50e3
FIGURE_AMPLITUDES_N = (1e3, 30e3)
FIGURE_FREQUENCIES_Hz = tuple(float(f) for f in [*range(10, 101, 10), *range(125, 1001, 25)])
FIGURE_SMALL_FUNDAMENTAL_MAX = 0.005
FIGURE_SMALL_HARMONIC_MAX = 0.01
FIGURE_HARMONIC_GROWTH_MIN = 10.0


@dataclasses.dataclass(frozen=True)
class FigureNonlinear:
    """On ``frequency_Hz``: the linearised receptance (``linear``, m/N, frequency domain) and
    per amplitude of :data:`FIGURE_AMPLITUDES_N` the nonlinear fundamental's amplitude
    (``amplitude``, m/N), 2nd and 3rd harmonic ratios (``h2``, ``h3``)."""

    frequency_Hz: np.ndarray
    linear: np.ndarray
    amplitude: dict
    h2: dict
    h3: dict

    def peak_drop_dB(self, P1) -> float:
        return float(20 * np.log10(self.linear.max() / self.amplitude[P1].max()))

    def fundamental_deviation(self, P1) -> float:
        return float(np.max(np.abs(self.amplitude[P1] / self.linear - 1)))


def figure_nonlinear(frequencies_Hz=FIGURE_FREQUENCIES_Hz) -> FigureNonlinear:
    """The points of ``make figure-nonlinear`` at ``frequencies_Hz`` (the API's
    nonlinear_receptance, as the CLI computes them) and the linearised receptance there."""
    track = Track()
    f = np.asarray(frequencies_Hz, dtype=float)
    h = track.nonlinear_receptance(f, FIGURE_STATIC_N, list(FIGURE_AMPLITUDES_N))
    lin = np.abs(track.receptance(f, FIGURE_STATIC_N).receptance_m_per_N).ravel()
    by = {P1: h.amplitude_N == P1 for P1 in FIGURE_AMPLITUDES_N}
    return FigureNonlinear(f, lin, {P: h.amplitude_m_per_N[s] for P, s in by.items()},
                           {P: h.harmonic2_ratio[s] for P, s in by.items()},
                           {P: h.harmonic3_ratio[s] for P, s in by.items()})


def run_figure_nonlinear(size: str) -> Outcome:
    r = figure_nonlinear((125.0, 225.0) if size == "tiny" else FIGURE_FREQUENCIES_Hz)
    small, large = FIGURE_AMPLITUDES_N
    small_h = max(float(r.h2[small].max()), float(r.h3[small].max()))
    growth = float(r.h2[large].max() / r.h2[small].max())
    ok = (r.fundamental_deviation(small) < FIGURE_SMALL_FUNDAMENTAL_MAX
          and small_h < FIGURE_SMALL_HARMONIC_MAX and r.peak_drop_dB(large) > 0
          and growth > FIGURE_HARMONIC_GROWTH_MIN)
    at = int(np.argmax(r.h2[large]))
    rows = [[f"{f:g}", f"{20 * np.log10(lin):.2f}"]
            + [f"{20 * np.log10(r.amplitude[P][i]):.2f}" for P in FIGURE_AMPLITUDES_N]
            + [f"{100 * r.h2[P][i]:.2f}" for P in FIGURE_AMPLITUDES_N]
            for i, (f, lin) in enumerate(zip(r.frequency_Hz, r.linear))]

    def figure(fig):
        ax = fig.add_subplot(211)
        ax.plot(r.frequency_Hz, 20 * np.log10(r.linear), "k-", label="linearised")
        for P in FIGURE_AMPLITUDES_N:
            ax.plot(r.frequency_Hz, 20 * np.log10(r.amplitude[P]), "o--",
                    label=f"nonlinear, P1 = {P / 1e3:g} kN")
        ax.set_ylabel("dB re 1 m/N")
        ax.legend(loc="best")
        ax = fig.add_subplot(212)
        for P in FIGURE_AMPLITUDES_N:
            ax.plot(r.frequency_Hz, 100 * r.h2[P], "o--", label=f"2nd harmonic, {P / 1e3:g} kN")
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel("% of the fundamental")
        ax.legend(loc="best")
    return Outcome(bool(ok), f"P1 = 30 kN: peak {r.peak_drop_dB(large):.2f} dB below the "
                             f"linearised, 2nd harmonic up to {100 * r.h2[large][at]:.1f} % "
                             f"(at {r.frequency_Hz[at]:g} Hz); P1 = 1 kN: fundamental within "
                             f"{100 * r.fundamental_deviation(small):.2f} % of the linearised, "
                             f"harmonics at most {100 * small_h:.2f} %",
                   Table(["f (Hz)", "linearised (dB)", "1 kN (dB)", "30 kN (dB)",
                          "2nd harmonic 1 kN (%)", "2nd harmonic 30 kN (%)"], rows), figure,
                   {"peak_drop_30kN_dB": r.peak_drop_dB(large),
                    "peak_30kN_Hz": float(r.frequency_Hz[int(np.argmax(r.amplitude[large]))]),
                    "harmonic2_max_30kN_pct": 100 * float(r.h2[large][at]),
                    "harmonic2_max_30kN_Hz": float(r.frequency_Hz[at]),
                    "fundamental_1kN_deviation_pct": 100 * r.fundamental_deviation(small),
                    "harmonics_1kN_max_pct": 100 * small_h})


