"""The worked example of CONTRIBUTING.md, "How to add a component": a ground spring under the
rail at a position (a check rail's support, a bridge bearing), one component and one feature.

Checked against the track without it plus the spring added by hand to its stiffness band:
the static states must agree to rounding (1e-12 of the largest displacement; the same banded
solve of matrices that differ only in the order one diagonal entry's terms are added).
"""
import dataclasses
from typing import ClassVar

import numpy as np
from scipy.linalg import solve_banded

from railpad_sim.model import features
from railpad_sim.model.components import Stamps
from railpad_sim.model.feature_list import parse_features
from railpad_sim.model.features import Feature
from railpad_sim.model.pad import PadLaw
from railpad_sim.model.track import Geometry, TrackModel
from railpad_sim.solve.static import solve_static


# -- the component: its band contributions (and no internal force) ------------------------------
@dataclasses.dataclass(frozen=True, eq=False)
class GroundSpring:
    """A spring ``stiffness_N_per_m`` from the rail at node ``node`` to the ground."""

    node: int
    stiffness_N_per_m: float
    name: str = "ground_spring"

    def stamp(self, track, out: Stamps) -> None:
        w = track.dof_map[0]
        out.add_diagonal("K", [w[self.node]], self.stiffness_N_per_m)

    def internal_forces(self, track, relaxation_time_s: float) -> list:
        return []


# -- the feature that puts it on the track (its dict form: kind, position_m, stiffness) ---------
@dataclasses.dataclass(frozen=True)
class GroundSpringFeature(Feature):
    kind: ClassVar[str] = "ground_spring"
    keys: ClassVar[tuple[str, ...]] = ("positions_m", "stiffness_N_per_m")
    positions_m: tuple[float, ...] = ()
    stiffness_N_per_m: float = 0.0

    def claims(self, track):
        return [("ground_spring", i) for i in features._pads_at(self, track, self.positions_m)]

    def components(self, track):
        q = track.geometry.elements_per_bay
        return [GroundSpring(q * i, self.stiffness_N_per_m)
                for i in features._pads_at(self, track, self.positions_m)]


def test_a_new_component_is_one_class_and_one_registration(monkeypatch):
    monkeypatch.setitem(features.FEATURE_KINDS, "ground_spring", GroundSpringFeature)
    linear = PadLaw(a3_kN_per_mm3=0.0, a5_kN_per_mm5=0.0, a7_kN_per_mm7=0.0)
    with_spring = TrackModel(geometry=Geometry(bays=20), pad=linear, features=parse_features(
        [{"kind": "ground_spring", "positions_m": [6.0], "stiffness_N_per_m": 30e6}]))
    assert not with_spring.uniform
    assert [c.name for c in with_spring.components] == ["rail", "pads", "ground_spring"]
    st = solve_static(with_spring, 100e3)
    # by hand: the plain track's K with the pads (linear: a1) and the spring on the diagonal
    plain = TrackModel(geometry=Geometry(bays=20), pad=linear)
    K = plain.beam_stiffness_band.copy()
    K[0, plain.pad_pairs[0]] += linear.a1_kN_per_mm * 1e6
    K[0, plain.node_displacement_dofs[with_spring.load_node]] += 30e6
    full = np.zeros((2 * 3 + 1, plain.n_dofs))      # upper+lower form for solve_banded
    for k in range(4):
        full[3 + k, :plain.n_dofs - k] = K[k, :plain.n_dofs - k]
        full[3 - k, k:] = K[k, :plain.n_dofs - k]
    f = np.zeros(plain.n_dofs)
    f[plain.load_dof] = 100e3
    u = solve_banded((3, 3), full, f)
    assert np.max(np.abs(st.u_m - u)) <= 1e-12 * np.max(np.abs(u))
    assert st.u_m[plain.load_dof] < solve_static(plain, 100e3).u_m[plain.load_dof] * 0.9
