"""Passes over a track that is not uniform, and random properties (issue 28's checks).

The passes and their tolerances are those of the verification page ``track_features``
(:mod:`railpad_sim.verification.pages.track_features`, computed in
:mod:`railpad_sim.verification.features_dynamics`), imported from there so that each number is
defined once:

- energy over a pass across a hanging sleeper on an undamped track: 1e-4 of the work fed in
  (measured ~1e-6), and no gain over a closing step beyond one step's penetration energy;
- a transition at constant speed: the low-passed deflection under the wheel follows the
  quasi-static one within 1 % of its change (measured ~0.5 %: the dashpots' lag), the
  low-passed contact force its quasi-static value within 1e-4 of the load;
- a 1 mm gap under one sleeper raises its neighbours' peak ballast force by tens of percent
  (Lundqvist and Dahlberg, 2005: 70 % on their track); the study's rise with speed is not
  reproduced on this model's default track (a strict xfail records it).
"""
import numpy as np
import pytest

from railpad_sim.model.components import Support
from railpad_sim.model.feature_list import parse_features
from railpad_sim.model.features import correlated_lognormal
from railpad_sim.model.track import Geometry, TrackModel
from railpad_sim.solve.static import solve_static
from railpad_sim.verification import features_dynamics as fd
from railpad_sim.verification.pages import track_features as page


# -- energy across a hanging sleeper -----------------------------------------------------------
def test_energy_balance_over_a_pass_across_a_hanging_sleeper():
    """page.ENERGY_WHY: E - E0 - W_in within 1e-4 of the work; the gap closes (once at least),
    and over every closing step the energy gains no more than one step's penetration energy
    1/2 k_b (x' dt)^2 (measured: a loss of ~3e-6 J against 7e-5 J allowed). Nothing else
    switches: no pad lifts off, the wheel keeps contact."""
    r = fd.hanging_energy()
    assert r.work_J > 10.0                          # the contact feeds in energy (~78 J)
    assert r.imbalance_J <= page.ENERGY_RTOL * r.work_J, r.imbalance_J / r.work_J
    assert len(r.closures) >= 1 and r.openings >= 1 and r.peak_gap_force_N > 1e3
    for step, gain, allowed in r.closures:
        assert gain <= allowed, (step, gain, allowed)
    assert r.pad_separations == 0 and r.wheel_losses == 0
    assert page.PAGE.case("hanging_energy").run("tiny").passed


# -- a transition at constant speed ------------------------------------------------------------
def test_a_transition_passed_at_constant_speed_is_quasi_static():
    """page.TRANSITION_WHY: the low-passed rail deflection under the wheel against P alpha(x)
    from solve_static along the transition, 1 % of its change (0.22 mm here; measured 0.49 %,
    the dashpots' lag c v / k ~ 2 cm times the slope); the low-passed contact force against
    P - m v^2 w_qs'' within 1e-4 of P (measured 7 N of 100 kN)."""
    r = fd.transition_pass()
    assert abs(r.change_m) > 0.1e-3                 # the transition matters: 0.22 mm
    assert r.max_deviation <= page.TRANSITION_RTOL, r.max_deviation
    assert abs(r.pass_change_m / r.change_m - 1) <= page.TRANSITION_RTOL
    assert r.max_force_deviation_N <= page.TRANSITION_FORCE_RTOL * fd.LOAD_N
    assert page.PAGE.case("transition_pass").run("tiny").passed


# -- Lundqvist and Dahlberg's hanging sleeper -------------------------------------------------
def test_a_hanging_sleeper_loads_its_neighbours_by_tens_of_percent():
    """page.TREND_WHY: the larger neighbour's peak ballast force, hanging (1 mm) over uniform,
    within 1.1-2.0 at 10 and 40 m/s (measured 1.29 and 1.27; 1.22 with the pads' static law);
    the study's own value, 1.7, is for its track, whose parameters could not be confirmed."""
    rows = fd.hanging_trend("tiny")
    for r in rows:
        assert page.TREND_RANGE[0] <= r["ratio"] <= page.TREND_RANGE[1], r
        assert min(r["ratios"]) >= page.TREND_RANGE[0], r       # both neighbours
    # the static law (solve_static along the sleepers) redistributes less: 1.22; the pass's
    # pads answer with their dynamic stiffness from the lowest speed on
    assert page.TREND_RANGE[0] <= fd.static_neighbour_ratio() < min(r["ratio"] for r in rows)
    assert page.PAGE.case("hanging_trend").run("tiny").passed


@pytest.mark.xfail(strict=True, reason="the study's rise with speed is not reproduced on the "
                   "default track: the ratio is flat, 1.29 at 10 m/s and 1.27 at 40 m/s")
def test_the_neighbours_ratio_rises_with_speed():
    rows = fd.hanging_trend("tiny")
    assert rows[-1]["ratio"] > rows[0]["ratio"]


# -- random properties ------------------------------------------------------------------------
SPACING_M, COV, CORRELATION_M = 0.6, 0.1, 2.0


def _effective_counts(n: int) -> tuple[float, float]:
    """(for the mean, for the variance) effective sample counts of ``n`` values of an AR(1)
    chain of lag-one correlation rho = exp(-d / l): the sample mean's variance is
    sigma^2 / n (1 + rho) / (1 - rho), the sample variance's 2 sigma^4 / n (1 + rho^2) /
    (1 - rho^2) (large n, Gaussian; the lognormal factors of CoV 0.1 are nearly so, their
    correlation rho within 1e-3 of the logarithms')."""
    rho = np.exp(-SPACING_M / CORRELATION_M)
    return n * (1 - rho) / (1 + rho), n * (1 - rho ** 2) / (1 + rho ** 2)


def test_the_effective_sample_counts_hold_over_many_seeds():
    """The sampling errors the next test allows, checked: over 400 seeds of 2001 correlated
    factors the spread of the sample means is sigma / sqrt(n_mean) and that of the sample
    CoVs CoV / sqrt(2 n_var), each within 15 % (the spread of a spread estimated from 400
    samples: 1 / sqrt(2 x 400) = 3.5 %, x 3, plus the lognormal's skewness on the CoV)."""
    n = 2001
    n_mean, n_var = _effective_counts(n)
    f = np.array([correlated_lognormal(n, SPACING_M, COV, CORRELATION_M, seed=s)
                  for s in range(400)])
    means, covs = f.mean(axis=1), f.std(axis=1) / f.mean(axis=1)
    assert np.std(means) == pytest.approx(COV / np.sqrt(n_mean), rel=0.15)
    assert np.std(covs) == pytest.approx(COV / np.sqrt(2 * n_var), rel=0.15)
    assert abs(means.mean() - 1) < 3 * COV / np.sqrt(n_mean * 400)       # unbiased


def _random_track(seed: int, bays: int = 2000) -> TrackModel:
    spec = [{"kind": "random", "layer": layer, "coefficient_of_variation": COV,
             "correlation_length_m": CORRELATION_M, "seed": seed + k}
            for k, layer in enumerate(("pad", "sleeper", "ballast"))]
    return TrackModel(geometry=Geometry(bays=bays), support=Support(type="ballasted"),
                      features=parse_features(spec))


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_generated_pads_and_sleepers_have_the_requested_mean_and_cov(seed):
    """A track of 2001 pads with CoV 0.1 and a 2 m correlation length (rho = exp(-0.3) =
    0.74): the sample mean of every generated property (pad a1, sleeper mass, ballast
    stiffness, each over its nominal) is 1 within 3 sigma / sqrt(n_mean) (n_mean = 298: 0.017)
    and its sample CoV is 0.1 within 3 CoV / sqrt(2 n_var) (n_var = 583: 0.0088). With the
    independent count n = 2001 instead the bounds would be 2.6x and 1.9x too tight."""
    m = _random_track(seed)
    n_mean, n_var = _effective_counts(m.n_pads)
    nominal = TrackModel(geometry=Geometry(bays=2), support=Support(type="ballasted"))
    props = {
        "pad a1": np.asarray(m.pad_laws.a1_kN_per_mm) / nominal.pad.a1_kN_per_mm,
        "sleeper mass": np.array([s.sleeper_mass_kg for s in m.layout.supports])
        / nominal.support.sleeper_mass_kg,
        "ballast": np.array([s.ballast_stiffness_N_per_m for s in m.layout.supports])
        / nominal.support.ballast_stiffness_N_per_m}
    for name, f in props.items():
        assert f.size == m.n_pads and np.all(f > 0)
        assert abs(f.mean() - 1) <= 3 * COV / np.sqrt(n_mean), name
        assert abs(f.std() / f.mean() - COV) <= 3 * COV / np.sqrt(2 * n_var), name
    # the layers scatter independently (their seeds differ): correlation ~ 1 / sqrt(n_mean)
    assert abs(np.corrcoef(props["pad a1"], props["ballast"])[0, 1]) < 3 / np.sqrt(n_mean)


def test_the_same_seed_gives_the_same_track():
    """Bit-equal: every band and the static state; another seed changes them (the damping
    band stays: the scatter is of stiffness and mass)."""
    a, b, c = _random_track(5, bays=60), _random_track(5, bays=60), _random_track(6, bays=60)
    for name in ("mass_band", "beam_stiffness_band", "structure_damping_band"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    for name in ("mass_band", "beam_stiffness_band"):
        assert not np.array_equal(getattr(a, name), getattr(c, name)), name
    np.testing.assert_array_equal(np.asarray(a.pad_laws.a1_kN_per_mm),
                                  np.asarray(b.pad_laws.a1_kN_per_mm))
    sa, sb = solve_static(a, 100e3), solve_static(b, 100e3)
    np.testing.assert_array_equal(sa.u_m, sb.u_m)
    assert not np.array_equal(sa.u_m, solve_static(c, 100e3).u_m)
