"""Page: the frequency-domain FE model at zero load against the continuous beam (paper Fig. 4)."""
from __future__ import annotations

import functools

import numpy as np
from scipy.integrate import quad

from railpad_sim.solve.frequency import continuous_beam_receptance, smeared_foundation

from ...api import Track
from ..case import Case, Outcome, Page, Table
from ..drawing import amplitude_phase, percent

#: FE against the continuous beam, 10 to 1000 Hz, zero static load
FE_AMPLITUDE_RTOL = 0.03
FE_PHASE_DEG = 3.0
FE_WHY = ("Pads every 0.6 m against a smeared foundation: the difference is the discreteness of "
          "the support, growing towards the pinned-pinned frequency (about 1400 Hz here). Below "
          "1000 Hz it stays under 0.7 % in amplitude and 2.4 degrees in phase for this track; "
          "3 % and 3 degrees leave room for that and fail on any error of the FE assembly, "
          "whose mistakes show as tens of percent.")
#: the closed form against numerical quadrature of its Fourier integral
QUADRATURE_RTOL = 1e-6
QUADRATURE_FREQUENCIES_Hz = (50.0, 218.0, 700.0)
QUADRATURE_WHY = ("The quadrature is run at 1e-10 relative; 1e-6 leaves room for the integrand's "
                  "sharp peak at the free wavenumber above the cut-on, and a wrong branch of the "
                  "fourth root or a wrong factor is off by order one.")
STATIC_LIMIT_RTOL = 1e-9
#: the paper's cut-on frequency (section 4.2) and how close the damped FE peak sits to it
PAPER_CUT_ON_Hz = 218.0
CUT_ON_ABS_Hz = 1.0
PEAK_RTOL = 0.05
CUT_ON_WHY = ("The paper prints f_co = 218 Hz (three figures: +-0.5 Hz; 1 Hz allowed). The damped "
              "peak of the discretely supported track sits slightly below the undamped cut-on: "
              "within 5 %.")
#: doubling the number of bays changes the load-point receptance by less than this (10-1000 Hz)
LENGTH_AMPLITUDE_RTOL = 1e-3
LENGTH_PHASE_DEG = 0.05
LENGTH_WHY = ("The bending waves the load sends out decay with the pad damping; on 120 m their "
              "reflections are back at the load below 0.03 % of the response (measured). 0.1 % "
              "and 0.05 degrees fail when the default track is too short for the paper's "
              "infinite-track reference.")


def frequencies_Hz(size: str) -> np.ndarray:
    """Figure 4's grid: 10 to 1000 Hz every 5 Hz (tiny: every 10 Hz)."""
    return np.arange(10.0, 1000.01, 10.0 if size == "tiny" else 5.0)


@functools.cache
def _track(bays: int = 200):
    return Track(bays=bays)


def continuous_beam_by_quadrature(frequency_Hz: float) -> complex:
    """The continuous beam's point receptance (m/N) at one frequency by numerical quadrature of
    ``(1/pi) int_0^inf dxi / (EI xi^4 + D)``: independent of the closed form's fourth root."""

    rail, pad = _track().config.rail, _track().config.pad
    k, c = smeared_foundation(pad, _track().config.geometry.pad_spacing_m)
    w = 2 * np.pi * frequency_Hz
    EI = rail.bending_stiffness_N_m2
    D = k + 1j * w * c - rail.mass_per_length_kg_per_m * w * w

    def g(xi):
        return 1.0 / (EI * xi ** 4 + D)
    # above the cut-on the integrand peaks sharply at the free wavenumber: split the range there
    xi0 = (abs(D.real) / EI) ** 0.25
    total = 0j
    for lo, hi, pts in ((0.0, 2 * xi0, [xi0]), (2 * xi0, np.inf, None)):
        for part, fn in ((1, lambda x: g(x).real), (1j, lambda x: g(x).imag)):
            kw = {"points": pts} if pts else {}
            total += part * quad(fn, lo, hi, limit=1000, epsabs=0, epsrel=1e-10, **kw)[0]
    return total / np.pi


def run_quadrature(size: str) -> Outcome:
    cfg = _track().config
    k, c = smeared_foundation(cfg.pad, cfg.geometry.pad_spacing_m)
    rows, worst = [], 0.0
    for f in QUADRATURE_FREQUENCIES_Hz:
        H = continuous_beam_receptance(cfg.rail, k, c, f)[0]
        Q = continuous_beam_by_quadrature(f)
        dev = abs(H / Q - 1)
        worst = max(worst, dev)
        rows.append([f"{f:g}", f"{abs(H):.6e}", f"{abs(Q):.6e}", f"{dev:.1e}"])
    beta = (k / (4 * cfg.rail.bending_stiffness_N_m2)) ** 0.25
    static = continuous_beam_receptance(cfg.rail, k, 0.0, 1e-6)[0].real
    static_dev = abs(static / (beta / (2 * k)) - 1)
    rows.append(["static, c = 0", f"{static:.6e}", f"{beta / (2 * k):.6e} (beta / 2k)",
                 f"{static_dev:.1e}"])
    ok = worst <= QUADRATURE_RTOL and static_dev <= STATIC_LIMIT_RTOL
    return Outcome(ok, f"largest deviation {worst:.1e} (allowed {QUADRATURE_RTOL:g}); static "
                       f"limit {static_dev:.1e} (allowed {STATIC_LIMIT_RTOL:g})",
                   Table(["frequency (Hz)", "closed form |H| (m/N)", "quadrature |H| (m/N)",
                          "relative deviation"], rows))


def fe_and_ftm(size: str):
    """(frequencies, FE point receptance at zero load, continuous-beam receptance)."""
    f = frequencies_Hz(size)
    fe = _track().receptance(f, method="frequency").receptance_m_per_N
    ftm = _track().receptance(f, method="ftm").receptance_m_per_N
    return f, fe, ftm


def run_fe_vs_ftm(size: str) -> Outcome:
    f, fe, ftm = fe_and_ftm(size)
    amp = np.abs(fe) / np.abs(ftm) - 1
    ph = np.degrees(np.angle(fe / ftm))
    rows = [[f"{f[i]:g}", f"{20 * np.log10(abs(fe[i])):.2f}", f"{20 * np.log10(abs(ftm[i])):.2f}",
             percent(amp[i]), f"{np.degrees(np.angle(fe[i])):.2f}",
             f"{np.degrees(np.angle(ftm[i])):.2f}"]
            for i in sorted({int(np.argmin(abs(f - x))) for x in (10, 100, 200, 218, 300, 500,
                                                                   700, 1000)})]
    table = Table(["frequency (Hz)", "FE (dB re 1 m/N)", "FTM (dB)", "amplitude deviation",
                   "FE phase (deg)", "FTM phase (deg)"], rows)
    i, j = int(np.argmax(np.abs(amp))), int(np.argmax(np.abs(ph)))
    ok = bool(np.all(np.abs(amp) <= FE_AMPLITUDE_RTOL) and np.all(np.abs(ph) <= FE_PHASE_DEG))

    def figure(fig):
        amplitude_phase(fig, [
            {"label": "FE (200 bays)", "frequency_Hz": f, "receptance_m_per_N": fe},
            {"label": "FTM (continuous beam)", "frequency_Hz": f[::4],
             "receptance_m_per_N": ftm[::4],
             "style": {"marker": "o", "linestyle": "none", "fillstyle": "none"}}],
            title="Figure 4: P0 = 0, load-point receptance")
    return Outcome(ok, f"largest amplitude deviation {percent(amp[i])} at {f[i]:g} Hz "
                       f"(allowed {FE_AMPLITUDE_RTOL:.0%}), largest phase difference "
                       f"{ph[j]:+.2f} deg at {f[j]:g} Hz (allowed {FE_PHASE_DEG:g})",
                   table, figure,
                   {"max_amplitude_deviation_pct": float(100 * np.abs(amp).max()),
                    "max_phase_difference_deg": float(np.abs(ph).max())})


def fe_peak_frequency_Hz() -> float:
    """Frequency of the FE model's largest zero-load amplitude, on a 0.5 Hz grid 150-300 Hz."""
    f = np.arange(150.0, 300.0, 0.5)
    return float(f[np.argmax(_track().receptance(f).amplitude_m_per_N)])


def run_cut_on(size: str) -> Outcome:
    f_co = _track().cut_on_frequency_Hz
    peak = fe_peak_frequency_Hz()
    ok = abs(f_co - PAPER_CUT_ON_Hz) <= CUT_ON_ABS_Hz and abs(peak / f_co - 1) <= PEAK_RTOL
    return Outcome(ok, f"f_co = {f_co:.2f} Hz (paper {PAPER_CUT_ON_Hz:g} Hz); FE peak at "
                       f"{peak:g} Hz, {percent(peak / f_co - 1)} from f_co",
                   Table(["quantity", "paper", "model"],
                         [["f_co = sqrt(gamma a1 / (m d)) / 2 pi (Hz)", f"{PAPER_CUT_ON_Hz:g}",
                           f"{f_co:.2f}"], ["FE amplitude peak (Hz)", "near f_co", f"{peak:g}"]]),
                   metrics={"cut_on_Hz": float(f_co), "fe_peak_Hz": peak})


def length_effect(static_load_N: float, size: str) -> tuple[float, float]:
    """(largest relative amplitude change, largest phase change in deg) of the load-point
    receptance from 200 to 400 bays, Figure 4's frequencies."""
    f = frequencies_Hz(size)
    h = _track(200).receptance(f, static_load_N).receptance_m_per_N
    h2 = _track(400).receptance(f, static_load_N).receptance_m_per_N
    return (float(np.max(np.abs(np.abs(h) / np.abs(h2) - 1))),
            float(np.max(np.abs(np.degrees(np.angle(h / h2))))))


def run_length(size: str) -> Outcome:
    rows, ok, worst, worst_ph = [], True, 0.0, 0.0
    for p0 in (0.0, 100e3):
        amp, ph = length_effect(p0, size)
        ok &= amp <= LENGTH_AMPLITUDE_RTOL and ph <= LENGTH_PHASE_DEG
        worst, worst_ph = max(worst, 100 * amp), max(worst_ph, ph)
        rows.append([f"{p0 / 1e3:g}", f"{100 * amp:.4f} %", f"{ph:.4f}"])
    return Outcome(bool(ok), f"largest amplitude change {worst:.4f} % (allowed "
                             f"{100 * LENGTH_AMPLITUDE_RTOL:g} %)",
                   Table(["static load (kN)", "largest amplitude change",
                          "largest phase change (deg)"], rows),
                   metrics={"max_amplitude_change_pct": worst,
                            "max_phase_change_deg": worst_ph})


PAGE = Page(
    id="continuous_beam",
    title="Frequency domain at zero load: FE against the continuous beam (paper Figure 4)",
    intro=("The FE track (Hermite elements, consistent mass, pads gamma k_t + i w c at every "
           "0.6 m, simply supported ends) solved directly, `(K - w^2 M + i w C) U = P`, against "
           "the paper's FTM reference: an infinite Euler-Bernoulli beam on a continuous "
           "Kelvin-Voigt foundation of unloaded pads (gamma a1 / d, c0 / d per metre), whose "
           "receptance is the closed form 1 / (2 sqrt(2) EI a^3), a = (D / EI)^(1/4)."),
    cases=(
        Case("closed_form", "The continuous-beam closed form against quadrature",
             "independent solution: numerical quadrature of the Fourier integral "
             "(1/pi) int dxi / (EI xi^4 + D); static limit P beta / 2k (Hetenyi)",
             f"{QUADRATURE_RTOL:g} relative ({STATIC_LIMIT_RTOL:g} for the static limit)",
             QUADRATURE_WHY, run_quadrature),
        Case("fe_vs_ftm", "Figure 4: FE against the continuous beam, 10-1000 Hz",
             "closed form: the continuous beam (FTM), the paper's validation reference",
             f"{FE_AMPLITUDE_RTOL:.0%} in amplitude and {FE_PHASE_DEG:g} degrees in phase, "
             "every frequency", FE_WHY, run_fe_vs_ftm),
        Case("cut_on", "Cut-on frequency",
             "paper section 4.2: f_co = sqrt(gamma a1 / (m d)) / 2 pi = 218 Hz",
             f"+-{CUT_ON_ABS_Hz:g} Hz; FE peak within {PEAK_RTOL:.0%} of f_co", CUT_ON_WHY,
             run_cut_on),
        Case("track_length", "The default track is long enough",
             "independent solution: the same track with twice the bays (400, 240 m), 0 and "
             "100 kN", f"{100 * LENGTH_AMPLITUDE_RTOL:g} % in amplitude, {LENGTH_PHASE_DEG:g} "
             "degrees in phase", LENGTH_WHY, run_length),
    ))
