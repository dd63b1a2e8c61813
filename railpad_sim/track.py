"""Finite-element model of the rail on discrete pads (paper section 3.2-3.3).

The rail is an Euler-Bernoulli beam of Hermite elements (two nodes, vertical displacement and
rotation each; consistent mass, Eq. 6), ``q`` elements per pad bay of length ``d``, ``n`` bays, simply
supported at both ends (vertical displacement zero, rotation free), pads under every bay boundary,
rigid below the pads. The load acts over the middle pad by default, or at ``track.load_offset_m`` from it (on a node). Displacements are positive downwards,
in the direction of the load and of pad compression.

Global dof ``2 i`` is the displacement (m) of node ``i``, ``2 i + 1`` its rotation (rad). The two
end displacements are removed; the remaining *free* dofs keep their order, so every matrix is
banded with half-bandwidth 3.
"""
from __future__ import annotations

import dataclasses
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from . import banded
from .errors import ConfigError
from .pad import PadLaw
from .params import ParamGroup, param

BANDWIDTH = 3


@dataclasses.dataclass(frozen=True)
class Rail(ParamGroup):
    """Rail section properties; defaults are the 60E1 rail of the paper."""

    section = "rail"

    bending_stiffness_N_m2: float = param(6.4e6, "bending stiffness EI (N m^2)",
                                          low=0.0, low_open=True)
    mass_per_length_kg_per_m: float = param(60.21, "mass per unit length m (kg/m)",
                                            low=0.0, low_open=True)


@dataclasses.dataclass(frozen=True)
class Geometry(ParamGroup):
    """Pad spacing and mesh. ``bays`` must be even so that a pad sits at the middle."""

    section = "track"

    pad_spacing_m: float = param(0.6, "pad spacing d (m)", low=0.0, low_open=True)
    elements_per_bay: int = param(2, "beam elements per pad bay q (-)", low=1, high=64)
    bays: int = param(200, "number of pad bays n (-), even", low=2, high=100000)
    load_offset_m: float = param(0.0, "load position from the middle pad (m), a multiple of "
                                 "the element length d / q")

    def __post_init__(self):
        super().__post_init__()
        if self.bays % 2:
            raise ConfigError("track.bays", self.bays,
                              "an even number >= 2 (the load stands over the middle pad)")
        k = self.load_offset_m / self.element_length_m
        half = self.bays * self.elements_per_bay // 2
        if abs(k - round(k)) > 1e-9 * max(1.0, abs(k)) or abs(round(k)) >= half:
            raise ConfigError("track.load_offset_m", self.load_offset_m,
                              f"a multiple of the element length {self.element_length_m:g} m "
                              f"strictly between -{half * self.element_length_m:g} and "
                              f"{half * self.element_length_m:g} m (on a node, inside the span)")

    @property
    def load_offset_elements(self) -> int:
        return int(round(self.load_offset_m / self.element_length_m))

    @property
    def element_length_m(self) -> float:
        return self.pad_spacing_m / self.elements_per_bay


def element_stiffness(EI: float, L: float) -> np.ndarray:
    """Hermite beam element stiffness (Eq. 6), dofs (w1, theta1, w2, theta2), SI units."""
    return EI / L ** 3 * np.array([
        [12.0, 6 * L, -12.0, 6 * L],
        [6 * L, 4 * L * L, -6 * L, 2 * L * L],
        [-12.0, -6 * L, 12.0, -6 * L],
        [6 * L, 2 * L * L, -6 * L, 4 * L * L]])


def element_mass(m: float, L: float) -> np.ndarray:
    """Consistent mass of the Hermite beam element (Eq. 6), SI units."""
    return m * L / 420.0 * np.array([
        [156.0, 22 * L, 54.0, -13 * L],
        [22 * L, 4 * L * L, 13 * L, -3 * L * L],
        [54.0, 13 * L, 156.0, -22 * L],
        [-13 * L, -3 * L * L, -22 * L, 4 * L * L]])


def assemble(n_elements: int, Ke: np.ndarray, Me: np.ndarray):
    """Global (all dofs, unconstrained) sparse stiffness and mass of a uniform beam."""
    rows, cols, kv, mv = [], [], [], []
    local = np.arange(4)
    for e in range(n_elements):
        dofs = 2 * e + local
        rows.append(np.repeat(dofs, 4))
        cols.append(np.tile(dofs, 4))
        kv.append(Ke.ravel())
        mv.append(Me.ravel())
    n = 2 * (n_elements + 1)
    r, c = np.concatenate(rows), np.concatenate(cols)
    K = sp.csr_matrix((np.concatenate(kv), (r, c)), shape=(n, n))
    M = sp.csr_matrix((np.concatenate(mv), (r, c)), shape=(n, n))
    return K, M


@dataclasses.dataclass(frozen=True)
class TrackModel:
    """The discretised track: geometry, rail, pad law and the beam matrices on the free dofs."""

    rail: Rail = Rail()
    geometry: Geometry = Geometry()
    pad: PadLaw = PadLaw()

    @property
    def n_elements(self) -> int:
        return self.geometry.bays * self.geometry.elements_per_bay

    @property
    def n_nodes(self) -> int:
        return self.n_elements + 1

    @property
    def n_pads(self) -> int:
        return self.geometry.bays + 1

    @cached_property
    def node_x_m(self) -> np.ndarray:
        """Node positions along the rail (m), 0 at the left end."""
        return np.arange(self.n_nodes) * self.geometry.element_length_m

    @cached_property
    def pad_x_m(self) -> np.ndarray:
        """Pad positions along the rail (m), 0 at the left end."""
        return np.arange(self.n_pads) * self.geometry.pad_spacing_m

    @property
    def load_node(self) -> int:
        """Node under the load: the middle pad's, moved by ``track.load_offset_m``."""
        return self.n_elements // 2 + self.geometry.load_offset_elements

    @property
    def load_x_m(self) -> float:
        return float(self.node_x_m[self.load_node])

    @property
    def middle_pad(self) -> int:
        return self.geometry.bays // 2

    @cached_property
    def free_dofs(self) -> np.ndarray:
        """Global dof numbers kept after the simply supported end conditions."""
        n = 2 * self.n_nodes
        return np.setdiff1d(np.arange(n), [0, n - 2])

    @property
    def n_dofs(self) -> int:
        return self.free_dofs.size

    def free_index(self, global_dof: int) -> int:
        """Index among the free dofs of a global dof (-1 if constrained)."""
        i = np.searchsorted(self.free_dofs, global_dof)
        return int(i) if i < self.free_dofs.size and self.free_dofs[i] == global_dof else -1

    @cached_property
    def pad_dofs(self) -> np.ndarray:
        """Free-dof index of the displacement under each pad (-1 for the two end pads)."""
        q = self.geometry.elements_per_bay
        return np.array([self.free_index(2 * q * j) for j in range(self.n_pads)])

    @cached_property
    def supported_pads(self) -> np.ndarray:
        """Indices of the pads whose displacement is free (all but the two end pads)."""
        return np.flatnonzero(self.pad_dofs >= 0)

    @cached_property
    def node_displacement_dofs(self) -> np.ndarray:
        """Free-dof index of every node's displacement (-1 at the two supported ends)."""
        return np.array([self.free_index(2 * i) for i in range(self.n_nodes)])

    @cached_property
    def load_dof(self) -> int:
        """Free-dof index of the displacement under the load (by default the middle pad's)."""
        return self.free_index(2 * self.load_node)

    @cached_property
    def _beam(self):
        L = self.geometry.element_length_m
        Ke = element_stiffness(self.rail.bending_stiffness_N_m2, L)
        Me = element_mass(self.rail.mass_per_length_kg_per_m, L)
        K, M = assemble(self.n_elements, Ke, Me)
        f = self.free_dofs
        return (banded.from_sparse(K[f][:, f], BANDWIDTH),
                banded.from_sparse(M[f][:, f], BANDWIDTH))

    @property
    def beam_stiffness_band(self) -> np.ndarray:
        """Beam stiffness K_B on the free dofs, lower band storage (N/m, N, N m)."""
        return self._beam[0]

    @property
    def mass_band(self) -> np.ndarray:
        """Consistent mass M on the free dofs, lower band storage (kg, kg m, kg m^2)."""
        return self._beam[1]

    def pad_displacements_m(self, u: np.ndarray) -> np.ndarray:
        """Displacement (m) at every pad from a free-dof vector (0 at the supported ends)."""
        return _gather(u, self.pad_dofs)

    def node_displacements_m(self, u: np.ndarray) -> np.ndarray:
        """Displacement (m) at every node from a free-dof vector (0 at the supported ends)."""
        return _gather(u, self.node_displacement_dofs)


def _gather(u: np.ndarray, idx: np.ndarray) -> np.ndarray:
    out = np.zeros(idx.shape + np.shape(u)[1:])
    ok = idx >= 0
    out[ok] = u[idx[ok]]
    return out
