"""Static preloads and stiffnesses against the paper's Tables 1 and 2."""
import numpy as np
import pytest

from railpad_sim.errors import ConvergenceError, LiftOffError
from railpad_sim.model.track import Geometry, TrackModel
from railpad_sim.solve.static import NewtonSettings, solve_static

# the paper's tables and the tolerances, defined once with the verification report's case
from railpad_sim.verification.pages.static_tables import (
    EQUILIBRIUM_RTOL,
    PRELOAD_RTOL,
    STIFFNESS_RTOL,
    LOADS_kN,
    TABLE1_PRELOAD_kN,
    TABLE2_STIFFNESS_MN_per_m,
    equilibrium_errors,
)

MODEL = TrackModel()


@pytest.fixture(scope="module")
def states():
    return {p: solve_static(MODEL, p * 1e3) for p in LOADS_kN}


@pytest.mark.parametrize("col, load_kN", list(enumerate(LOADS_kN)))
def test_table1_preloads(states, col, load_kN):
    # tolerance argued in static_tables.PRELOAD_WHY (three-figure pad-law coefficients)
    mid = MODEL.middle_pad
    got = states[load_kN].preload_N[mid:mid + 6] / 1e3
    np.testing.assert_allclose(got, TABLE1_PRELOAD_kN[:, col], rtol=PRELOAD_RTOL)


@pytest.mark.parametrize("col, load_kN", list(enumerate(LOADS_kN)))
def test_table2_stiffnesses(states, col, load_kN):
    # tolerance argued in static_tables.STIFFNESS_WHY (k_t ~ 7 a7 u^6 near the load)
    mid = MODEL.middle_pad
    got = states[load_kN].stiffness_N_per_m[mid:mid + 6] / 1e6
    np.testing.assert_allclose(got, TABLE2_STIFFNESS_MN_per_m[:, col], rtol=STIFFNESS_RTOL)


def test_symmetry_equilibrium_and_far_pads(states):
    st = states[100]
    mid = MODEL.middle_pad
    np.testing.assert_allclose(st.preload_N[mid - 5:mid][::-1], st.preload_N[mid + 1:mid + 6],
                               rtol=1e-9)
    # pads carry the wheel load: sum of reactions equals P0 (ends carry no pad force)
    assert np.sum(st.preload_N - 20.36e3) == pytest.approx(100e3, rel=EQUILIBRIUM_RTOL)
    # far from the load the pads are at the clip preload (Table 1, last row)
    assert st.preload_N[mid + 20] == pytest.approx(20.36e3, rel=1e-4)
    assert 1 <= st.iterations <= 10


def test_equilibrium_errors_see_a_missing_reaction():
    # the report's equilibrium measure is zero-ish on the solution and sees 1 N taken off a pad
    import dataclasses

    from railpad_sim.api import Track
    st = Track().static(100e3)
    balance, asym = equilibrium_errors(st)
    assert balance <= EQUILIBRIUM_RTOL and asym <= EQUILIBRIUM_RTOL
    bad = dataclasses.replace(st, preload_N=st.preload_N - np.eye(st.preload_N.size)[3])
    balance, asym = equilibrium_errors(bad)
    assert balance == pytest.approx(1e-5, rel=1e-6) and asym > EQUILIBRIUM_RTOL


def test_non_convergence_is_an_error():
    with pytest.raises(ConvergenceError, match="did not converge in 2 Newton iterations"):
        solve_static(MODEL, 100e3, NewtonSettings(max_iterations=2))


def test_lift_off_is_reported():
    # an upward pull of 100 kN: the middle pad takes ~40 %, more than its 20.36 kN clip preload
    model = TrackModel(geometry=Geometry(bays=40))
    with pytest.raises(LiftOffError, match="lifts the rail off") as err:
        solve_static(model, -100e3)
    assert model.middle_pad in err.value.pads


#: the load extremes a command or the command line allows (simulation.LOAD_LIMIT_N)
def _extremes():
    from railpad_sim.sweep.simulation import LOAD_LIMIT_N
    return -LOAD_LIMIT_N, 0.0, 100e3, LOAD_LIMIT_N


def _mesh_sizes():
    low, high = (Geometry.__dataclass_fields__["elements_per_bay"].metadata[k]
                 for k in ("low", "high"))
    return range(low, high + 1)


def test_static_solve_converges_on_every_mesh_at_every_load():
    """The out-of-balance criterion is relative to the force scale (the rounding of K u: up to
    ~1e-4 N at 64 elements a bay, above the absolute 1e-6 N), and a step taken from a residual
    at that floor is converged (its increment, ~1e-12 m, is rounding): before, 100 kN failed
    from 38 elements a bay up on the developers' machine. Pulling 10 MN lifts the rail off,
    an answer, not a failure to converge; the default mesh takes its usual 7 iterations."""
    low, _, mid, high = _extremes()
    for q in _mesh_sizes():
        model = TrackModel(geometry=Geometry(elements_per_bay=q))
        for load in (mid, high):
            state = solve_static(model, load)
            assert state.iterations <= 40, (q, load, state.iterations)
        with pytest.raises(LiftOffError):
            solve_static(model, low)
    assert solve_static(MODEL, mid).iterations == 7


def test_frequency_solve_converges_on_every_mesh_at_every_load():
    from railpad_sim.api import Track
    low, zero, mid, high = _extremes()
    for q in _mesh_sizes():
        h = Track(elements_per_bay=q).receptance([300.0], static_load_N=[zero, mid, high])
        assert np.all(np.isfinite(h.receptance_m_per_N)), q
    with pytest.raises(LiftOffError):
        Track(elements_per_bay=64).receptance([300.0], static_load_N=low)
