"""Finite-element model of the track (paper section 3.2-3.3), assembled from its components.

The rail (:mod:`railpad_sim.model.components`: Euler-Bernoulli Hermite elements, the paper's, or
Timoshenko elements; two nodes, vertical displacement and rotation each; consistent mass, Eq. 6),
``q`` elements per pad bay of length ``d``, ``n`` bays, pads under every bay boundary, standing
on the rigid slab (the paper's) or on sleepers on ballast; the ends simply supported (vertical
displacement zero, rotation free, the paper's) or absorbing. The load acts over the middle pad by
default, or at ``track.load_offset_m`` from it (on a node). Displacements are positive
downwards, in the direction of the load and of pad compression.

On the slab, global dof ``2 i`` is the displacement (m) of node ``i``, ``2 i + 1`` its rotation
(rad); a ballasted track puts the sleeper's displacement right after the dofs of the node over
its pad. The constrained dofs are removed; the remaining *free* dofs keep their order, so every
matrix is banded (half-bandwidth 3 on the slab, 4 ballasted).
"""
from __future__ import annotations

import dataclasses
from functools import cached_property
from typing import Any

import numpy as np
import scipy.sparse as sp

from railpad_sim.errors import ConfigError
from railpad_sim.model import banded
from railpad_sim.model.components import (
    Component,
    Rail,
    RailBeam,
    Railpads,
    Sleepers,
    Stamps,
    Support,
    displacement_shape,
    end_impedance,
    hinge_transform,
)
from railpad_sim.model.features import active_features, layout_of
from railpad_sim.model.pad import PadLaw, PadLaws
from railpad_sim.model.params import ParamGroup, param

BANDWIDTH = 3          # the slab track's half-bandwidth
ENDS = ("simply_supported", "absorbing")
#: most pad bays, and most beam elements (bays x elements per bay) of a model: bounds its
#: memory and the time a rebuild blocks a node (about 1 s at the limit)
MAX_BAYS = 10000
MAX_ELEMENTS = 20000


@dataclasses.dataclass(frozen=True)
class Geometry(ParamGroup):
    """Pad spacing and mesh. ``bays`` must be even so that a pad sits at the middle."""

    section = "track"

    pad_spacing_m: float = param(0.6, "pad spacing d (m)", low=0.01, high=5.0)
    elements_per_bay: int = param(2, "beam elements per pad bay q (-)", low=1, high=64)
    bays: int = param(200, "number of pad bays n (-), even", low=2, high=MAX_BAYS)
    load_offset_m: float = param(0.0, "load position from the middle pad (m), a multiple of "
                                 "the element length d / q", low=-MAX_BAYS * 5.0,
                                 high=MAX_BAYS * 5.0)
    ends: str = param("simply_supported", "track ends: simply_supported (the paper's: rail "
                      "displacement zero, end pads on rigid supports) or absorbing (the exact "
                      "dynamic stiffness of the semi-infinite track beyond each end)",
                      choices=ENDS)

    def __post_init__(self):
        super().__post_init__()
        if self.bays % 2:
            raise ConfigError("track.bays", self.bays,
                              "an even number >= 2 (the load stands over the middle pad)")
        if self.bays * self.elements_per_bay > MAX_ELEMENTS:
            raise ConfigError("track.bays", self.bays,
                              f"an even number with bays x elements_per_bay <= {MAX_ELEMENTS} "
                              f"(elements_per_bay = {self.elements_per_bay}): the model's size "
                              "and its rebuild time are bounded")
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
    """The discretised track: rail, geometry, pad law and support, assembled on the free dofs.

    Dof order: node by node, its displacement and rotation, then (ballasted track, nodes over a
    pad) the sleeper's displacement, so every matrix stays banded (half-bandwidth 3 on the slab,
    4 ballasted). Simply supported ends remove the two end rail displacements (and the end
    sleepers: the end pads stand on the rigid supports); absorbing ends remove nothing and add
    the semi-infinite track's dynamic stiffness at the end nodes (:meth:`end_band`).
    """

    rail: Rail = Rail()
    geometry: Geometry = Geometry()
    pad: PadLaw = PadLaw()
    support: Support = Support()
    #: what is not uniform (:mod:`railpad_sim.model.features`), applied in order; () the
    #: uniform track
    features: tuple = ()

    def __post_init__(self):
        object.__setattr__(self, "features", tuple(self.features))
        if self.features:
            _ = self.layout     # validates the features against this track (one-line errors)

    # -- properties by position, and the components they make ------------------------------
    @cached_property
    def layout(self):
        """Per-position properties (:class:`railpad_sim.model.features.TrackLayout`): every pad's
        law, every sleeper's support (mass, ballast) and every element's rail section, the
        configured ones changed by :attr:`features`."""
        return layout_of(self)

    @property
    def uniform(self) -> bool:
        """True if every pad, sleeper and rail element has the configured properties and no
        feature adds a component."""
        return self.layout.uniform_as(self) and not self._feature_components

    @cached_property
    def _feature_components(self) -> tuple:
        return tuple(c for f in self.features for c in f.components(self))

    @cached_property
    def components(self) -> tuple[Component, ...]:
        """What the assembly loops over: the rail, the sleepers (ballasted), the pads, then
        the components the features add."""
        lay = self.layout
        own: list[Component] = [RailBeam(lay.rails, self.geometry.element_length_m,
                                          hinges=lay.hinges)]
        if self.ballasted:
            own.append(Sleepers(lay.supports, lay.gaps))
        own.append(Railpads())
        return tuple(own) + self._feature_components

    @cached_property
    def active_features(self) -> tuple:
        """The features as the results report them
        (:class:`railpad_sim.model.features.FeatureSpan`: description, from, to)."""
        return active_features(self)

    @cached_property
    def feature_roughness(self) -> tuple:
        """Roughness profiles the features put under every wheel (a dipped joint's)."""
        return tuple(r for f in self.features for r in f.roughness(self))

    def element_shape_transforms(self) -> dict[int, np.ndarray]:
        """Per hinged rail element its :func:`~railpad_sim.model.components.hinge_transform`
        (4 x 4): the rail inside it is ``N(xi) T`` on the nodes' dofs ({} without hinges)."""
        L = self.geometry.element_length_m
        return {e: hinge_transform(self.layout.rails[e], L) for e in self.layout.hinges}

    @cached_property
    def static_forces(self) -> tuple:
        """Internal forces of the components (not the pads) that act at rest: the static
        solve and the linearisation include them (a hanging sleeper's contact)."""
        return tuple(f for c in self.components for f in getattr(c, "static_forces",
                                                                 lambda t: [])(self))

    @cached_property
    def pad_laws(self) -> PadLaw | PadLaws:
        """Every pad's law: the configured :class:`PadLaw` if all pads have it (so the uniform
        track computes exactly as before), else a :class:`PadLaws` of one law per pad."""
        laws = self.layout.pads
        if all(p == self.pad for p in laws):
            return self.pad
        return PadLaws(laws)

    @cached_property
    def supported_pad_laws(self) -> PadLaw | PadLaws:
        """:attr:`pad_laws` of the :attr:`supported_pads`, in their order."""
        laws = self.pad_laws
        return laws if isinstance(laws, PadLaw) else laws.subset(self.supported_pads)

    @cached_property
    def pad_clip_preload_N(self) -> np.ndarray:
        """Every pad's clip preload (N), ``(n_pads,)``."""
        return np.broadcast_to(np.asarray(self.pad_laws.clip_preload_N, dtype=float),
                               (self.n_pads,)).copy()

    @property
    def n_elements(self) -> int:
        return self.geometry.bays * self.geometry.elements_per_bay

    @property
    def n_nodes(self) -> int:
        return self.n_elements + 1

    @property
    def n_pads(self) -> int:
        return self.geometry.bays + 1

    @property
    def absorbing(self) -> bool:
        return self.geometry.ends == "absorbing"

    @property
    def ballasted(self) -> bool:
        return self.support.ballasted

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
    def _layout(self):
        """Global dof numbers: (w per node, theta per node, sleeper per pad or -1, count)."""
        q = self.geometry.elements_per_bay
        per = np.full(self.n_nodes, 2)
        if self.ballasted:
            per[::q] = 3
        start = np.concatenate([[0], np.cumsum(per)[:-1]])
        sleeper = start[::q] + 2 if self.ballasted else np.full(self.n_pads, -1)
        return start, start + 1, sleeper, int(per.sum())

    @cached_property
    def free_dofs(self) -> np.ndarray:
        """Global dof numbers kept after the end conditions."""
        w, _, sl, n = self._layout
        if self.absorbing:
            return np.arange(n)
        fixed = [w[0], w[-1]] + ([sl[0], sl[-1]] if self.ballasted else [])
        return np.setdiff1d(np.arange(n), fixed)

    @property
    def n_dofs(self) -> int:
        return self.free_dofs.size

    @property
    def bandwidth(self) -> int:
        """Half-bandwidth of every matrix: 3 on the slab, 4 ballasted."""
        return BANDWIDTH + (1 if self.ballasted else 0)

    def free_index(self, global_dof: int) -> int:
        """Index among the free dofs of a global dof (-1 if constrained)."""
        i = np.searchsorted(self.free_dofs, global_dof)
        return int(i) if i < self.free_dofs.size and self.free_dofs[i] == global_dof else -1

    def _free(self, global_dofs) -> np.ndarray:
        return np.array([self.free_index(int(g)) if g >= 0 else -1 for g in global_dofs],
                        dtype=np.int64)

    @cached_property
    def pad_dofs(self) -> np.ndarray:
        """Free-dof index of the rail displacement over each pad (-1 where constrained)."""
        q = self.geometry.elements_per_bay
        return self._free(self._layout[0][::q])

    @cached_property
    def sleeper_dofs(self) -> np.ndarray:
        """Free-dof index of the sleeper under each pad (-1: slab, or a constrained end)."""
        return self._free(self._layout[2])

    @cached_property
    def supported_pads(self) -> np.ndarray:
        """Indices of the pads whose rail displacement is free (all but the two end pads on
        simply supported ends)."""
        return np.flatnonzero(self.pad_dofs >= 0)

    @cached_property
    def pad_pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """(top, bottom) free dofs of the supported pads: rail over it, sleeper under it (-1,
        the ground, on the slab). A pad's compression is ``u[top] - u[bottom]``."""
        pads = self.supported_pads
        return self.pad_dofs[pads], self.sleeper_dofs[pads]

    @cached_property
    def node_displacement_dofs(self) -> np.ndarray:
        """Free-dof index of every node's displacement (-1 at simply supported ends)."""
        return self._free(self._layout[0])

    @cached_property
    def load_dof(self) -> int:
        """Free-dof index of the displacement under the load (by default the middle pad's)."""
        return int(self.node_displacement_dofs[self.load_node])

    @property
    def dof_map(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Global dofs (before the end conditions): (w per node, theta per node, sleeper per
        pad or -1 on the slab)."""
        w, th, sl, _ = self._layout
        return w, th, sl

    @cached_property
    def _matrices(self):
        n = self._layout[3]
        sums: dict[str, Any] = {"K": None, "M": None, "C": None}
        for comp in self.components:
            st = Stamps()
            comp.stamp(self, st)
            for name in sums:
                part = st.matrix(name, n)
                if part is not None:
                    prev = sums[name]
                    sums[name] = part if prev is None else prev + part
        f = self.free_dofs
        bw = self.bandwidth
        K, M, C = (sp.csr_matrix((n, n)) if v is None else v for v in sums.values())
        C = C[f][:, f].tocoo()
        off = np.abs(C.row - C.col)[C.data != 0]
        bwc = int(off.max()) if off.size else 0
        if bwc > bw:
            raise ValueError(f"a component's damping spans {bwc} dofs, more than the track's "
                             f"half-bandwidth {bw}")
        return (banded.from_sparse(K[f][:, f], bw), banded.from_sparse(M[f][:, f], bw),
                banded.from_sparse(C, bwc))

    @property
    def beam_stiffness_band(self) -> np.ndarray:
        """Linear stiffness without the pads on the free dofs, lower band storage (N/m, N, N m):
        the rail beam K_B, plus the ballast springs on a ballasted track."""
        return self._matrices[0]

    @property
    def mass_band(self) -> np.ndarray:
        """Consistent mass M on the free dofs (rail; sleepers if ballasted), lower band storage
        (kg, kg m, kg m^2)."""
        return self._matrices[1]

    @property
    def structure_damping_band(self) -> np.ndarray:
        """Linear damping without the pads (the ballast dashpots; zero on the slab), lower band
        storage (N s/m): one row (diagonal) unless a component adds coupled dashpots."""
        return self._matrices[2]

    # -- absorbing ends ---------------------------------------------------------------------
    def end_pad_stiffness(self, omega: float) -> complex:
        """Stiffness (N/m) of the pads of the semi-infinite continuation beyond the ends: at
        the clip preload, the static tangent a1 at omega = 0, else ``gamma a1 + i w c0``."""
        pad = self.pad
        if omega == 0.0:
            return pad.a1_kN_per_mm * 1e6
        return pad.dynamic_factor_gamma * pad.a1_kN_per_mm * 1e6 \
            + 1j * omega * pad.damping_N_s_per_m(pad.clip_preload_N)

    @cached_property
    def _end_cache(self) -> dict:
        return {}

    def end_impedances(self, omega: float) -> tuple[np.ndarray, np.ndarray]:
        """Dynamic stiffness (2 x 2, complex, on (w, theta)) of the semi-infinite track beyond
        the left and the right end node at ``omega`` (rad/s); see
        :func:`railpad_sim.model.components.end_impedance`."""
        key = float(omega)
        if key not in self._end_cache:
            g = self.geometry
            DR = end_impedance(self.rail, self.support, g.elements_per_bay, g.pad_spacing_m,
                               key, self.end_pad_stiffness(key))
            S = np.diag([1.0, -1.0])
            self._end_cache[key] = (S @ DR @ S, DR)
        return self._end_cache[key]

    def end_band(self, omega: float) -> np.ndarray | None:
        """The ends' dynamic stiffness at ``omega`` as a complex lower band (bandwidth + 1, n),
        None on simply supported ends."""
        if not self.absorbing:
            return None
        return self.end_band_of(self.end_impedances(omega))

    def end_band_of(self, matrices) -> np.ndarray:
        """Lower band (bandwidth + 1, n) holding the (left, right) 2 x 2 end matrices on the
        end nodes' (w, theta)."""
        dtype = np.result_type(*matrices)
        out = np.zeros((self.bandwidth + 1, self.n_dofs), dtype=dtype)
        w, th, _, _ = self._layout
        for D, node in zip(matrices, (0, self.n_nodes - 1)):
            i, j = self.free_index(int(w[node])), self.free_index(int(th[node]))
            out[0, i] += D[0, 0]
            out[0, j] += D[1, 1]
            out[abs(j - i), min(i, j)] += D[0, 1]
        return out

    @property
    def static_stiffness_band(self) -> np.ndarray:
        """:attr:`beam_stiffness_band` plus, with absorbing ends, their static stiffness (the
        continuation's pads at their static tangent a1)."""
        ends = self.end_band(0.0)
        return self.beam_stiffness_band if ends is None else self.beam_stiffness_band + ends.real

    # -- outputs ----------------------------------------------------------------------------
    def pad_displacements_m(self, u: np.ndarray) -> np.ndarray:
        """Rail displacement (m) over every pad from a free-dof vector (0 where constrained)."""
        return _gather(u, self.pad_dofs)

    def sleeper_displacements_m(self, u: np.ndarray) -> np.ndarray:
        """Sleeper displacement (m) under every pad (0 on the slab and where constrained)."""
        return _gather(u, self.sleeper_dofs)

    def pad_compressions_m(self, u: np.ndarray) -> np.ndarray:
        """Compression (m) of every pad: rail minus sleeper (the ground on the slab)."""
        return self.pad_displacements_m(u) - self.sleeper_displacements_m(u)

    def node_displacements_m(self, u: np.ndarray) -> np.ndarray:
        """Displacement (m) at every node from a free-dof vector (0 at the supported ends)."""
        return _gather(u, self.node_displacement_dofs)

    def displacement_operator(self, x_m) -> np.ndarray:
        """Rows (len(x), n_dofs) giving the rail displacement at positions ``x_m`` (m from the
        left end, inside the rail) from a free-dof vector, by the elements' own shape
        functions."""
        x = np.atleast_1d(np.asarray(x_m, dtype=float))
        length = self.node_x_m[-1]
        bad = (x < -1e-12) | (x > length + 1e-12) | ~np.isfinite(x)
        if bad.any():
            raise ValueError(f"x_m = {x[bad][0]!r} is not allowed: a position on the rail, 0 to "
                             f"{length:g} m from its left end")
        L = self.geometry.element_length_m
        e = np.clip(np.floor(x / L + 1e-9).astype(int), 0, self.n_elements - 1)
        xi = np.clip(x / L - e, 0.0, 1.0)
        N = displacement_shape(self.rail, L, xi)
        for ei, T in self.element_shape_transforms().items():
            N[e == ei] = N[e == ei] @ T
        w, th, _, _ = self._layout
        out = np.zeros((x.size, self.n_dofs))
        for row, (ei, Ni) in enumerate(zip(e, N)):
            for g, c in zip((w[ei], th[ei], w[ei + 1], th[ei + 1]), Ni):
                j = self.free_index(int(g))
                if j >= 0:
                    out[row, j] += c
        return out


def _gather(u: np.ndarray, idx: np.ndarray) -> np.ndarray:
    out = np.zeros(idx.shape + np.shape(u)[1:])
    ok = idx >= 0
    out[ok] = u[idx[ok]]
    return out
