"""The pad law (paper section 2) in SI units."""
import numpy as np
import pytest

from railpad_sim.errors import ConfigError
from railpad_sim.model.pad import PadLaw

PAD = PadLaw()


def test_unloaded_stiffness_is_a1():
    # Paper: "when fully unloaded, the railpad possesses an unloaded stiffness of a1 MN/m"
    assert PAD.tangent_stiffness_N_per_m(0.0) == pytest.approx(20.0e6)
    assert PAD.secant_stiffness_N_per_m(0.0) == pytest.approx(20.0e6)
    assert PAD.total_force_N(0.0) == pytest.approx(20.36e3)


def test_polynomial_in_kN_and_mm():
    # at u = 1 mm: p = 20 + 3.94 - 1.78 + 3.28 kN; k_t = 20 + 3*3.94 - 5*1.78 + 7*3.28 kN/mm
    assert PAD.force_N(1e-3) == pytest.approx((20 + 3.94 - 1.78 + 3.28) * 1e3)
    assert PAD.tangent_stiffness_N_per_m(1e-3) == pytest.approx(
        (20 + 3 * 3.94 - 5 * 1.78 + 7 * 3.28) * 1e6)
    assert PAD.secant_stiffness_N_per_m(1e-3) == pytest.approx(PAD.force_N(1e-3) / 1e-3)


def test_tangent_is_derivative_of_force():
    u = np.linspace(-1.5e-3, 1.5e-3, 13)
    h = 1e-9
    fd = (PAD.force_N(u + h) - PAD.force_N(u - h)) / (2 * h)
    np.testing.assert_allclose(PAD.tangent_stiffness_N_per_m(u), fd, rtol=1e-6)


def test_damping_law_and_unloaded_pads():
    c0, pc = 14.66e3, 20.36e3
    assert PAD.damping_N_s_per_m(pc) == pytest.approx(c0)
    # Eq. 4 at 60 kN: beta = (60 - 20.36) / 20.36
    beta = (60e3 - pc) / pc
    assert PAD.damping_N_s_per_m(60e3) == pytest.approx(c0 * (1 + beta ** 1.74))
    # below p_c: documented choice, damping stays c0, never NaN
    c = PAD.damping_N_s_per_m(np.array([0.0, 10e3, 19e3]))
    assert np.all(np.isfinite(c)) and np.allclose(c, c0)


def test_dynamic_stiffness():
    w = 2 * np.pi * 100
    kd = PAD.dynamic_stiffness_N_per_m(0.0, w)
    assert kd == pytest.approx(3.4 * 20e6 + 1j * w * 14.66e3)


@pytest.mark.parametrize("field, value", [
    ("a1_kN_per_mm", 0.0), ("a1_kN_per_mm", -1.0), ("clip_preload_N", 0.0),
    ("damping_c0_N_s_per_m", -1.0), ("damping_exponent_r", 0.0),
    ("dynamic_factor_gamma", 0.0), ("a3_kN_per_mm3", float("nan")),
    ("a5_kN_per_mm5", float("inf")), ("damping_reference_preload_N", -5.0)])
def test_bad_pad_parameters_name_the_field(field, value):
    with pytest.raises(ConfigError, match=rf"pad\.{field} = .* not allowed: a finite number"):
        PadLaw(**{field: value})


def test_non_monotonic_law_is_rejected():
    # a5 = -20 makes the tangent vanish near |u| = 1 mm: snap-through, no unique static state
    with pytest.raises(ConfigError, match="strictly increasing"):
        PadLaw(a5_kN_per_mm5=-20.0)
    with pytest.raises(ConfigError, match="strictly increasing"):
        PadLaw(a7_kN_per_mm7=-0.1)   # eventually decreasing
