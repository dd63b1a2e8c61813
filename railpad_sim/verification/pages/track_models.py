"""Page: the ballasted track against the two-layer continuous closed form, absorbing ends
against a long track, and the EN 15461 decay rate against the continuous beam's."""
from __future__ import annotations

import numpy as np

from railpad_sim.model.components import Rail, Support, reflection_coefficient
from railpad_sim.model.pad import PadLaw
from railpad_sim.model.track import Geometry, TrackModel
from railpad_sim.solve.frequency import (
    continuous_receptance,
    fe_receptance,
    fe_response,
    smeared_foundation,
    two_layer_foundation,
)
from railpad_sim.solve.linear import linearise
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.steady import SettlingCriteria, batched_steady_state, reflection_wait_periods
from railpad_sim.solve.track_config import TrackConfig
from railpad_sim.solve.transfer import (
    POSITIONS_SPANS,
    band_frequencies,
    decay_config,
    decay_rate_dB_per_m,
    decay_rates,
    third_octave_bands,
)

from ..case import Case, Outcome, Page, Table
from ..drawing import amplitude_phase

KF, CF = 68e6 / 0.6, 5e5      # foundation per length (N/m^2, N s/m^2): the paper's pads smeared
BALLAST_RTOL = 0.01
BALLAST_WHY = ("Sleepers every 50 mm (pad, sleeper and ballast values of a 0.6 m sleeper bay "
               "scaled by 50/600) approximate the continuous two-layer foundation to O(d^2) "
               "(measured 1e-5 below 1 kHz with this damping). 1 % is the acceptance criterion; "
               "leaving out the sleeper mass is off "
               "by more than 10 %.")
ABSORBING_RTOL = 0.01
ABSORBING_WHY = ("The acceptance criterion: a 40-bay track with absorbing ends within 1 % of an "
                 "800-bay one from 50 to 2000 Hz. The ends are the exact semi-infinite periodic "
                 "track, so the difference left is the 800-bay track's own end reflections "
                 "(measured below 1e-4); without absorbing ends the 40-bay track is tens of "
                 "percent off.")
#: reflection coefficient of the least attenuated wave at an end (components.reflection_coefficient)
REFLECTION_FREQUENCIES_Hz = (300.0, 1000.0, 2000.0)
REFLECTION_MAX = 1e-6
REFLECTION_WHY = ("The absorbing end is the exact dynamic stiffness of the semi-infinite periodic "
                  "track, so the propagating wave meets no change of impedance: |R| = 0 up to "
                  "the Floquet eigenvectors' round-off (1e-6 allows it; a wrong sign or a "
                  "missing pad term reflects percent). The simply supported end (w = 0, no "
                  "moment) reflects the propagating wave fully: |R| = 1 to 1 %, as a "
                  "loss-free end must.")
DECAY_RTOL = 0.05
DECAY_WHY = ("The acceptance criterion: on a long track on a continuous foundation the FE decay "
             "rate (EN 15461 sum over the standard's positions) equals the closed form's under the"
             " same sum, and the closed form's far field gives 8.686 Im(k) dB/m, both within 5 %: "
             "the sum is a trapezoid rule whose step error is about 1 % at the largest decay. On "
             "the paper's lightly damped pads the sum exceeds 8.686 Im(k): the point receptance's "
             "near field raises |A(x_0)|^2, by up to 2x for a beam, so the sum is more than 1x and"
             " at most 2.2x (with the sum's step error) the far-field value.")
NEAR_FIELD_MAX = 2.2


def _linear_pads(k, c):
    return PadLaw(a1_kN_per_mm=k / 1e6, a3_kN_per_mm3=0.0, a5_kN_per_mm5=0.0,
                  a7_kN_per_mm7=0.0, damping_c0_N_s_per_m=c, dynamic_factor_gamma=1.0)


def _receptance(model, f, p0=0.0):
    lin = linearise(model, solve_static(model, p0))
    return fe_receptance(lin.system, lin.load_dof, f, ends=lin.end_band)


def run_ballast(size: str) -> Outcome:
    d, s = 0.05, 0.05 / 0.6
    sup = Support(type="ballasted", sleeper_mass_kg=140.0 * s,
                  ballast_stiffness_N_per_m=100e6 * s, ballast_damping_N_s_per_m=3e5 * s)
    model = TrackModel(rail=Rail(), support=sup, pad=_linear_pads(KF * d, CF * d),
                       geometry=Geometry(pad_spacing_m=d, elements_per_bay=1, bays=1200))
    f = (np.array([20.0, 100.0, 250.0, 600.0, 1000.0]) if size == "tiny"
         else np.array([20.0, 60.0, 100.0, 150.0, 250.0, 400.0, 600.0, 800.0, 1000.0]))
    H = _receptance(model, f)
    found = two_layer_foundation(lambda w: KF * d + 1j * w * CF * d, 140.0 * s,
                                 lambda w: 100e6 * s + 1j * w * 3e5 * s, d)
    ref = continuous_receptance(Rail(), found, f)
    slab = continuous_receptance(Rail(), lambda w: KF + 1j * w * CF, f)
    dev = np.abs(H / ref - 1)
    rows = [[f"{fi:g}", f"{abs(r):.4e}", f"{abs(h):.4e}", f"{e:.1e}",
             f"{100 * abs(sl / r - 1):.1f} %"] for fi, r, h, e, sl in zip(f, ref, H, dev, slab)]
    return Outcome(bool(dev.max() <= BALLAST_RTOL),
                   f"largest relative deviation {dev.max():.1e} (allowed "
                   f"{100 * BALLAST_RTOL:g} %)",
                   Table(["frequency (Hz)", "two-layer closed form |H| (m/N)", "FE |H| (m/N)",
                          "relative deviation", "slab closed form off by"], rows),
                   metrics={"max_relative_deviation": float(dev.max()),
                            "max_deviation_pct": float(100 * dev.max())})


def run_absorbing(size: str) -> Outcome:
    f = np.arange(50.0, 2001.0, 50.0 if size == "tiny" else 10.0)
    rails = (("Euler-Bernoulli", Rail()),) if size == "tiny" else (
        ("Euler-Bernoulli", Rail()), ("Timoshenko", Rail(theory="timoshenko")))
    rows: list = []
    curves: list = []
    ok, worst = True, 0.0
    plains: list[float] = []
    for name, rail in rails:
        for p0 in (0.0, 100e3):
            Hl = _receptance(TrackModel(rail=rail, geometry=Geometry(bays=800)), f, p0)
            Hs = _receptance(TrackModel(rail=rail, geometry=Geometry(bays=40, ends="absorbing")),
                             f, p0)
            Hp = _receptance(TrackModel(rail=rail, geometry=Geometry(bays=40)), f, p0)
            dev, plain = np.max(np.abs(Hs / Hl - 1)), np.max(np.abs(Hp / Hl - 1))
            worst, plains = max(worst, float(dev)), plains + [100 * float(plain)]
            ok &= bool(dev <= ABSORBING_RTOL)
            rows.append([name, f"{p0 / 1e3:g}", f"{dev:.1e}", f"{100 * plain:.0f} %"])
            if not curves:
                curves = [{"label": "800 bays", "frequency_Hz": f, "receptance_m_per_N": Hl},
                          {"label": "40 bays, absorbing ends", "frequency_Hz": f[::2],
                           "receptance_m_per_N": Hs[::2],
                           "style": {"marker": "o", "linestyle": "none", "fillstyle": "none"}},
                          {"label": "40 bays, simply supported", "frequency_Hz": f,
                           "receptance_m_per_N": Hp, "style": {"linestyle": ":"}}]

    def figure(fig):
        amplitude_phase(fig, curves, title="Absorbing ends, Euler-Bernoulli rail, P0 = 0")
    return Outcome(ok, f"largest relative deviation {worst:.1e} from the 800-bay track (allowed "
                       f"{100 * ABSORBING_RTOL:g} %)",
                   Table(["rail", "static load (kN)", "40 absorbing vs 800 bays",
                          "40 simply supported vs 800"], rows), figure,
                   {"max_relative_deviation": worst, "simply_supported_min_pct": min(plains),
                    "simply_supported_max_pct": max(plains)})


#: transfer receptances along the rail (pads every 50 mm: a continuous foundation to O(d^2))
TRANSFER_X_M = (0.0, 0.6, 1.5, 3.0)
TRANSFER_FREQUENCIES_Hz = (100.0, 500.0, 1500.0)
TRANSFER_RTOL = 0.01
TRANSFER_WHY = ("The FE response at x from the load (read by the elements' shape functions) on "
                "pads every 50 mm against the continuous Kelvin-Voigt beam's closed form at the"
                " same x: the pads' discreteness is O(d^2) (~1e-3 at 1.5 kHz, where the "
                "wavelength is 1.1 m); 1 % allows it and fails on a response read at the wrong "
                "place (a shape-function slip moves it by the wave's phase over the "
                "element) or with the wrong sign.")


def transfer_deviation(x_m=TRANSFER_X_M, frequencies_Hz=TRANSFER_FREQUENCIES_Hz) -> np.ndarray:
    """|H_FE / H_closed - 1| per (frequency, position): the rail on pads every 50 mm over 60 m
    (one element per bay), unloaded, against the continuous beam at ``x_m`` from the load."""
    d = 0.05
    model = TrackModel(rail=Rail(), pad=_linear_pads(KF * d, CF * d),
                       geometry=Geometry(pad_spacing_m=d, elements_per_bay=1,
                                         bays=int(round(60.0 / d))))
    lin = linearise(model, solve_static(model, 0.0))
    load = np.zeros(model.n_dofs)
    load[model.load_dof] = 1.0
    x = np.asarray(x_m, dtype=float)
    H = fe_response(lin.system, load, model.displacement_operator(model.load_x_m + x),
                    np.asarray(frequencies_Hz, dtype=float), ends=lin.end_band)
    ref = np.array([[continuous_receptance(Rail(), lambda w: KF + 1j * w * CF, [fi], xi)[0]
                     for xi in x] for fi in frequencies_Hz])
    return np.abs(np.asarray(H).reshape(ref.shape) / ref - 1)


def run_transfer(size: str) -> Outcome:
    dev = transfer_deviation()
    rows = [[f"{f:g}"] + [f"{e:.1e}" for e in row]
            for f, row in zip(TRANSFER_FREQUENCIES_Hz, dev)]
    worst = float(dev.max())
    return Outcome(worst <= TRANSFER_RTOL, f"largest relative deviation {worst:.1e} (allowed "
                                           f"{100 * TRANSFER_RTOL:g} %)",
                   Table(["frequency (Hz)"] + [f"x = {x:g} m" for x in TRANSFER_X_M], rows),
                   metrics={"max_relative_deviation_pct": 100 * worst})


#: absorbing ends in the time domain: 40 bays, 50 kN, against the 800-bay frequency domain
ABSORBING_TIME_Hz = (300.0, 900.0)
ABSORBING_TIME_RTOL = 0.01
ABSORBING_TIME_WHY = ("A harmonic run at f0 carries the end's dynamic stiffness D(f0) as a "
                      "spring, mass and dashpot: exact in the steady state at f0, so the 40-bay "
                      "track stepped to steady state (settled to 1e-5) must give the 800-bay "
                      "track's frequency-domain receptance up to the time domain's own error at "
                      "40 steps a period of the highest frequency (0.3-0.5 %: the 300 Hz column "
                      "runs at 120); 1 % is the acceptance criterion. The wait for end "
                      "reflections is zero (nothing comes back), while the same 40 bays with "
                      "simply supported ends must wait.")


def absorbing_time_deviation(frequencies_Hz=ABSORBING_TIME_Hz):
    """(|H_time / H_800 - 1| per frequency, the reflection waits of the absorbing and of the
    simply supported 40-bay track at the highest frequency)."""
    short = TrackModel(geometry=Geometry(bays=40, ends="absorbing"))
    crit = SettlingCriteria(tolerance=1e-5, max_periods=3000)
    f = np.asarray(frequencies_Hz, dtype=float)
    lin = linearise(short, solve_static(short, 50e3))
    res = batched_steady_state(lin, f, 1.0 / (40 * f.max()), crit)
    ref = _receptance(TrackModel(geometry=Geometry(bays=800)), f, 50e3)
    dev = np.abs(np.array([r.receptance_m_per_N for r in res]) / ref - 1)
    waits = (reflection_wait_periods(short, float(f.max()), crit),
             reflection_wait_periods(TrackModel(geometry=Geometry(bays=40)), float(f.max()),
                                     crit))
    return dev, waits


def run_absorbing_time(size: str) -> Outcome:
    dev, (w_abs, w_plain) = absorbing_time_deviation()
    worst = float(dev.max())
    ok = worst <= ABSORBING_TIME_RTOL and w_abs == 0 and w_plain > 0
    return Outcome(bool(ok), f"largest relative deviation {worst:.1e} (allowed "
                             f"{100 * ABSORBING_TIME_RTOL:g} %); reflection wait {w_abs:g} "
                             f"periods absorbing, {w_plain:g} simply supported",
                   Table(["frequency (Hz)", "time (40 bays, absorbing) vs 800 bays"],
                         [[f"{f:g}", f"{e:.1e}"] for f, e in zip(ABSORBING_TIME_Hz, dev)]),
                   metrics={"max_relative_deviation_pct": 100 * worst})


def run_reflection(size: str) -> Outcome:
    model = TrackModel(geometry=Geometry())
    rows, absorbing, plain = [], [], []
    for f in REFLECTION_FREQUENCIES_Hz:
        w = 2 * np.pi * f
        kp = model.end_pad_stiffness(w)
        _, DR = model.end_impedances(w)
        absorbing.append(abs(reflection_coefficient(Rail(), Support(), 2, 0.6, w, kp, DR)))
        plain.append(abs(reflection_coefficient(Rail(), Support(), 2, 0.6, w, kp, None)))
        rows.append([f"{f:g}", f"{absorbing[-1]:.1e}", f"{plain[-1]:.4f}"])
    ok = max(absorbing) <= REFLECTION_MAX and all(abs(r - 1) <= 0.01 for r in plain)
    return Outcome(bool(ok), f"|R| at most {max(absorbing):.1e} with absorbing ends "
                             f"(allowed {REFLECTION_MAX:g}), {min(plain):.4f} to "
                             f"{max(plain):.4f} simply supported",
                   Table(["frequency (Hz)", "|R| absorbing end", "|R| simply supported end"],
                         rows),
                   metrics={"absorbing_max": max(absorbing), "simply_supported_min": min(plain),
                            "simply_supported_max": max(plain)})


def run_decay(size: str) -> Outcome:
    d = 0.05
    cfg = TrackConfig(rail=Rail(), pad=_linear_pads(KF * d, CF * d),
                      geometry=Geometry(pad_spacing_m=d, elements_per_bay=2, bays=1000))
    lo, hi = (800.0, 1250.0) if size == "tiny" else (400.0, 2000.0)
    table = decay_rates(cfg, [0.0], lo, hi, span_m=0.6)
    fc = third_octave_bands(lo, hi)
    x = np.array(POSITIONS_SPANS) * 0.6
    rows, ok = [], True
    for j, band in enumerate(band_frequencies(fc)):
        A2 = np.mean([np.abs((2 * np.pi * fi) ** 2 * np.array(
            [continuous_receptance(Rail(), lambda w: KF + 1j * w * CF, [fi], xi)[0]
             for xi in x])) ** 2 for fi in band], axis=0)
        closed = float(decay_rate_dB_per_m(A2, x))
        w = 2 * np.pi * fc[j]
        k = complex((60.21 * w * w - KF - 1j * w * CF) / 6.4e6) ** 0.25
        far = float(decay_rate_dB_per_m(np.abs(np.exp(-1j * k * x)) ** 2, x))
        fe = float(table.decay_rate_dB_per_m[0, j])
        e1, e2 = fe / closed - 1, far / (8.686 * abs(k.imag)) - 1
        ok &= abs(e1) <= DECAY_RTOL and abs(e2) <= DECAY_RTOL
        rows.append([f"{table.band_Hz[j]:g}", f"{fe:.3f}", f"{closed:.3f}", f"{e1:+.1e}",
                     f"{8.686 * abs(k.imag):.3f}", f"{100 * e2:+.2f} %"])
    # the paper's unloaded pads smeared, at 1 kHz: the EN sum against the far-field wave's
    # 8.686 Im(k): the near field at the excitation makes the sum larger, by at most ~2x
    kp, cp = smeared_foundation(PadLaw(), 0.6)
    fc1 = third_octave_bands(1000.0, 1000.0)
    A2 = np.mean([np.abs((2 * np.pi * fi) ** 2 * np.array(
        [continuous_receptance(Rail(), lambda w: kp + 1j * w * cp, [fi], xi)[0]
         for xi in x])) ** 2 for fi in band_frequencies(fc1)[0]], axis=0)
    en_paper = float(decay_rate_dB_per_m(A2, x))
    # the default decay run's track (railpad-sim decay: 100-5000 Hz): its mesh and length
    default = decay_config(TrackConfig(), float(band_frequencies(third_octave_bands(
        100.0, 5000.0)).max())).geometry
    w1 = 2 * np.pi * fc1[0]
    k1 = complex((60.21 * w1 * w1 - kp - 1j * w1 * cp) / 6.4e6) ** 0.25
    far_paper = 8.686 * abs(k1.imag)
    ok &= 1.0 < en_paper / far_paper <= NEAR_FIELD_MAX
    rows.append([f"{fc1[0]:g} (paper's pads, closed form)", "-", f"{en_paper:.3f}", "-",
                 f"{far_paper:.3f}", f"EN sum {en_paper / far_paper:.2f}x the far field"])
    return Outcome(bool(ok), f"{len(rows) - 1} bands, FE against the closed form's EN sum and the "
                             f"far field against 8.686 Im(k), each within {100 * DECAY_RTOL:g} %; "
                             f"paper's pads at 1 kHz: EN sum {en_paper:.2f} dB/m against "
                             f"8.686 Im(k) = {far_paper:.2f} dB/m",
                   Table(["band (Hz)", "FE decay (dB/m)", "closed form, EN sum (dB/m)",
                          "relative deviation", "8.686 Im(k) (dB/m)",
                          "far-field EN sum off by"], rows),
                   metrics={"max_fe_deviation_pct": 100 * max(abs(float(r[3])) for r in rows[:-1]),
                            "max_far_field_deviation_pct": max(abs(float(r[5][:-2]))
                                                               for r in rows[:-1]),
                            "paper_pads_1000Hz_en_sum_dB_per_m": en_paper,
                            "paper_pads_1000Hz_far_field_dB_per_m": far_paper,
                            "default_elements_per_bay": default.elements_per_bay,
                            "default_bays": default.bays})


PAGE = Page(
    id="track_models",
    title="Ballasted track, absorbing ends, decay rate",
    intro=("The optional track models of `support.type: ballasted` (sleeper mass on ballast "
           "under each pad), `track.ends: absorbing` (the exact dynamic stiffness of the "
           "semi-infinite periodic track at each end) and `railpad-sim decay` (EN 15461 decay "
           "rate), each against a closed form or a long-track reference."),
    cases=(
        Case("ballast", "Ballasted track against the two-layer continuous foundation",
             "closed form: Euler-Bernoulli beam on pad - sleeper mass - ballast, smeared "
             "(two-layer foundation), 20-1000 Hz", f"{100 * BALLAST_RTOL:g} % at every frequency",
             BALLAST_WHY,
             run_ballast),
        Case("absorbing_ends", "40 bays with absorbing ends against 800 bays, 50-2000 Hz",
             "independent solution: the same track 20 times longer (480 m)",
             f"{100 * ABSORBING_RTOL:g} % at every frequency", ABSORBING_WHY, run_absorbing),
        Case("absorbing_time", "Absorbing ends in the time domain: 40 bays against 800",
             "independent solution: the 800-bay track's frequency-domain receptance",
             f"{100 * ABSORBING_TIME_RTOL:g} % at 300 and 900 Hz, 50 kN", ABSORBING_TIME_WHY,
             run_absorbing_time),
        Case("transfer", "Transfer receptances along the rail against the continuous beam",
             "closed form: the continuous Kelvin-Voigt beam's response at x from the load",
             f"{100 * TRANSFER_RTOL:g} % at x = 0, 0.6, 1.5, 3 m and 100, 500, 1500 Hz",
             TRANSFER_WHY, run_transfer),
        Case("reflection", "Reflection coefficient at the end",
             "closed form: 0 for the exact semi-infinite continuation, 1 for a loss-free "
             "simply supported end (least attenuated Floquet wave)",
             f"absorbing |R| <= {REFLECTION_MAX:g}; simply supported |R| = 1 +- 0.01",
             REFLECTION_WHY, run_reflection),
        Case("decay_rate", "EN 15461 decay rate of a long track on a continuous foundation",
             "closed form: continuous beam's accelerances under the same EN sum; 8.686 Im(k) "
             "dB/m for its far-field wave", f"{100 * DECAY_RTOL:g} % per band", DECAY_WHY,
             run_decay),
    ))
