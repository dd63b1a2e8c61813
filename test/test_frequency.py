"""Frequency-domain FE receptance against the continuous beam (paper Fig. 4) and Fig. 5's effect."""
import numpy as np
import pytest

from railpad_sim.model.track import Geometry, Rail, TrackModel
from railpad_sim.solve.frequency import (
    continuous_beam_receptance,
    cut_on_frequency_Hz,
    fe_receptance,
    smeared_foundation,
)
from railpad_sim.solve.linear import linearise
from railpad_sim.solve.static import solve_static

# references and tolerances, defined once with the verification report's cases
from railpad_sim.verification.pages import continuous_beam as fig4
from railpad_sim.verification.pages import static_load_effect as fig5

MODEL = TrackModel()
FREQS = np.arange(10.0, 1000.01, 5.0)


def receptance(model, load_N, freqs):
    lin = linearise(model, solve_static(model, load_N))
    return fe_receptance(lin.system, lin.load_dof, freqs)


def test_continuous_beam_closed_form_against_quadrature():
    # independent check of the FTM closed form: integrate 1/(EI xi^4 + D) numerically
    rail = Rail()
    k, c = smeared_foundation(MODEL.pad, 0.6)
    for f in fig4.QUADRATURE_FREQUENCIES_Hz:
        H = continuous_beam_receptance(rail, k, c, f)[0]
        assert H == pytest.approx(fig4.continuous_beam_by_quadrature(f),
                                  rel=fig4.QUADRATURE_RTOL)
    # the quadrature is not the closed form in disguise: it sees a changed foundation
    assert abs(continuous_beam_receptance(rail, 1.01 * k, c, 218.0)[0]
               / fig4.continuous_beam_by_quadrature(218.0) - 1) > 100 * fig4.QUADRATURE_RTOL
    # static limit: P beta / (2 k), beta = (k / 4 EI)^(1/4)
    beta = (k / (4 * rail.bending_stiffness_N_m2)) ** 0.25
    assert continuous_beam_receptance(rail, k, 0.0, 1e-6)[0].real == \
        pytest.approx(beta / (2 * k), rel=fig4.STATIC_LIMIT_RTOL)


def test_fe_matches_continuous_beam_at_zero_load():
    # tolerances argued in continuous_beam.FE_WHY (discrete against smeared support)
    H = receptance(MODEL, 0.0, FREQS)
    k, c = smeared_foundation(MODEL.pad, 0.6)
    Hc = continuous_beam_receptance(MODEL.rail, k, c, FREQS)
    np.testing.assert_allclose(np.abs(H), np.abs(Hc), rtol=fig4.FE_AMPLITUDE_RTOL)
    assert np.max(np.abs(np.degrees(np.angle(H / Hc)))) < fig4.FE_PHASE_DEG
    # phase near 0 well below cut-on, past -90 above it, towards the free beam's -135 (README)
    assert -2.0 < np.degrees(np.angle(H[0])) < 0.0
    assert -140.0 < np.degrees(np.angle(H[-1])) < -120.0


def test_peak_at_cut_on_frequency():
    f_co = cut_on_frequency_Hz(MODEL.rail, MODEL.pad, 0.6)
    assert f_co == pytest.approx(fig4.PAPER_CUT_ON_Hz, abs=fig4.CUT_ON_ABS_Hz)
    f = np.arange(150.0, 300.0, 0.5)
    H = receptance(MODEL, 0.0, f)
    # the damped peak sits slightly below the undamped cut-on: within 5 %
    assert f[np.argmax(np.abs(H))] == pytest.approx(f_co, rel=fig4.PEAK_RTOL)


def test_figure5_static_load_raises_and_lowers_the_peak():
    # Paper: from 0 to 100 kN the peak moves up and "the peak response amplitudes vary by almost
    # 15 dB". Our model gives 14.6 dB: the pads under the load stiffen five-fold (Table 2), which
    # raises the local cut-on to ~330 Hz, and their damping grows with (beta)^1.74, which flattens
    # the resonance. Pinned to within 1 dB of the computed value (a grid of 1 Hz resolves the
    # peaks to better than 0.01 dB).
    f = fig5.peak_grid_Hz()
    H0 = np.abs(receptance(MODEL, 0.0, f))
    H100 = np.abs(receptance(MODEL, 100e3, f))
    assert f[np.argmax(H100)] > f[np.argmax(H0)] + fig5.PEAK_SHIFT_MIN_Hz
    drop_dB = 20 * np.log10(H0.max() / H100.max())
    assert drop_dB == pytest.approx(fig5.PEAK_DROP_dB, abs=fig5.PEAK_DROP_TOL_dB)
    # the report's value (through the public API) is this one
    assert fig5.peak_drop_dB() == pytest.approx(drop_dB, rel=1e-12)


@pytest.mark.parametrize("load_N", [0.0, 100e3])
def test_default_track_is_long_enough(load_N):
    # Doubling the default 200 bays (120 m) changes the load-point receptance by < 0.1 % in
    # amplitude and < 0.05 degrees in phase up to 1000 Hz: the ends do not matter
    # (continuous_beam.LENGTH_WHY).
    H = receptance(MODEL, load_N, FREQS)
    H2 = receptance(TrackModel(geometry=Geometry(bays=2 * MODEL.geometry.bays)), load_N, FREQS)
    np.testing.assert_allclose(np.abs(H), np.abs(H2), rtol=fig4.LENGTH_AMPLITUDE_RTOL)
    assert np.max(np.abs(np.degrees(np.angle(H / H2)))) < fig4.LENGTH_PHASE_DEG


def test_bending_wave_group_velocity_and_attenuation():
    from railpad_sim.solve.frequency import bending_wave
    rail = MODEL.rail
    EI, m = rail.bending_stiffness_N_m2, rail.mass_per_length_kg_per_m
    # far above the cut-on the foundation hardly matters: the free beam's 2 (EI/m)^(1/4) sqrt(w)
    f = 5000.0
    cg, att = bending_wave(MODEL, f)
    assert cg == pytest.approx(2 * (EI / m) ** 0.25 * np.sqrt(2 * np.pi * f), rel=0.02)
    # the analytic dk/dw against a difference of Re k, and the decay against Im k
    kf, cf = smeared_foundation(MODEL.pad, 0.6)
    k = lambda w: complex((m * w * w - kf - 1j * w * cf) / EI) ** 0.25  # noqa: E731
    for f in (300.0, 700.0, 1000.0):
        w, dw = 2 * np.pi * f, 1e-3
        cg, att = bending_wave(MODEL, f)
        assert cg == pytest.approx(2 * dw / (k(w + dw).real - k(w - dw).real), rel=1e-6)
        assert att == pytest.approx(-k(w).imag, rel=1e-12) and att > 0
    # attenuation falls and group velocity rises with frequency above the cut-on
    waves = [bending_wave(MODEL, f) for f in (400.0, 600.0, 800.0, 1000.0)]
    assert all(a[0] < b[0] and a[1] > b[1] for a, b in zip(waves, waves[1:]))
    # below the cut-on (~218 Hz) no wave propagates, right up to it
    f_co = cut_on_frequency_Hz(rail, MODEL.pad, 0.6)
    for f in (10.0, 100.0, 190.0, 210.0, 0.999 * f_co):
        assert bending_wave(MODEL, f) is None
    assert bending_wave(MODEL, 1.01 * f_co) is not None
