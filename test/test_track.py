"""Element and assembly checks of the FE rail (paper Eq. 6-9)."""
import numpy as np
import pytest
import scipy.linalg as sl

from railpad_sim.errors import ConfigError
from railpad_sim.model import banded
from railpad_sim.model.track import (
    Geometry,
    Rail,
    TrackModel,
    assemble,
    element_mass,
    element_stiffness,
)

EI, M_PER_L = 6.4e6, 60.21


def free_beam(n_el=10, L=0.3):
    return assemble(n_el, element_stiffness(EI, L), element_mass(M_PER_L, L))


def test_free_beam_has_exactly_two_rigid_body_modes():
    K, M = free_beam()
    x = np.arange(11) * 0.3
    translation = np.zeros(22)
    translation[0::2] = 1.0
    rotation = np.zeros(22)
    rotation[0::2], rotation[1::2] = x, 1.0   # w = x, theta = dw/dx = 1
    Kd = K.toarray()
    for r in (translation, rotation):
        assert np.max(np.abs(Kd @ r)) < 1e-6 * np.max(np.abs(Kd))
    lam = sl.eigh(Kd, M.toarray(), eigvals_only=True)
    assert np.sum(np.abs(lam) < 1e-6 * lam.max()) == 2


def test_total_mass_is_m_times_length():
    K, M = free_beam(n_el=7, L=0.25)
    translation = np.zeros(16)
    translation[0::2] = 1.0
    assert translation @ M @ translation == pytest.approx(M_PER_L * 7 * 0.25, rel=1e-12)


def test_simply_supported_beam_central_deflection():
    # Hermite cubics are exact at the nodes for point loads: P l^3 / (48 EI)
    model = TrackModel(geometry=Geometry(bays=10, elements_per_bay=3))
    f = np.zeros(model.n_dofs)
    f[model.load_dof] = 1e4
    u = sl.solveh_banded(model.beam_stiffness_band, f, lower=True)
    span = 10 * 0.6
    assert u[model.load_dof] == pytest.approx(1e4 * span ** 3 / (48 * EI), rel=1e-10)


def test_band_storage_round_trip_and_matvec():
    model = TrackModel(geometry=Geometry(bays=4))
    ab = model.mass_band
    A = banded.to_sparse(ab).toarray()
    assert np.allclose(A, A.T)
    x = np.random.default_rng(0).normal(size=(model.n_dofs, 3))
    np.testing.assert_allclose(banded.matvec(ab, x), A @ x, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(banded.matvec(ab, x[:, 0]), A @ x[:, 0], rtol=1e-12, atol=1e-12)


def test_pads_and_load_point():
    model = TrackModel(geometry=Geometry(bays=6, elements_per_bay=2))
    assert model.n_pads == 7 and model.n_nodes == 13 and model.n_dofs == 24
    assert list(model.pad_dofs[[0, -1]]) == [-1, -1]          # simply supported ends
    assert model.load_x_m == pytest.approx(1.8)
    assert model.node_x_m[model.free_dofs[model.load_dof] // 2] == pytest.approx(1.8)


@pytest.mark.parametrize("cls, field, value, allowed", [
    (Rail, "bending_stiffness_N_m2", 0.0, ">= 1000"),
    (Rail, "mass_per_length_kg_per_m", -60.0, ">= 1"),
    (Rail, "mass_per_length_kg_per_m", float("nan"), "finite"),
    (Geometry, "pad_spacing_m", 0.0, ">= 0.01"),
    (Geometry, "elements_per_bay", 0, ">= 1"),
    (Geometry, "elements_per_bay", 1.5, "integer"),
    (Geometry, "bays", 7, "even"),
    (Geometry, "bays", 0, ">= 2")])
def test_bad_geometry_names_the_field(cls, field, value, allowed):
    with pytest.raises(ConfigError) as err:
        cls(**{field: value})
    assert f"{cls.section}.{field}" in str(err.value) and allowed in str(err.value)


def test_load_position_parameter():
    from railpad_sim.solve.frequency import fe_receptance
    from railpad_sim.solve.linear import linearise
    from railpad_sim.solve.static import solve_static
    g = Geometry(bays=40)
    assert TrackModel(geometry=g).load_x_m == pytest.approx(12.0)
    mids = [TrackModel(geometry=Geometry(bays=40, load_offset_m=s * 0.3)) for s in (1, -1)]
    assert mids[0].load_x_m == pytest.approx(12.3) and mids[1].load_x_m == pytest.approx(11.7)
    f = [100.0, 900.0]
    H = [fe_receptance(linearise(m, solve_static(m, 50e3)).system, m.load_dof, f) for m in mids]
    np.testing.assert_allclose(H[0], H[1], rtol=1e-9)          # symmetric about the middle pad
    over_pad = TrackModel(geometry=g)
    Hp = fe_receptance(linearise(over_pad, solve_static(over_pad, 50e3)).system,
                       over_pad.load_dof, f)
    assert abs(H[0][0]) > 1.02 * abs(Hp[0])   # between two pads the rail is softer (100 Hz)
    assert abs(abs(H[0][1]) / abs(Hp[1]) - 1) > 0.05  # and differs markedly near pinned-pinned
    for bad in (0.1, 12.0, -12.0):
        with pytest.raises(ConfigError, match="track.load_offset_m"):
            Geometry(bays=40, load_offset_m=bad)
