"""The streaming steady-state estimator (the sweep_node's) against the core's fits and batched
run; its compiled and numpy checks against each other."""
import numpy as np
import pytest

from railpad_sim.solve import settling, streaming
from railpad_sim.solve.linear import linearise
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.steady import SettlingCriteria, estimate
from railpad_sim.solve.streaming import PointEstimator

DT = 2.5e-5
WAYS = [False, True] if streaming.COMPILED else [False]


@pytest.fixture(params=WAYS, ids=lambda c: "compiled" if c else "numpy")
def compiled(request):
    return request.param


def test_estimator_matches_steady_estimate_for_whole_sample_periods(compiled):
    """With 1/(f dt) an integer the windows and numbers are those of steady.estimate."""
    f, spp, start = 100.0, 400, 1234          # 1 / (f dt) = 400 exactly
    steps = start + 1 + np.arange(30 * spp)
    t = (steps - start) * DT
    y = 3e-3 + 2e-9 * np.sin(2 * np.pi * f * t - 0.7) + 1e-9 * np.exp(-t / 0.02)
    for tol, max_periods in ((1e-12, 12), (1e-3, 400)):
        crit = SettlingCriteria(window_periods=2, min_periods=4, max_periods=max_periods,
                                tolerance=tol)
        est = PointEstimator(f, 2.0, DT, start, crit, compiled=compiled)
        for k in range(0, steps.size, 700):                 # batches of any size
            est.add(steps[k:k + 700], y[k:k + 700])
        ss = est.result
        assert ss is not None and ss.periods < 30
        assert ss.settled == (tol == 1e-3)
        if not ss.settled:
            assert ss.periods == max_periods
        n = ss.periods * spp
        h, change = estimate(t[:n], y[:n], f, 2.0, spp, 2)
        assert ss.receptance_m_per_N == pytest.approx(h, rel=1e-12)
        assert ss.change == pytest.approx(change, rel=1e-9)
        assert change > tol or ss.settled
        # and the estimate one period earlier had not settled
        if ss.settled and ss.periods > 4:
            _, before = estimate(t[:n - spp], y[:n - spp], f, 2.0, spp, 2)
            assert before > tol


@pytest.mark.parametrize("f", [215.0, 333.3, 470.0])
def test_estimator_non_integer_periods(f, compiled):
    crit = SettlingCriteria(window_periods=2, min_periods=4, max_periods=200, tolerance=1e-6)
    start = 77
    steps = start + 1 + np.arange(int(60 / (f * DT)))
    t = (steps - start) * DT
    H = 1.3e-9 * np.exp(-1j * 0.9)
    y = 1e-3 + np.imag(H * np.exp(1j * 2 * np.pi * f * t)) + 5e-10 * np.exp(-t / 0.01)
    est = PointEstimator(f, 1.0, DT, start, crit, compiled=compiled)
    est.add(steps, y)
    ss = est.result
    assert ss is not None and ss.settled
    assert abs(ss.receptance_m_per_N / H - 1) < 1e-5
    # periods are counted from load_start_step: samples before it are ignored
    est2 = PointEstimator(f, 1.0, DT, start, crit, compiled=compiled)
    est2.add(np.arange(start - 500, start + 1), np.zeros(501))
    est2.add(steps, y)
    assert est2.result.receptance_m_per_N == ss.receptance_m_per_N


@pytest.mark.parametrize("f", [100.0, 215.0, 987.0])
def test_estimator_same_numbers_in_any_batching_and_with_gaps(f, compiled):
    """Checks run all at once on gap-free samples and one by one where a sample is missing:
    the same numbers either way, and those of the core's batched run on the same samples."""
    from railpad_sim.solve.steady import _estimate
    crit = SettlingCriteria(window_periods=2, min_periods=4, max_periods=300, tolerance=1e-5)
    start = 40
    steps = start + 1 + np.arange(int(0.2 / DT))
    t = (steps - start) * DT
    y = 2e-3 + 1e-9 * np.sin(2 * np.pi * f * t - 0.3) + 4e-10 * np.exp(-t / 0.015)
    results = []
    for size in (len(steps), 1000, 97, 1):
        est = PointEstimator(f, 1.0, DT, start, crit, compiled=compiled)
        for k in range(0, steps.size, size):
            if est.add(steps[k:k + size], y[k:k + size]) is not None:
                break
        results.append(est.result)
    for ss in results[1:]:
        assert ss.periods == results[0].periods and ss.settled
        assert ss.receptance_m_per_N == pytest.approx(results[0].receptance_m_per_N, rel=1e-12)
        assert ss.change == pytest.approx(results[0].change, rel=1e-9)
    ss = results[0]
    spp = 1.0 / (f * DT)
    window, shift, end = (int(np.rint(x)) for x in (2 * spp, spp, ss.periods * spp))
    h, change = _estimate(t[:end], y[:end], f, 1.0, window, shift)
    assert ss.receptance_m_per_N == pytest.approx(h, rel=1e-10)
    assert ss.change == pytest.approx(change, rel=1e-6)
    # a missing sample early on: the check-by-check path, same result once past the gap
    est = PointEstimator(f, 1.0, DT, start, crit, compiled=compiled)
    keep = np.ones(steps.size, dtype=bool)
    keep[5] = False
    est.add(steps[keep], y[keep])
    assert est.result.periods == ss.periods
    assert est.result.receptance_m_per_N == pytest.approx(ss.receptance_m_per_N, rel=1e-10)


def test_estimator_and_batched_run_agree_where_rounding_moves_the_first_check(compiled):
    """min_periods = window_periods + 1 and a frequency whose rounding puts the earlier window's
    first sample at step 0 (no sample there): both start one check later, with equal numbers."""
    from railpad_sim.model.track import Geometry
    from railpad_sim.solve.settling import first_check
    from railpad_sim.solve.steady import batched_steady_state
    from railpad_sim.solve.track_config import TrackConfig
    f = 981.35
    spp = 1.0 / (f * DT)
    window, shift = int(np.rint(2 * spp)), int(np.rint(spp))
    assert int(np.rint(3 * spp)) - shift - window < 0 and first_check(spp, window, shift, 3) == 4
    from railpad_sim.solve.steady import reflection_wait_periods
    crit = SettlingCriteria(window_periods=2, min_periods=3, max_periods=400, tolerance=1e-3)
    model = TrackConfig(geometry=Geometry(bays=200)).model()
    assert reflection_wait_periods(model, f, crit) == 0      # only the rounding moves it
    lin = linearise(model, solve_static(model, 20e3))
    (core,) = batched_steady_state(lin, [f], DT, crit)
    from railpad_sim.solve.loads import HarmonicPointLoad
    from railpad_sim.solve.stepper import make_stepper
    st = make_stepper(lin.system, DT, HarmonicPointLoad(lin.system.n_dofs, lin.load_dof, 1.0, f))
    y = st.advance(core.periods * shift + 10, record_dofs=lin.load_dof)
    est = PointEstimator(f, 1.0, DT, 0, crit, compiled=compiled)
    est.add(np.arange(1, y.size + 1), y)
    assert est.result.periods == core.periods
    assert est.result.receptance_m_per_N == pytest.approx(core.receptance_m_per_N, rel=1e-10)


@pytest.mark.skipif(not streaming.COMPILED, reason=f"numba unavailable: {streaming.REASON}")
@pytest.mark.parametrize("f", [30.0, 215.0, 640.0, 990.0])
def test_compiled_and_numpy_checks_agree_on_a_track_response(f):
    """The FE track's load-point response from rest (end reflections and all), fed in uneven
    batches: the compiled checks decide at the same period with the numpy checks' numbers."""
    from railpad_sim.model.track import Geometry
    from railpad_sim.solve.loads import HarmonicPointLoad
    from railpad_sim.solve.stepper import make_stepper
    from railpad_sim.solve.track_config import TrackConfig
    model = TrackConfig(geometry=Geometry(bays=40)).model()
    lin = linearise(model, solve_static(model, 50e3))
    crit = SettlingCriteria(window_periods=2, min_periods=4, max_periods=400, tolerance=1e-4)
    st = make_stepper(lin.system, DT, HarmonicPointLoad(lin.system.n_dofs, lin.load_dof, 1.0, f))
    y = st.advance(int(60 / (f * DT)), record_dofs=lin.load_dof)
    steps = 1 + np.arange(y.size)
    rng = np.random.default_rng(7)
    cuts = np.cumsum(rng.integers(1, 700, size=y.size // 300 + 2))
    # from the first sample; and with the first 1.5 periods missing (the first check's earlier
    # window then starts before the samples: fitted check by check until the gap-free pass
    # can take over)
    for skip in (0, int(1.5 / (f * DT))):
        out = {}
        for way in (False, True):
            est = PointEstimator(f, 1.0, DT, 0, crit, compiled=way)
            for a, b in zip(np.r_[skip, cuts], cuts):
                if est.add(steps[a:b], y[a:b]) is not None:
                    break
            out[way] = est.result
        assert out[True] is not None and out[True].settled
        assert out[True].periods == out[False].periods
        assert out[True].receptance_m_per_N == pytest.approx(out[False].receptance_m_per_N,
                                                             rel=1e-12)
        assert out[True].change == pytest.approx(out[False].change, rel=1e-6)


def test_reflections_beyond_max_periods_leave_the_point_unsettled(compiled):
    """100 bays under 100 kN at 950 Hz need ~55 periods for their end reflections (the first is
    back after ~21): with max_periods 15 the point is decided at 15 and reported not settled,
    by the batched run and by the streaming estimator alike, though its successive fits agree
    within the tolerance there."""
    from railpad_sim.model.track import Geometry, TrackModel
    from railpad_sim.solve.loads import HarmonicPointLoad
    from railpad_sim.solve.steady import batched_steady_state, reflection_wait_periods
    from railpad_sim.solve.stepper import make_stepper
    model = TrackModel(geometry=Geometry(bays=100))
    lin = linearise(model, solve_static(model, 100e3))
    f, dt = 950.0, 1.0 / (40 * 950.0)
    crit = SettlingCriteria(tolerance=1e-4, max_periods=15)
    wait = reflection_wait_periods(model, f, crit)
    assert wait > 15
    (core,) = batched_steady_state(lin, [f], dt, crit)
    assert core.periods == 15 and not core.settled and core.change < 1e-4
    st = make_stepper(lin.system, dt, HarmonicPointLoad(lin.system.n_dofs, lin.load_dof, 1.0, f))
    y = st.advance(16 * 40, record_dofs=lin.load_dof)
    est = PointEstimator(f, 1.0, dt, 0, crit, wait, compiled=compiled)
    ss = est.add(np.arange(1, y.size + 1), y)
    assert ss.periods == 15 and not ss.settled
    assert ss.receptance_m_per_N == pytest.approx(core.receptance_m_per_N, rel=1e-10)
    # a sample missing (the check-by-check path), and no damping at all (the wait never ends)
    import math
    keep = np.ones(y.size, dtype=bool)
    keep[100] = False
    for wait_periods, k in ((wait, keep), (math.inf, slice(None))):
        est = PointEstimator(f, 1.0, dt, 0, crit, wait_periods, compiled=compiled)
        gappy = est.add(np.arange(1, y.size + 1)[k], y[k])
        assert gappy.periods == 15 and not gappy.settled and gappy.change < 1e-4
        assert gappy.receptance_m_per_N == pytest.approx(core.receptance_m_per_N, rel=1e-10)


@pytest.mark.parametrize("f", [12.0, 215.0, 990.0])
def test_settle_watch_decides_in_the_run_of_the_estimators_deciding_step(f, compiled):
    """SettleWatch (the track_node's) fed the track's response in runs of 100 steps (and in
    uneven runs) says "decided" first in the run that holds the step where PointEstimator
    decides; a run that does not follow on ends the watch."""
    from railpad_sim.model.track import Geometry
    from railpad_sim.solve.loads import HarmonicPointLoad
    from railpad_sim.solve.steady import reflection_wait_periods
    from railpad_sim.solve.stepper import make_stepper
    from railpad_sim.solve.track_config import TrackConfig
    model = TrackConfig(geometry=Geometry(bays=60)).model()
    lin = linearise(model, solve_static(model, 25e3))
    crit = SettlingCriteria(tolerance=1e-5)
    wait = reflection_wait_periods(model, f, crit)
    st = make_stepper(lin.system, DT, HarmonicPointLoad(lin.system.n_dofs, lin.load_dof, 1.0, f))
    y = st.advance(int((40 if f < 100 else 150) / (f * DT)), record_dofs=lin.load_dof)
    start = 500                                      # the load started after step 500
    est = PointEstimator(f, 1.0, DT, start, crit, wait, compiled=compiled)
    est.add(start + 1 + np.arange(y.size), y)
    assert est.result is not None and est.result.settled
    decided = start + est.check_step(est.result.periods)
    rng = np.random.default_rng(3)
    for sizes in (np.full(y.size // 100 + 1, 100), rng.integers(1, 900, size=y.size)):
        watch = streaming.SettleWatch(f, DT, start, crit, wait, compiled=compiled)
        a = 0
        for size in sizes:
            first, run = start + 1 + a, y[a:a + size]
            if watch.add_run(first, run):
                assert first <= decided <= first + run.size - 1
                break
            a += size
        else:
            pytest.fail("never decided")
        assert watch.add_run(first + run.size, y[a + size:a + size + 10])   # stays decided
    if compiled:          # (the numpy path is the estimator's own, which takes gaps)
        gap = streaming.SettleWatch(f, DT, start, crit, wait, compiled=compiled)
        gap.add_run(start + 1, y[:50])
        gap.add_run(start + 60, y[59:])
        assert gap.ended and not gap.decided


def test_reflection_waits_are_the_cores_kept_per_frequency(monkeypatch):
    from railpad_sim.model.track import Geometry, TrackModel
    from railpad_sim.solve import steady
    model, crit = TrackModel(geometry=Geometry(bays=100)), SettlingCriteria()
    waits = steady.ReflectionWaits(model, crit)
    expected = [steady.reflection_wait_periods(model, f, crit) for f in (150.0, 700.0, 950.0)]
    assert [waits(f) for f in (150.0, 700.0, 950.0)] == expected and expected[2] > 0
    monkeypatch.setattr(steady, "reflection_wait_periods", lambda *a: pytest.fail("again"))
    assert waits(950.0) == expected[2]


def test_prepare_computes_the_projections_the_estimators_then_use(monkeypatch):
    """streaming.prepare (a sweep, before its first command) leaves nothing for the
    estimators of those frequencies to compute: their projections are the prepared ones."""
    crit = SettlingCriteria(window_periods=3)
    freqs = [10.0, 123.4, 217.0, 999.0]          # 1 / (f dt) not an integer for most
    settling.window_projection.cache_clear()
    streaming.prepare(freqs, DT, crit)
    assert settling.window_projection.cache_info().currsize == len(freqs)
    monkeypatch.setattr(np.linalg, "pinv", lambda *a: pytest.fail("computed again"))
    for f in freqs:
        est = PointEstimator(f, 1.0, DT, 0, crit)
        est._window_projection()
    info = settling.window_projection.cache_info()
    assert (info.hits, info.misses) == (len(freqs), len(freqs))
