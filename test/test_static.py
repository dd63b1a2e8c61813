"""Static preloads and stiffnesses against the paper's Tables 1 and 2."""
import numpy as np
import pytest

from railpad_sim.errors import ConvergenceError, LiftOffError
from railpad_sim.static import NewtonSettings, solve_static
from railpad_sim.track import Geometry, TrackModel

LOADS_kN = [0, 25, 50, 75, 100]
# rows: pads 0, 0.6, ..., 3.0 m from the load; columns: LOADS_kN
TABLE1_PRELOAD_kN = np.array([
    [20.36, 28.47, 37.26, 48.24, 62.57],
    [20.36, 26.26, 32.09, 37.41, 41.75],
    [20.36, 23.08, 25.56, 27.50, 28.73],
    [20.36, 21.04, 21.62, 22.03, 22.24],
    [20.36, 20.18, 20.00, 19.83, 19.69],
    [20.36, 20.02, 19.70, 19.45, 19.28]])
TABLE2_STIFFNESS_MN_per_m = np.array([
    [20.00, 21.74, 28.60, 53.56, 102.16],
    [20.00, 20.96, 23.60, 28.80, 36.53],
    [20.00, 20.21, 20.75, 21.37, 21.85],
    [20.00, 20.01, 20.05, 20.08, 20.10],
    [20.00, 20.00, 20.00, 20.01, 20.01],
    [20.00, 20.00, 20.00, 20.00, 20.00]])

MODEL = TrackModel()


@pytest.fixture(scope="module")
def states():
    return {p: solve_static(MODEL, p * 1e3) for p in LOADS_kN}


@pytest.mark.parametrize("col, load_kN", list(enumerate(LOADS_kN)))
def test_table1_preloads(states, col, load_kN):
    # The paper prints the polynomial coefficients to three figures (a7 = 3.28 is known to
    # +-0.15 %) and the preloads to four. Preloads follow the load path, i.e. the beam's
    # equilibrium, and depend weakly on the coefficients: 1 % covers the rounding.
    mid = MODEL.middle_pad
    got = states[load_kN].preload_N[mid:mid + 6] / 1e3
    np.testing.assert_allclose(got, TABLE1_PRELOAD_kN[:, col], rtol=0.01)


@pytest.mark.parametrize("col, load_kN", list(enumerate(LOADS_kN)))
def test_table2_stiffnesses(states, col, load_kN):
    # k_t near the load is dominated by 7 a7 u^6: a 0.3 % difference in compression (from the
    # three-figure coefficients) moves it by about 2 %, hence 3 %.
    mid = MODEL.middle_pad
    got = states[load_kN].stiffness_N_per_m[mid:mid + 6] / 1e6
    np.testing.assert_allclose(got, TABLE2_STIFFNESS_MN_per_m[:, col], rtol=0.03)


def test_symmetry_equilibrium_and_far_pads(states):
    st = states[100]
    mid = MODEL.middle_pad
    np.testing.assert_allclose(st.preload_N[mid - 5:mid][::-1], st.preload_N[mid + 1:mid + 6],
                               rtol=1e-9)
    # pads carry the wheel load: sum of reactions equals P0 (ends carry no pad force)
    assert np.sum(st.preload_N - 20.36e3) == pytest.approx(100e3, rel=1e-9)
    # far from the load the pads are at the clip preload (Table 1, last row)
    assert st.preload_N[mid + 20] == pytest.approx(20.36e3, rel=1e-4)
    assert 1 <= st.iterations <= 10


def test_non_convergence_is_an_error():
    with pytest.raises(ConvergenceError, match="did not converge in 2 Newton iterations"):
        solve_static(MODEL, 100e3, NewtonSettings(max_iterations=2))


def test_lift_off_is_reported():
    # an upward pull of 100 kN: the middle pad takes ~40 %, more than its 20.36 kN clip preload
    model = TrackModel(geometry=Geometry(bays=40))
    with pytest.raises(LiftOffError, match="lifts the rail off") as err:
        solve_static(model, -100e3)
    assert model.middle_pad in err.value.pads
