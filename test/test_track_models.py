"""Timoshenko rail, ballasted track, absorbing ends, transfer responses, decay rate, mesh rule
(issue 14), each against a closed form or a converged/long reference."""
import dataclasses

import numpy as np
import pytest

from railpad_sim.model.components import Rail, Support, reflection_coefficient
from railpad_sim.model.pad import PadLaw
from railpad_sim.model.track import Geometry, TrackModel
from railpad_sim.solve.frequency import (
    continuous_beam_receptance,
    continuous_receptance,
    fe_receptance,
    fe_response,
    timoshenko_beam_receptance,
    timoshenko_wavenumbers,
    two_layer_foundation,
)
from railpad_sim.solve.linear import linearise
from railpad_sim.solve.mesh import refine
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.steady import SettlingCriteria, batched_steady_state
from railpad_sim.solve.track_config import TrackConfig
from railpad_sim.solve.transfer import (
    POSITIONS_SPANS,
    decay_rate_dB_per_m,
    decay_rates,
    third_octave_bands,
    transfer,
)

TIM = Rail(theory="timoshenko")
KF, CF = 68e6 / 0.6, 5e5          # foundation per length (N/m^2, N s/m^2): the paper's dynamic
                                  # pad stiffness smeared; damping raised so waves die in 40 m


def linear_pads(k_N_per_m, c_N_s_per_m):
    return PadLaw(a1_kN_per_mm=k_N_per_m / 1e6, a3_kN_per_mm3=0.0, a5_kN_per_mm5=0.0,
                  a7_kN_per_mm7=0.0, damping_c0_N_s_per_m=c_N_s_per_m, dynamic_factor_gamma=1.0)


def dense_track(rail, d=0.025, length=80.0, support=Support(), q=1):
    """Pads every d (a continuous foundation to O(d^2)), per-length values KF, CF."""
    return TrackModel(rail=rail, support=support, pad=linear_pads(KF * d, CF * d),
                      geometry=Geometry(pad_spacing_m=d, elements_per_bay=q,
                                        bays=int(round(length / d))))


def receptance(model, f, p0=0.0, x=None):
    lin = linearise(model, solve_static(model, p0))
    if x is None:
        return fe_receptance(lin.system, lin.load_dof, f, ends=lin.end_band)
    load = np.zeros(model.n_dofs)
    load[model.load_dof] = 1.0
    ops = model.displacement_operator(model.load_x_m + np.asarray(x))
    return fe_response(lin.system, load, ops, f, ends=lin.end_band)


F_T = np.array([20.0, 100.0, 300.0, 600.0, 1000.0, 1500.0, 2000.0, 3000.0])


def test_timoshenko_closed_form_reduces_to_euler_bernoulli():
    stiff = dataclasses.replace(TIM, shear_modulus_Pa=8.1e16, rotary_inertia_kg_m=0.0)
    eb = continuous_beam_receptance(Rail(), KF, CF, F_T)
    t = timoshenko_beam_receptance(stiff, lambda w: KF + 1j * w * CF, F_T)
    # kGA 1e6 times larger: shear flexibility ~ EI k^2 / kGA ~ 1e-6 of the bending one
    np.testing.assert_allclose(t, eb, rtol=1e-5)
    assert np.max(np.abs(continuous_receptance(TIM, KF, F_T) / continuous_receptance(
        Rail(), KF, F_T) - 1)) > 0.05      # and the real rail's shear is no small correction


def test_timoshenko_fe_matches_closed_form_on_continuous_foundation():
    # pads every 25 mm: discreteness error O(d^2), measured 0.56 % at 3 kHz
    model = dense_track(TIM)
    H = receptance(model, F_T)
    ref = continuous_receptance(TIM, lambda w: KF + 1j * w * CF, F_T)
    err = np.abs(H / ref - 1)
    assert err.max() < 0.01, err
    # EB elements on the same track are far off: the check sees the shear and rotary inertia
    eb = receptance(dense_track(Rail()), F_T[-1:])
    assert abs(eb[0] / ref[-1] - 1) > 0.3
    # EB recovered as the shear stiffness grows
    stiff = dataclasses.replace(TIM, shear_modulus_Pa=8.1e15, rotary_inertia_kg_m=0.0)
    Hs = receptance(dense_track(stiff), F_T[:4])
    np.testing.assert_allclose(Hs, receptance(dense_track(dataclasses.replace(
        stiff, theory="euler_bernoulli")), F_T[:4]), rtol=2e-3)


def test_timoshenko_wavenumbers_solve_the_dispersion_relation():
    k = timoshenko_wavenumbers(TIM, KF, [500.0, 2000.0])
    EI, m, rI, kGA = 6.4e6, 60.21, TIM.rotary_inertia_kg_m, TIM.shear_stiffness_N
    for w, kk in zip(2 * np.pi * np.array([500.0, 2000.0]), k):
        xi2 = kk ** 2
        P = kGA * xi2 * (EI * xi2 - rI * w * w) + (KF - m * w * w) * (EI * xi2 + kGA - rI * w * w)
        assert np.all(np.abs(P) < 1e-9 * kGA * EI * np.abs(xi2) ** 2)


def _chain_frequency_error(rail, L, f):
    """Relative frequency error of the free rail's bending wave on an infinite chain of
    elements of length L, at the exact wavenumber of frequency f (Timoshenko dispersion:
    (kGA k^2 - m w^2)(EI k^2 + kGA - rho I w^2) = (kGA k)^2, smallest root w^2)."""
    from scipy.linalg import eigvals
    from scipy.optimize import brentq

    from railpad_sim.model.components import rail_element
    EI, m = rail.bending_stiffness_N_m2, rail.mass_per_length_kg_per_m
    kGA, rI = rail.shear_stiffness_N, rail.rotary_inertia

    def exact_w2(k):
        a, b, c = m * rI, -(m * (EI * k * k + kGA) + rI * kGA * k * k), kGA * EI * k ** 4
        return (-b - np.sqrt(b * b - 4 * a * c)) / (2 * a)
    w2 = (2 * np.pi * f) ** 2
    k = brentq(lambda k: exact_w2(k) - w2, 1e-3, 200.0)
    K, M = rail_element(rail, L)
    z = np.exp(1j * k * L)

    def node(A):
        return A[:2, :2] + A[2:, 2:] + A[:2, 2:] * z + A[2:, :2] / z
    return np.sqrt(np.min(eigvals(node(K), node(M)).real) / w2) - 1


def test_timoshenko_free_rail_dispersion_converges_as_L4():
    # the mean of consistent and lumped mass cancels the (kL)^2 term of the shear-dominated
    # element: halving L cuts the error ~16x (consistent mass alone: 4x, +3.5 % at q = 4)
    e = [abs(_chain_frequency_error(TIM, 0.6 / q, 2000.0)) for q in (4, 8, 16)]
    assert e[0] < 2.5e-3 and e[0] / e[1] > 12 and e[1] / e[2] > 12, e


def test_pinned_pinned_moves_down_with_timoshenko():
    f = np.arange(900.0, 1700.0, 4.0)
    peaks = []
    for rail in (Rail(), TIM):
        m = TrackModel(rail=rail, geometry=Geometry(elements_per_bay=8, bays=80,
                                                    load_offset_m=0.3, ends="absorbing"))
        peaks.append(f[np.argmax(np.abs(receptance(m, f)))])
    # the independent model: EB 1420-1475 Hz, Timoshenko 1063-1087 Hz
    assert 1400 <= peaks[0] <= 1480 and 1050 <= peaks[1] <= 1090, peaks


def test_timoshenko_time_domain_matches_frequency_domain():
    cfg = TrackConfig(rail=TIM, geometry=Geometry(bays=40, elements_per_bay=4))
    model = cfg.model()
    lin = linearise(model, solve_static(model, 50e3))
    f = np.array([150.0, 400.0])
    crit = SettlingCriteria(tolerance=1e-5, max_periods=2000)
    res = batched_steady_state(lin, f, 1.0 / (40 * f.max()), crit)
    H = fe_receptance(lin.system, lin.load_dof, f)
    # Bathe at >= 40 steps per period: period error well under 0.1 %; 0.5 % as the CLI test
    np.testing.assert_allclose([r.receptance_m_per_N for r in res], H, rtol=5e-3)


def test_ballasted_track_matches_two_layer_closed_form():
    # per 0.6 m sleeper: pad 68 MN/m, sleeper 140 kg, ballast 100 MN/m; smeared over d = 0.05
    d, s = 0.05, 0.05 / 0.6
    sup = Support(type="ballasted", sleeper_mass_kg=140.0 * s,
                  ballast_stiffness_N_per_m=100e6 * s, ballast_damping_N_s_per_m=3e5 * s)
    model = dense_track(Rail(), d=d, support=sup, length=60.0)
    f = np.array([20.0, 60.0, 100.0, 150.0, 250.0, 400.0, 600.0, 800.0, 1000.0])
    H = receptance(model, f)
    found = two_layer_foundation(lambda w: KF * d + 1j * w * CF * d, 140.0 * s,
                                 lambda w: 100e6 * s + 1j * w * 3e5 * s, d)
    ref = continuous_receptance(Rail(), found, f)
    err = np.abs(H / ref - 1)
    assert err.max() < 0.01, err
    # and the sleepers matter: the slab closed form is off by more than the tolerance
    slab = continuous_receptance(Rail(), lambda w: KF + 1j * w * CF, f)
    assert np.max(np.abs(slab / ref - 1)) > 0.1


def test_ballasted_static_and_time_domain():
    cfg = TrackConfig(support=Support(type="ballasted"), geometry=Geometry(bays=40))
    model = cfg.model()
    assert model.bandwidth == 4
    st = solve_static(model, 100e3)
    # every pad and every sleeper carries its share: the ballast springs take the whole load
    kb = cfg.support.ballast_stiffness_N_per_m
    ballast = kb * model.sleeper_displacements_m(st.u_m)
    # the two simply supported rail ends (12 m away) take the rest: measured 7.5e-6
    assert ballast.sum() == pytest.approx(100e3, rel=1e-4)
    assert st.preload_N.max() > cfg.pad.clip_preload_N + 0.3 * 100e3
    lin = linearise(model, st)
    f = np.array([100.0, 300.0])
    res = batched_steady_state(lin, f, 1.0 / (40 * f.max()),
                               SettlingCriteria(tolerance=1e-5, max_periods=2000))
    np.testing.assert_allclose([r.receptance_m_per_N for r in res],
                               fe_receptance(lin.system, lin.load_dof, f), rtol=5e-3)


F_A = np.arange(50.0, 2001.0, 25.0)


@pytest.mark.parametrize("rail", [Rail(), TIM], ids=["eb", "timoshenko"])
def test_absorbing_ends_40_bays_equal_800_bays(rail):
    short = TrackModel(rail=rail, geometry=Geometry(bays=40, ends="absorbing"))
    long = TrackModel(rail=rail, geometry=Geometry(bays=800))
    plain = TrackModel(rail=rail, geometry=Geometry(bays=40))
    for p0 in (0.0, 100e3):
        Hl = receptance(long, F_A, p0)
        # the issue asks 1 % away from the pinned-pinned peak; exact periodic ends hold it there
        # too (the rest is the 800-bay track's own reflections, measured 8e-5)
        assert np.max(np.abs(receptance(short, F_A, p0) / Hl - 1)) < 1e-3
        assert np.max(np.abs(receptance(plain, F_A, p0) / Hl - 1)) > 0.1   # without: >10 %


def test_absorbing_ends_in_the_time_domain():
    # the verification case track_models/absorbing_time: 40 bays stepped to steady state at
    # 300 and 900 Hz against the 800-bay frequency domain, no reflection wait with absorbing ends
    from railpad_sim.verification.pages.track_models import (
        ABSORBING_TIME_RTOL,
        absorbing_time_deviation,
    )
    dev, (wait_absorbing, wait_plain) = absorbing_time_deviation()
    assert wait_absorbing == 0 and wait_plain > 0
    assert np.max(dev) < ABSORBING_TIME_RTOL, dev


def test_reflection_coefficient():
    g = Geometry()
    model = TrackModel(geometry=g)
    for f in (300.0, 1000.0, 2000.0):
        w = 2 * np.pi * f
        kp = model.end_pad_stiffness(w)
        _, DR = model.end_impedances(w)
        r_abs = reflection_coefficient(Rail(), Support(), 2, 0.6, w, kp, DR)
        r_ss = reflection_coefficient(Rail(), Support(), 2, 0.6, w, kp, None)
        assert abs(r_abs) < 1e-6
        assert 0.5 < abs(r_ss) <= 1.0 + 1e-9     # a pinned end reflects the wave (|R| = 1 for
        #                                          a free beam; pads absorb a little)


def test_transfer_receptance_matches_closed_form_along_the_rail():
    # the verification case track_models/transfer: x = 0 to 3 m, 100 to 1500 Hz
    from railpad_sim.verification.pages.track_models import TRANSFER_RTOL, transfer_deviation
    dev = transfer_deviation()
    assert dev.shape == (3, 4) and np.max(dev) < TRANSFER_RTOL, dev


def test_transfer_quantities():
    cfg = TrackConfig(geometry=Geometry(bays=40, ends="absorbing"))
    r = transfer(cfg, [0.0], [200.0], [0.0, 1.2], "receptance")
    m = transfer(cfg, [0.0], [200.0], [0.0, 1.2], "mobility")
    a = transfer(cfg, [0.0], [200.0], [0.0, 1.2], "accelerance")
    w = 2 * np.pi * 200.0
    np.testing.assert_allclose(m.response, 1j * w * r.response, rtol=1e-12)
    np.testing.assert_allclose(a.response, -w * w * r.response, rtol=1e-12)
    with pytest.raises(ValueError, match="x_m"):
        transfer(cfg, [0.0], [200.0], [30.0])


def test_en15461_sum_gives_8686_im_k_for_one_wave():
    x = np.array(POSITIONS_SPANS) * 0.6
    for beta in (0.05, 0.2, 0.5):     # 0.43 to 4.3 dB/m
        dr = decay_rate_dB_per_m(np.exp(-2 * beta * x), x)
        # the sum is a trapezoid rule of int exp(-2 beta x): 1 % at the largest step/decay
        assert dr == pytest.approx(8.686 * beta, rel=0.05)


def test_decay_rate_of_a_long_continuous_track():
    """The FE decay rate equals the closed form's decay rate (same EN sum, same positions) in
    every band; the closed form's far field decays at 8.686 |Im k| dB/m (5 %). The EN sum over
    the whole field is above 8.686 |Im k|: the near field at the excitation point (see the
    README)."""
    d = 0.05
    cfg = TrackConfig(rail=Rail(), pad=linear_pads(KF * d, CF * d),
                      geometry=Geometry(pad_spacing_m=d, elements_per_bay=2, bays=1000))
    table = decay_rates(cfg, [0.0], 400.0, 2000.0, span_m=0.6)
    fc = third_octave_bands(400.0, 2000.0)
    x = np.array(POSITIONS_SPANS) * 0.6
    s = lambda w: KF + 1j * w * CF      # noqa: E731
    from railpad_sim.solve.transfer import band_frequencies
    fb = band_frequencies(fc)
    for j, band in enumerate(fb):
        A2 = np.mean([np.abs((2 * np.pi * fi) ** 2 * np.array(
            [continuous_receptance(Rail(), s, [fi], xi)[0] for xi in x])) ** 2 for fi in band],
            axis=0)
        assert table.decay_rate_dB_per_m[0, j] == pytest.approx(decay_rate_dB_per_m(A2, x),
                                                                rel=0.05)
        w = 2 * np.pi * fc[j]
        k = complex((60.21 * w * w - KF - 1j * w * CF) / 6.4e6) ** 0.25
        far = np.abs(np.exp(-1j * k * x)) ** 2
        assert decay_rate_dB_per_m(far, x) == pytest.approx(8.686 * abs(k.imag), rel=0.05)
        assert table.decay_rate_dB_per_m[0, j] > 8.686 * abs(k.imag)


def test_decay_rate_depends_on_the_static_load():
    table = decay_rates(TrackConfig(), [0.0, 100e3], 100.0, 5000.0)
    assert table.band_Hz[0] == 100.0 and table.band_Hz[-1] == 5000.0 and table.band_Hz.size == 18
    assert np.all(table.decay_rate_dB_per_m > 0)
    # stiffer, more damped pads under the load: faster decay in the low bands
    assert np.all(table.decay_rate_dB_per_m[1, :8] > table.decay_rate_dB_per_m[0, :8])


@pytest.mark.parametrize("rail", [Rail(), TIM], ids=["eb", "timoshenko"])
def test_mesh_rule_within_half_a_percent_of_q16(rail):
    f = np.unique(np.round(np.geomspace(50, 2000, 120)))
    base = TrackConfig(rail=rail, geometry=Geometry(bays=40, ends="absorbing",
                                                    elements_per_bay=1))
    top = 2000.0
    fine = refine(base, top)
    q_ref = 64 if rail.timoshenko else 16
    assert fine.geometry.elements_per_bay < q_ref
    ref_model = dataclasses.replace(fine.geometry, elements_per_bay=q_ref)
    for fmax in (500.0, top):
        cfg = refine(base, fmax)
        sel = f <= fmax
        H = receptance(cfg.model(), f[sel], 100e3)
        Href = receptance(TrackModel(rail=rail, geometry=ref_model), f[sel], 100e3)
        assert np.max(np.abs(H / Href - 1)) < 0.005
    # and the configured coarse mesh is not: the rule is needed
    H1 = receptance(base.model(), f, 100e3)
    Href = receptance(TrackModel(rail=rail, geometry=ref_model), f, 100e3)
    assert np.max(np.abs(H1 / Href - 1)) > 0.02


def test_mesh_rule_refuses_naming_the_limit():
    with pytest.raises(ValueError, match=r"track.elements_per_bay .* frequencies up to 2000 Hz"):
        refine(TrackConfig(rail=TIM), 2500.0)
    with pytest.raises(ValueError, match=r"track.elements_per_bay .* frequencies up to \d+ Hz"):
        refine(TrackConfig(), 100000.0)


def test_mesh_rule_resolves_the_pinned_pinned_peak():
    # the lightly damped Euler-Bernoulli pinned-pinned peak (1422 Hz on 0.6 m bays) needs
    # q >= 14 once f_max reaches 0.95 of it: q = 10 (the N = 16 rule alone) is 0.87 % off there
    from railpad_sim.solve.mesh import (
        max_frequency_Hz,
        pinned_pinned_Hz,
        required_elements_per_bay,
    )
    f_pp = pinned_pinned_Hz(Rail(), 0.6)
    assert abs(f_pp - 1422.6) < 0.1
    assert required_elements_per_bay(Rail(), 0.6, 0.94 * f_pp) == 8
    assert required_elements_per_bay(Rail(), 0.6, 0.95 * f_pp) == 14
    assert required_elements_per_bay(Rail(), 0.6, 2000.0) == 14
    assert max_frequency_Hz(Rail(), 0.6 / 8) == pytest.approx(0.95 * f_pp)
    assert max_frequency_Hz(Rail(), 0.6 / 14) > 2000.0
    # whole hertz: at f_pp itself a mid-span load drives an undamped mode (nodes at the pads,
    # which then do not move): the receptance is unbounded there, relative errors meaningless
    f = np.arange(1402.0, 1444.0, 2.0)
    mid = {q: receptance(TrackModel(geometry=Geometry(bays=40, ends="absorbing",
                                                      elements_per_bay=q, load_offset_m=0.3)), f)
           for q in (10, 14, 32)}
    assert np.max(np.abs(mid[10] / mid[32] - 1)) > 0.006
    assert np.max(np.abs(mid[14] / mid[32] - 1)) < 0.005
