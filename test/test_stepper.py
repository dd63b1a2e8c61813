"""Bathe composite time stepping against the frequency-domain solution of the same model."""
import numpy as np
import pytest

from railpad_sim.model.track import Geometry, TrackModel
from railpad_sim.solve.bathe import BatheStepper
from railpad_sim.solve.frequency import fe_receptance
from railpad_sim.solve.linear import linearise
from railpad_sim.solve.loads import Harmonic, PointLoad
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.steady import SettlingCriteria, fit_harmonic, time_domain_steady_state

# tolerances and the reference oscillator, defined once with the verification report's cases
from railpad_sim.verification.pages import time_domain as td

MODEL = TrackModel()


@pytest.fixture(scope="module")
def tracks():
    return {p: linearise(MODEL, solve_static(MODEL, p)) for p in (0.0, 100e3)}


@pytest.mark.parametrize("load_N", [0.0, 100e3])
@pytest.mark.parametrize("f0", [100.0, 218.0, 500.0])
def test_steady_state_matches_frequency_domain(tracks, load_N, f0):
    # tolerances argued in time_domain.TIME_WHY
    lin = tracks[load_N]
    ss = time_domain_steady_state(lin, f0, SettlingCriteria(steps_per_period=40,
                                                            tolerance=td.HARMONIC_TOLERANCE))
    assert ss.settled
    H = fe_receptance(lin.system, lin.load_dof, [f0])[0]
    assert ss.amplitude_m_per_N == pytest.approx(abs(H), rel=td.TIME_AMPLITUDE_RTOL)
    assert abs(np.degrees(np.angle(ss.receptance_m_per_N / H))) < td.TIME_PHASE_DEG


@pytest.mark.parametrize("f0", [218.0, 500.0])
def test_second_order_convergence(tracks, f0):
    lin = tracks[0.0]
    H = fe_receptance(lin.system, lin.load_dof, [f0])[0]
    errors = []
    for spp in (20, 40, 80):
        ss = time_domain_steady_state(lin, f0, SettlingCriteria(steps_per_period=spp,
                                                                tolerance=1e-8, max_periods=2000))
        errors.append(abs(ss.receptance_m_per_N / H - 1))
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    lo, hi = td.ORDER_RATIO_RANGE
    for r in ratios:   # 4 for a second-order scheme
        assert lo < r < hi, (errors, ratios)
    # the report's measurement is this one
    assert td.convergence(f0, (20, 40, 80)) == pytest.approx(errors, rel=1e-9)


def test_free_vibration_single_dof_against_exact_solution():
    # one mass-spring-damper, M = 2 kg, K = 800 N/m, C = 4 N s/m, released from u0 = 1 mm
    # (the report's case time_domain/sdof)
    err, st = td.sdof_free_vibration()
    assert err < td.SDOF_ERROR_REL
    dt = 2 * np.pi / 20.0 / 200
    assert st.n_steps == 400 and st.t_s == pytest.approx(400 * dt)
    assert st.n_factorizations == 3     # two effective matrices and the mass, once each


def test_batched_cases_equal_single_cases(tracks):
    lin = tracks[0.0]
    dt, f = 2.5e-5, np.array([150.0, 400.0])
    many = BatheStepper(lin.system, dt, PointLoad(lin.system.n_dofs, lin.load_dof,
                                                   Harmonic(np.ones(2), f)))
    ym = many.advance(300, record_dofs=lin.load_dof)
    for k in range(2):
        one = BatheStepper(lin.system, dt, PointLoad(lin.system.n_dofs, lin.load_dof,
                                                      Harmonic(1.0, f[k])))
        np.testing.assert_allclose(one.advance(300, record_dofs=lin.load_dof), ym[:, k],
                                   rtol=1e-12, atol=1e-25)


def test_fit_harmonic_recovers_a_known_signal():
    t = np.arange(80) / (40 * 50.0)
    y = 3.0 + 2.0 * np.sin(2 * np.pi * 50 * t - 0.3)
    z, y0 = fit_harmonic(t, y, 50.0)
    assert y0 == pytest.approx(3.0) and abs(z) == pytest.approx(2.0)
    assert np.angle(z) == pytest.approx(-0.3)


def test_bad_step_is_rejected():
    lin = linearise(TrackModel(geometry=Geometry(bays=4)),
                    solve_static(TrackModel(geometry=Geometry(bays=4)), 0.0))
    with pytest.raises(ValueError, match="dt_s"):
        BatheStepper(lin.system, 0.0, lambda t: np.zeros(lin.system.n_dofs))
    with pytest.raises(ValueError, match="frequency_Hz"):
        time_domain_steady_state(lin, float("nan"))


def test_batched_sweep_equals_one_case_path(tracks):
    # the same frequencies at the same step, all columns together or each alone: same results
    from railpad_sim.solve.steady import batched_steady_state
    lin = tracks[100e3]
    freqs = np.array([260.0, 300.0, 355.0, 420.0, 500.0])
    dt = 1.0 / (40 * 500.0)
    crit = SettlingCriteria(tolerance=1e-5)
    many = batched_steady_state(lin, freqs, dt, crit)
    for f, ss in zip(freqs, many):
        (one,) = batched_steady_state(lin, [f], dt, crit)
        assert ss.periods == one.periods and ss.settled
        assert ss.receptance_m_per_N == pytest.approx(one.receptance_m_per_N, rel=1e-10)
    # and each agrees with the frequency domain (>= 40 steps per period for every column)
    H = fe_receptance(lin.system, lin.load_dof, freqs)
    np.testing.assert_allclose([abs(s.receptance_m_per_N) for s in many], np.abs(H), rtol=0.005)


def test_short_track_waits_for_its_end_reflections():
    """100 bays under 100 kN at 950 Hz: the successive-fit test alone is passed after 15
    periods, 0.9 % off the steady state, before the waves sent to the ends (30 m away) are
    back; waiting for the reflections that still matter gives the steady state (the
    verification case time_domain/end_reflections: its tolerances)."""
    from railpad_sim.model.track import Geometry, TrackModel
    from railpad_sim.solve.steady import reflection_wait_periods
    from railpad_sim.verification.pages import time_domain as td
    crit = SettlingCriteria(tolerance=1e-4)
    # the same track twice as long: at 700 Hz its reflections have decayed below the
    # tolerance by the time they are back; at 950 Hz not yet
    assert reflection_wait_periods(TrackModel(geometry=Geometry(bays=200)), 700.0, crit) == 0
    assert 0 < reflection_wait_periods(TrackModel(geometry=Geometry(bays=200)), 950.0, crit)
    model = TrackModel(geometry=Geometry(bays=100))
    assert reflection_wait_periods(model, 150.0, crit) == 0            # below the cut-on
    r = td.end_reflections()
    assert 45 <= r.wait_periods <= 65  # ~2.5 round trips of ~21 periods, stretched, + 3
    assert r.wait_periods >= r.round_trip_periods
    assert r.waited_periods >= r.wait_periods
    assert r.waited_deviation < td.REFLECTION_SETTLED_RTOL
    assert r.early_periods < 25 and r.early_deviation > td.REFLECTION_EARLY_MIN
    assert 700 < r.first_wait_Hz < 950
