"""Page: the effect of the static load on the receptance (paper Figure 5, section 4.3)."""
from __future__ import annotations

import functools

import numpy as np

from ...api import Track
from ..case import Case, Outcome, Page, Table
from ..drawing import amplitude_phase

LOADS_N = (0.0, 25e3, 50e3, 75e3, 100e3)
#: peak amplitude at 0 kN over that at 100 kN (dB): the paper's "almost 15 dB", this model's
#: value pinned
PEAK_DROP_dB = 14.6
PEAK_DROP_TOL_dB = 1.0
PEAK_DROP_WHY = ("The paper says 'almost 15 dB', read off its Figure 5. This model gives 14.6 dB: "
                 "the pads under the load stiffen five-fold (Table 2), which raises the local "
                 "cut-on to about 330 Hz, and their damping grows with beta^1.74, which flattens "
                 "the resonance. Pinned to within 1 dB of the computed value, which holds the "
                 "paper's reading and fails on a drift of the pad law or of the damping; the 1 Hz "
                 "grid resolves the peaks to better than 0.01 dB.")
#: the 100 kN peak lies at least this far above the 0 kN one (Hz)
PEAK_SHIFT_MIN_Hz = 80.0
TREND_WHY = ("Paper section 4.3: 'the dynamic response amplitudes ... reduce with increase in "
             "preload ... This in turn leads to an increased cut on frequency.' A qualitative "
             "statement: checked as strictly monotonic peaks over the five loads, and a shift of "
             "at least 80 Hz from 0 to 100 kN (the model's is about 110 Hz: the stiffened pads "
             "move the local cut-on from 218 Hz to about 330 Hz).")


def peak_grid_Hz() -> np.ndarray:
    """1 Hz from 100 to 599 Hz: both peaks inside, resolved to better than 0.01 dB."""
    return np.arange(100.0, 600.0, 1.0)


def figure5_grid_Hz(size: str) -> np.ndarray:
    return np.arange(10.0, 1000.01, 10.0 if size == "tiny" else 2.0)


@functools.cache
def peaks():
    """Load-point receptance of the paper's track on :func:`peak_grid_Hz`, all LOADS_N."""
    return Track().receptance(peak_grid_Hz(), static_load_N=list(LOADS_N))


def peak_drop_dB() -> float:
    """Peak amplitude at 0 kN over the peak at 100 kN (dB)."""
    h = peaks()
    return h.at_load(0.0).peak_amplitude_dB_re_1m_per_N - \
        h.at_load(100e3).peak_amplitude_dB_re_1m_per_N


def run_peak_drop(size: str) -> Outcome:
    drop = peak_drop_dB()
    h = peaks()
    rows = [[f"{p / 1e3:g}", f"{h.at_load(p).peak_frequency_Hz:g}",
             f"{h.at_load(p).peak_amplitude_dB_re_1m_per_N:.2f}"] for p in LOADS_N]
    return Outcome(abs(drop - PEAK_DROP_dB) <= PEAK_DROP_TOL_dB,
                   f"0 to 100 kN: the peak drops by {drop:.2f} dB (paper: almost 15 dB; pinned "
                   f"{PEAK_DROP_dB:g} +- {PEAK_DROP_TOL_dB:g} dB)",
                   Table(["static load (kN)", "peak frequency (Hz)",
                          "peak amplitude (dB re 1 m/N)"], rows),
                   metrics={"peak_drop_dB": float(drop)})


def run_trend(size: str) -> Outcome:
    h = peaks()
    freq = [h.at_load(p).peak_frequency_Hz for p in LOADS_N]
    amp = [h.at_load(p).peak_amplitude_dB_re_1m_per_N for p in LOADS_N]
    ok = all(a < b for a, b in zip(freq, freq[1:])) and \
        all(a > b for a, b in zip(amp, amp[1:])) and freq[-1] - freq[0] >= PEAK_SHIFT_MIN_Hz
    f = figure5_grid_Hz(size)
    curves = Track().receptance(f, static_load_N=list(LOADS_N))

    def figure(fig):
        amplitude_phase(fig, [{"label": f"P0 = {p / 1e3:g} kN", "frequency_Hz": f,
                               "receptance_m_per_N": curves.at_load(p).receptance_m_per_N}
                              for p in LOADS_N],
                        title="Figure 5: load-point receptance under static loads")
    top = int(np.argmin(np.abs(f - 1000.0)))
    metrics = {"peak_shift_Hz": float(freq[-1] - freq[0]),
               "phase_1000Hz_0kN_deg": float(np.angle(curves.at_load(0.0).receptance_m_per_N[top],
                                                      deg=True)),
               "phase_1000Hz_100kN_deg": float(np.angle(
                   curves.at_load(100e3).receptance_m_per_N[top], deg=True))}
    for p, fp, a in zip(LOADS_N, freq, amp):
        metrics[f"peak_{p / 1e3:g}kN_Hz"] = float(fp)
        metrics[f"peak_{p / 1e3:g}kN_dB"] = float(a)
    return Outcome(bool(ok), f"peaks at {', '.join(f'{x:g}' for x in freq)} Hz, "
                             f"{', '.join(f'{a:.1f}' for a in amp)} dB re 1 m/N "
                             f"(0 to 100 kN)", None, figure, metrics)


PAGE = Page(
    id="static_load_effect",
    title="The static load's effect on the receptance (paper Figure 5)",
    intro=("The track linearised about the static state of each of the paper's five static "
           "loads (pads gamma k_t(preload) + i w c(preload), Eq. 3-4), solved in the frequency "
           "domain for the load-point receptance."),
    cases=(
        Case("trend", "Figure 5: higher load, lower and later peak",
             "paper section 4.3 (qualitative): amplitudes reduce and the cut-on rises with the "
             "static load", f"strictly monotonic; shift >= {PEAK_SHIFT_MIN_Hz:g} Hz",
             TREND_WHY, run_trend),
        Case("peak_drop", "Peak amplitude, 0 against 100 kN",
             "paper section 4.3: 'the peak response amplitudes vary by almost 15 dB'",
             f"{PEAK_DROP_dB:g} +- {PEAK_DROP_TOL_dB:g} dB", PEAK_DROP_WHY, run_peak_drop),
    ))
