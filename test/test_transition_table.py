"""A transition from a table (feature ``transition`` with ``table_positions_m``).

- a two-row table from 1 to f over [start, start + length] is the linear transition: the same
  pad laws, to rounding (the same factors by different arithmetic: the
  interpolation ``1 + t (f - 1)`` vs numpy's ``interp``; asserted to 1e-15 relative);
- the static deflection over a three-segment table (stiffening then softening) against the
  dense assembly of the track_features page: its tolerance (1e-9, argued there);
- bad tables: one-line errors.
"""
import numpy as np
import pytest

from railpad_sim.errors import ConfigError
from railpad_sim.model.feature_list import parse_features
from railpad_sim.model.track import Geometry, TrackModel
from railpad_sim.solve.static import solve_static
from railpad_sim.verification.pages.track_features import (
    DENSE_RTOL,
    TABLE,
    TABLE_LOADS_AT_M,
    _law,
    dense_static,
    table_model,
)


def model(features, bays=100, load_at_m=30.0):
    return TrackModel(geometry=Geometry(bays=bays, load_offset_m=load_at_m - bays * 0.3),
                      pad=_law(), features=parse_features(features))


def test_a_two_row_table_is_the_linear_transition():
    lin = model([{"kind": "transition", "layer": "pad", "start_m": 24.0, "length_m": 6.0,
                  "stiffness_factor": 4.0, "damping_factor": 2.0}])
    tab = model([{"kind": "transition", "layer": "pad", "table_positions_m": [24.0, 30.0],
                  "table_stiffness_factors": [1.0, 4.0], "table_damping_factors": [1.0, 2.0]}])
    a = np.asarray(lin.pad_laws.a1_kN_per_mm)
    b = np.asarray(tab.pad_laws.a1_kN_per_mm)
    np.testing.assert_allclose(b, a, rtol=1e-15, atol=0)
    np.testing.assert_allclose(tab.pad_laws.damping_c0_N_s_per_m,
                               lin.pad_laws.damping_c0_N_s_per_m, rtol=1e-15, atol=0)


def test_table_factors_are_linear_between_rows_and_held_beyond():
    m = model([TABLE])
    a1 = np.asarray(m.pad_laws.a1_kN_per_mm) / 20.0
    x = m.pad_x_m
    np.testing.assert_allclose(a1, np.interp(x, TABLE["table_positions_m"],
                                             TABLE["table_stiffness_factors"]), rtol=1e-15)
    assert a1[x < 20].tolist() == [1.0] * int(np.sum(x < 20))
    assert np.all(a1[x >= 36] == 0.5)
    assert a1[int(round(27.0 / 0.6))] == pytest.approx(3.5)
    assert np.all(np.asarray(m.pad_laws.damping_c0_N_s_per_m) == m.pad.damping_c0_N_s_per_m)


@pytest.mark.parametrize("load_at_m", TABLE_LOADS_AT_M)
def test_static_deflection_over_a_table_equals_the_dense_assembly(load_at_m):
    m = table_model(load_at_m)
    w = m.node_displacements_m(solve_static(m, 80e3).u_m)
    ref = dense_static(m, 80e3)[0]
    assert np.max(np.abs(w - ref)) <= DENSE_RTOL * np.max(np.abs(ref))


@pytest.mark.parametrize("keys,field,text", [
    ({"table_positions_m": [20.0]}, "table_positions_m", "at least two"),
    ({"table_positions_m": [24.0, 20.0]}, "table_positions_m", "increasing"),
    ({"table_positions_m": [20.0, 24.0], "table_stiffness_factors": [1.0]},
     "table_stiffness_factors", "one factor per position: 2"),
    ({"table_positions_m": [20.0, 24.0], "table_stiffness_factors": [1.0, 0.0]},
     "table_stiffness_factors", "> 0"),
    ({"table_positions_m": [20.0, 80.0], "table_stiffness_factors": [1.0, 2.0]},
     "table_positions_m", "<= 60"),
    ({"table_positions_m": [20.0, 24.0]}, "table_stiffness_factors", "a factor per position"),
    ({"table_positions_m": [20.0, 24.0], "table_stiffness_factors": [1.0, 2.0],
      "length_m": 3.0}, "length_m", "not given with a table"),
    ({"table_positions_m": 20.0}, "table_positions_m", "a non-empty list"),
])
def test_bad_tables_are_one_line_errors(keys, field, text):
    with pytest.raises(ConfigError) as e:
        model([{"kind": "transition", "layer": "pad", **keys}])
    assert e.value.field == f"features[0].{field}" and text in str(e.value)
    assert "\n" not in str(e.value)


def test_a_table_overlapping_a_pad_override_is_an_error():
    with pytest.raises(ConfigError, match="does not overlap"):
        model([TABLE, {"kind": "pad", "positions_m": [27.0], "stiffness_factor": 2.0}])
    model([TABLE, {"kind": "pad", "positions_m": [12.0], "stiffness_factor": 2.0}])
