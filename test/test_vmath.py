"""railpad_sim.solve.backends.vmath: exp and log in plain arithmetic (the compiled pad loops'
damping power)
against libm, over the ranges the module states."""
import numpy as np
import pytest

from railpad_sim.solve.backends import jit

pytestmark = pytest.mark.skipif(not jit.AVAILABLE, reason=jit.REASON or "numba unavailable")


@pytest.fixture(scope="module")
def kernels():
    from numba import njit

    from railpad_sim.solve.backends.vmath import exp_small, log_pos

    @njit(error_model="numpy")
    def log_all(x, out):
        for i in range(x.size):
            out[i] = log_pos(x[i])

    @njit(error_model="numpy")
    def exp_all(x, out):
        for i in range(x.size):
            out[i] = exp_small(x[i])
    return log_all, exp_all


def ulps(got, ref):
    return np.abs(got - ref) / np.spacing(np.maximum(np.abs(ref), np.finfo(float).tiny))


def test_log_within_two_ulp_of_libm_over_the_normal_range(kernels):
    rng = np.random.default_rng(7)
    x = np.exp(rng.uniform(-700, 700, 200_000))
    edges = [1.0, 2.0, 0.5, np.nextafter(1.0, 0), np.nextafter(1.0, 2), np.sqrt(2), np.sqrt(0.5),
             np.finfo(float).tiny, np.finfo(float).max, 1e-12, 3.0]
    x = np.concatenate([x, edges])
    out = np.empty_like(x)
    kernels[0](x, out)
    ref = np.log(x)
    assert out[x == 1.0] == 0.0
    assert ulps(out, ref).max() <= 2.0


def test_exp_within_one_ulp_of_libm_and_clamped_beyond_708(kernels):
    rng = np.random.default_rng(8)
    y = np.concatenate([rng.uniform(-708, 708, 200_000), rng.uniform(-1, 1, 20_000),
                        [0.0, 1e-300, -1e-300, np.log(2) / 2, -np.log(2) / 2, 708.0, -708.0]])
    out = np.empty_like(y)
    kernels[1](y, out)
    assert out[y == 0.0] == 1.0
    assert ulps(out, np.exp(y)).max() <= 1.0
    big = np.array([709.0, 1e6, -709.0, -1e6])
    kernels[1](big, out[:4])
    np.testing.assert_allclose(out[:4], np.exp([708.0, 708.0, -708.0, -708.0]), rtol=1e-15)


def test_the_damping_power_matches_numpy_pow_to_rounding(kernels):
    """beta^r as the pad kernel takes it (beta above DAMPING_BETA_MIN = 1e-12, up to a pad force
    of 10^8 times p_c; r = 1.74 and others): relative error of a few ulp of the exponent's
    rounding, |r ln beta| < 50, so under 5e-15."""
    log_all, exp_all = kernels
    beta = np.exp(np.random.default_rng(9).uniform(np.log(1e-12), np.log(1e8), 100_000))
    lb = np.empty_like(beta)
    log_all(beta, lb)
    for r in (1.74, 0.5, 1.0, 2.3):
        got = np.empty_like(beta)
        exp_all(r * lb, got)
        assert np.max(np.abs(got / beta ** r - 1)) < 5e-15, r
