"""The track's components, each with its matrices and force law: rail beam, pads, sleepers on
ballast, end absorbers. :class:`railpad_sim.model.track.TrackModel` assembles them.

- :class:`Rail` / :func:`rail_element`: the rail as Euler-Bernoulli (the paper's, Eq. 6) or
  Timoshenko beam elements, two nodes with (w, theta) each.
- :class:`Support`: what the pads stand on: the rigid slab (the paper's, the default) or a
  sleeper mass on a ballast spring and dashpot under every pad (``support.type: ballasted``).
- the pads themselves are :class:`railpad_sim.model.pad.PadLaw` (static law, damping) acting on the
  pair ``u[rail] - u[sleeper]`` (the ground for the slab).
- :func:`end_impedance`: the exact dynamic stiffness of the semi-infinite periodic track beyond
  an end (``track.ends: absorbing``), from the Floquet waves of one bay.

Units SI (m, rad, N, N m, kg, N/m, N s/m); displacements positive downwards.
"""
from __future__ import annotations

import dataclasses
from typing import Any, Protocol

import numpy as np
import scipy.sparse as sp

from railpad_sim.model.pad_dynamics import NonlinearPads
from railpad_sim.model.params import ParamGroup, param

THEORIES = ("euler_bernoulli", "timoshenko")
SUPPORT_TYPES = ("slab", "ballasted")


@dataclasses.dataclass(frozen=True)
class Rail(ParamGroup):
    """Rail section properties; defaults are the 60E1 rail of the paper.

    Timoshenko values for 60E1 (EN 13674-1): section area A = 76.70 cm^2, second moment of area
    I = 3038.3 cm^4 about the horizontal axis, steel rho = 7850 kg/m^3 (rho A = 60.2 kg/m, the
    paper's m), G = E / (2 (1 + nu)) = 81 GPa (E = 210 GPa, nu = 0.3), shear coefficient 0.4 for
    vertical bending (Thompson, Railway Noise and Vibration, 2009), rotary inertia per length
    rho I = 0.2385 kg m. They only act with ``theory: timoshenko``.
    """

    section = "rail"

    bending_stiffness_N_m2: float = param(6.4e6, "bending stiffness EI (N m^2)",
                                          low=1e3, high=1e9)
    mass_per_length_kg_per_m: float = param(60.21, "mass per unit length m (kg/m)",
                                            low=1.0, high=1e3)
    theory: str = param("euler_bernoulli", "beam theory: euler_bernoulli (the paper's) or "
                        "timoshenko (shear deformation and rotary inertia)", choices=THEORIES)
    shear_modulus_Pa: float = param(8.1e10, "shear modulus G (Pa), Timoshenko only",
                                    low=1e6, high=1e20)
    shear_coefficient: float = param(0.4, "shear coefficient kappa (-), Timoshenko only",
                                     low=0.0, low_open=True, high=1.0)
    section_area_m2: float = param(7.670e-3, "cross-section area A (m^2), Timoshenko only",
                                   low=1e-5, high=1.0)
    rotary_inertia_kg_m: float = param(0.2385, "rotary inertia per length rho I (kg m), "
                                       "Timoshenko only", low=0.0, high=1e3)

    @property
    def timoshenko(self) -> bool:
        return self.theory == "timoshenko"

    @property
    def shear_stiffness_N(self) -> float:
        """kappa G A (N); infinite for Euler-Bernoulli."""
        if not self.timoshenko:
            return np.inf
        return self.shear_coefficient * self.shear_modulus_Pa * self.section_area_m2

    @property
    def rotary_inertia(self) -> float:
        """rho I (kg m) in force: 0 for Euler-Bernoulli."""
        return self.rotary_inertia_kg_m if self.timoshenko else 0.0


@dataclasses.dataclass(frozen=True)
class Support(ParamGroup):
    """What the pads stand on. ``slab``: rigid (the paper's). ``ballasted``: under every pad a
    sleeper (a rigid mass, vertical motion only; per rail, i.e. half a sleeper) on a
    Kelvin-Voigt ballast (spring and dashpot to the rigid ground). Defaults: a typical
    concrete mono-block sleeper on ballast, per rail seat."""

    section = "support"

    type: str = param("slab", "slab (rigid, the paper's) or ballasted (sleeper mass on ballast "
                      "under each pad)", choices=SUPPORT_TYPES)
    sleeper_mass_kg: float = param(140.0, "sleeper mass per pad, half a sleeper (kg)",
                                   low=1.0, high=1e4)
    ballast_stiffness_N_per_m: float = param(100e6, "ballast stiffness per sleeper end (N/m)",
                                             low=1e3, high=1e11)
    ballast_damping_N_s_per_m: float = param(80e3, "ballast damping per sleeper end (N s/m)",
                                             low=0.0, high=1e8)

    @property
    def ballasted(self) -> bool:
        return self.type == "ballasted"


def shear_parameter(rail: Rail, L: float) -> float:
    """phi = 12 EI / (kappa G A L^2) (-): 0 for Euler-Bernoulli."""
    if not rail.timoshenko:
        return 0.0
    return 12.0 * rail.bending_stiffness_N_m2 / (rail.shear_stiffness_N * L * L)


#: Timoshenko elements' mass: this share of the lumped mass, the rest consistent (see
#: :func:`rail_element`)
LUMPED_MASS_SHARE = 0.5


def rail_element(rail: Rail, L: float) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness and mass (4 x 4, dofs w1, theta1, w2, theta2) of a rail element.

    Euler-Bernoulli: the Hermite element of the paper (Eq. 6), consistent mass. Timoshenko: the
    interdependent interpolation element (Friedman & Kosmatka 1993; Reddy 1997), whose shape
    functions solve the static Timoshenko equations exactly, so it has no shear locking for any
    L and gives the exact static nodal values; theta is the cross-section rotation.

    The Timoshenko mass (translational m and rotary rho I) is the mean of the element's
    consistent mass and the lumped one (half of each to every node). Why: a rail element is
    shorter than the shear length sqrt(EI / kappa G A) = 0.16 m (60E1) from q = 4 on, so
    phi = 12 EI / (kappa G A L^2) >> 1 and the element is shear-dominated: its displacement
    field is nearly linear and, with the consistent mass, the wave frequency of the discrete
    chain is (k L)^2 / 41 too high (the dispersion error of linear elements; 0.5 % at 2 kHz
    needs q = 22); the lumped mass errs by the same amount the other way, and their mean cancels
    the (k L)^2 term (the higher-order mass of Goudreau & Taylor 1973 for linear elements). The
    chain's dispersion then converges as (k L)^4: 60E1 at 2 kHz, q = 2, 4, 8, 16: -4.5 %,
    -0.20 %, -1.1e-4, -7e-6 (consistent: +13 %, +3.5 %, +0.87 %, +0.22 %); the cancellation
    holds for any phi (measured optimal share 0.50 +- 0.003 from phi = 0.001 to 50). Statics
    are unchanged (stiffness only).
    """
    EI, m = rail.bending_stiffness_N_m2, rail.mass_per_length_kg_per_m
    phi = shear_parameter(rail, L)
    K = EI / ((1 + phi) * L ** 3) * np.array([
        [12.0, 6 * L, -12.0, 6 * L],
        [6 * L, (4 + phi) * L * L, -6 * L, (2 - phi) * L * L],
        [-12.0, -6 * L, 12.0, -6 * L],
        [6 * L, (2 - phi) * L * L, -6 * L, (4 + phi) * L * L]])
    p2 = phi * phi
    a = 70 * p2 + 147 * phi + 78
    b = (35 * p2 + 77 * phi + 44) * L / 4
    c = 35 * p2 + 63 * phi + 27
    d = (35 * p2 + 63 * phi + 26) * L / 4
    e = (7 * p2 + 14 * phi + 8) * L * L / 4
    g = (7 * p2 + 14 * phi + 6) * L * L / 4
    Mt = m * L / (210 * (1 + phi) ** 2) * np.array([
        [a, b, c, -d],
        [b, e, d, -g],
        [c, d, a, -b],
        [-d, -g, -b, e]])
    if phi == 0.0:
        # the paper's Eq. 6 verbatim (identical up to rounding; kept bit-for-bit)
        Mt = m * L / 420.0 * np.array([
            [156.0, 22 * L, 54.0, -13 * L],
            [22 * L, 4 * L * L, 13 * L, -3 * L * L],
            [54.0, 13 * L, 156.0, -22 * L],
            [-13 * L, -3 * L * L, -22 * L, 4 * L * L]])
        K = EI / L ** 3 * np.array([
            [12.0, 6 * L, -12.0, 6 * L],
            [6 * L, 4 * L * L, -6 * L, 2 * L * L],
            [-12.0, -6 * L, 12.0, -6 * L],
            [6 * L, 2 * L * L, -6 * L, 4 * L * L]])
    rI = rail.rotary_inertia
    if rI:
        s = (15 * phi - 3) * L
        r1 = (10 * p2 + 5 * phi + 4) * L * L
        r2 = (5 * p2 - 5 * phi - 1) * L * L
        Mr = rI / (30 * (1 + phi) ** 2 * L) * np.array([
            [36.0, -s, -36.0, -s],
            [-s, r1, s, r2],
            [-36.0, s, 36.0, s],
            [-s, r2, s, r1]])
        Mt = Mt + Mr
    if rail.timoshenko:
        # the higher-order mass: the mean of the consistent and the lumped mass
        lumped = np.diag([m * L / 2, rI * L / 2, m * L / 2, rI * L / 2])
        Mt = (1.0 - LUMPED_MASS_SHARE) * Mt + LUMPED_MASS_SHARE * lumped
    return K, Mt


def hinge_transform(rail: Rail, L: float) -> np.ndarray:
    """T (4 x 4): an element's own end values ``(w1, theta1, w2, theta2_own)`` from its nodes'
    ``(w1, theta1, w2, theta2)`` when its right end is a hinge (the moment there released):
    ``theta2_own`` is the rotation that makes the end moment zero, ``-(K[3, :3] . (w1, theta1,
    w2)) / K[3, 3]`` (static condensation, exact for the static beam), and the node's own
    rotation is the next element's only."""
    K, _ = rail_element(rail, L)
    T = np.eye(4)
    T[3] = 0.0
    T[3, :3] = -K[3, :3] / K[3, 3]
    return T


def hinged_element(rail: Rail, L: float) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness and mass (4 x 4 on the nodes' w1, theta1, w2, theta2) of an element whose right
    end is a hinge: ``T^T K T``, ``T^T M T`` (:func:`hinge_transform`; row and column of theta2
    zero). The mass is the consistent mass of the condensed shape functions ``N T``."""
    K, M = rail_element(rail, L)
    T = hinge_transform(rail, L)
    return T.T @ K @ T, T.T @ M @ T


def displacement_shape(rail: Rail, L: float, xi) -> np.ndarray:
    """Shape functions (…, 4) of the rail displacement inside an element at ``xi = x / L``
    in [0, 1]: ``w(x) = N(xi) . (w1, theta1, w2, theta2)``; the element's own (Hermite for
    Euler-Bernoulli, interdependent interpolation for Timoshenko)."""
    xi = np.asarray(xi, dtype=float)
    phi = shear_parameter(rail, L)
    mu = 1.0 / (1.0 + phi)
    x2, x3 = xi * xi, xi ** 3
    return mu * np.stack([
        1 - 3 * x2 + 2 * x3 + phi * (1 - xi),
        L * (xi - 2 * x2 + x3 + phi * (xi - x2) / 2),
        3 * x2 - 2 * x3 + phi * xi,
        L * (-x2 + x3 + phi * (-xi + x2) / 2)], axis=-1)


def bay_cell(rail: Rail, support: Support, q: int, d: float, omega: float,
             pad_stiffness: complex) -> np.ndarray:
    """Dynamic stiffness (4 x 4, complex) of one bay as seen at its two end nodes (w, theta
    each): ``q`` rail elements, the pad (complex stiffness ``pad_stiffness`` N/m, at
    ``omega``) and, if ballasted, its sleeper on ballast at the *right* node; the interior dofs
    condensed out."""
    L = d / q
    Ke, Me = rail_element(rail, L)
    De = Ke - omega * omega * Me
    n = 2 * (q + 1) + (1 if support.ballasted else 0)
    A = np.zeros((n, n), dtype=complex)
    for e in range(q):
        s = slice(2 * e, 2 * e + 4)
        A[s, s] += De
    r = 2 * q     # right node's displacement
    if support.ballasted:
        z = n - 1     # the sleeper
        kb = support.ballast_stiffness_N_per_m + 1j * omega * support.ballast_damping_N_s_per_m \
            - omega * omega * support.sleeper_mass_kg
        A[r, r] += pad_stiffness
        A[z, z] += pad_stiffness + kb
        A[r, z] -= pad_stiffness
        A[z, r] -= pad_stiffness
    else:
        A[r, r] += pad_stiffness
    b = np.array([0, 1, 2 * q, 2 * q + 1])
    i = np.setdiff1d(np.arange(n), b)
    if i.size == 0:
        return A[np.ix_(b, b)]
    return A[np.ix_(b, b)] - A[np.ix_(b, i)] @ np.linalg.solve(A[np.ix_(i, i)], A[np.ix_(i, b)])


def floquet_waves(cell: np.ndarray):
    """Floquet multipliers and wave states of a periodic chain of ``cell`` (4 x 4 dynamic
    stiffness). The state at a bay's left node is ``(u, f)``: displacement (w, theta) and the
    force (N, N m) the left neighbour applies to the bay; the transfer matrix maps it to the next
    node. Returns (lambda (4,), states (4, 4) as columns), lambda = u_next / u."""
    DLL, DLR, DRL, DRR = cell[:2, :2], cell[:2, 2:], cell[2:, :2], cell[2:, 2:]
    inv = np.linalg.inv(DLR)
    T = np.zeros((4, 4), dtype=complex)
    T[:2, :2] = -inv @ DLL
    T[:2, 2:] = inv
    T[2:, :2] = -(DRL + DRR @ T[:2, :2])
    T[2:, 2:] = -DRR @ inv
    return np.linalg.eig(T)


def end_impedance(rail: Rail, support: Support, q: int, d: float, omega: float,
                  pad_stiffness: complex) -> np.ndarray:
    """Dynamic stiffness (2 x 2, complex, on (w, theta)) of the semi-infinite periodic track to
    the right of a node, the node's own pad excluded: the force needed at the node to give it
    ``(w, theta)``. Built from the two Floquet waves that decay away from the node
    (``|lambda| < 1``); with it as the boundary, a truncated periodic track answers as an
    infinite one (no reflection). The left end's is the mirror image ``S D S``, ``S = diag(1, -1)``.
    Needs some damping or a foundation (no wave with ``|lambda| = 1``).
    """
    lam, V = floquet_waves(bay_cell(rail, support, q, d, omega, pad_stiffness))
    order = np.argsort(np.abs(lam))
    out = V[:, order[:2]]
    return out[2:] @ np.linalg.inv(out[:2])


def reflection_coefficient(rail: Rail, support: Support, q: int, d: float, omega: float,
                           pad_stiffness: complex, termination: np.ndarray | None) -> complex:
    """Reflection coefficient of the least attenuated Floquet wave at a right end terminated by
    the dynamic stiffness ``termination`` (2 x 2 on (w, theta), N/m...; None: simply supported,
    w = 0, theta free): the ratio of the reflected to the incident wave's displacement amplitude
    at the end node. 0 for the exact :func:`end_impedance`."""
    lam, V = floquet_waves(bay_cell(rail, support, q, d, omega, pad_stiffness))
    order = np.argsort(np.abs(lam))
    inc = V[:, order[:2]]      # decaying to the right = travelling towards the right end
    ref = V[:, order[2:]]      # decaying to the left = travelling back from it
    # the wave of each pair closest to |lambda| = 1 is the propagating (least attenuated) one
    k_inc = int(np.argmin(np.abs(np.abs(lam[order[:2]]) - 1)))
    k_ref = int(np.argmin(np.abs(np.abs(lam[order[2:]]) - 1)))
    # boundary: the force the continuation (here the termination) takes, f = -Z u seen from the
    # track; the chain state's f is what the left part applies on the right part: f = Z u
    if termination is None:
        rows_u = np.array([[1.0, 0.0]])           # w = 0
        rows_f = np.array([[0.0, 1.0]])           # moment = 0
        Bu = np.vstack([rows_u, np.zeros((1, 2))])
        Bf = np.vstack([np.zeros((1, 2)), rows_f])
    else:
        Bu, Bf = -np.asarray(termination), np.eye(2)
    def resid(states):
        return Bu @ states[:2] + Bf @ states[2:]
    a_ref = -np.linalg.solve(resid(ref), resid(inc[:, [k_inc]]))
    # displacement amplitudes at the end node of the incident and the reflected propagating wave
    w_inc = inc[0, k_inc]
    w_ref = ref[0, k_ref] * a_ref[k_ref, 0]
    return complex(w_ref / w_inc)


# -- components as data: what an assembly loops over ----------------------------------------------
@dataclasses.dataclass
class Stamps:
    """Band contributions of one component in *global* dofs (all dofs, before the end
    conditions): ``(rows, cols, values)`` triplets per matrix, duplicates summed."""

    K: list = dataclasses.field(default_factory=list)
    M: list = dataclasses.field(default_factory=list)
    C: list = dataclasses.field(default_factory=list)

    def add(self, matrix: str, rows, cols, values) -> None:
        """Add ``values`` at ``(rows, cols)`` of ``matrix`` ("K", "M" or "C"), all 1-D."""
        getattr(self, matrix).append((np.asarray(rows, dtype=np.int64).ravel(),
                                      np.asarray(cols, dtype=np.int64).ravel(),
                                      np.asarray(values, dtype=float).ravel()))

    def add_diagonal(self, matrix: str, dofs, values) -> None:
        self.add(matrix, dofs, dofs, np.broadcast_to(values, np.shape(dofs)))

    def matrix(self, name: str, n: int):
        """The contributions to ``name`` as an (n, n) CSR matrix, None if there are none."""
        parts = getattr(self, name)
        if not parts:
            return None
        r, c, v = (np.concatenate([p[i] for p in parts]) for i in range(3))
        return sp.csr_matrix((v, (r, c)), shape=(n, n))


class Component(Protocol):
    """A part of the track: rail elements, sleepers, pads, a gap under a sleeper.

    ``track`` is the :class:`railpad_sim.model.track.TrackModel` being assembled (its dof map:
    ``track.dof_map`` gives per node the global (w, theta) dofs and per pad the sleeper's or
    -1; ``track.free_index`` the free-dof number of a global dof). :meth:`stamp` adds the
    component's linear mass, damping and stiffness (kg, N s/m, N/m, SI on the dofs' units) in
    global dofs; :meth:`internal_forces` returns its nonlinear forces
    (:class:`railpad_sim.solve.system.InternalForce`, on *free* dofs) for a new time-domain system.
    """

    @property
    def name(self) -> str:
        ...

    def stamp(self, track: Any, out: Stamps) -> None:
        ...

    def internal_forces(self, track: Any, relaxation_time_s: float) -> list:
        ...

    # optional: ``static_forces(track)``, the internal forces the static solve and the
    # linearisation take at rest (each with ``force_at_rest``, ``tangent_at_rest`` and
    # ``damping_at_rest``), e.g. a contact; the pads are the static solve's own


@dataclasses.dataclass(frozen=True, eq=False)
class RailBeam:
    """The rail: element ``e`` (between nodes ``e`` and ``e + 1``) with section ``rails[e]``
    (:func:`rail_element`; each distinct section's matrices made once); the elements in
    ``hinges`` end in a hinge at their right node (:func:`hinged_element`)."""

    rails: tuple[Rail, ...]
    element_length_m: float
    name: str = "rail"
    hinges: tuple[int, ...] = ()

    def stamp(self, track, out: Stamps) -> None:
        w, th, _ = track.dof_map
        cache: dict[Rail, tuple[np.ndarray, np.ndarray]] = {}
        hinged = frozenset(self.hinges)
        last = None
        for e, rail in enumerate(self.rails):
            if e in hinged:
                Ke, Me = hinged_element(rail, self.element_length_m)
                last = None
            elif rail is not last:      # runs of one section object: no hashing per element
                if rail not in cache:
                    cache[rail] = rail_element(rail, self.element_length_m)
                Ke, Me = cache[rail]
                last = rail
            dofs = np.array([w[e], th[e], w[e + 1], th[e + 1]])
            r, c = np.repeat(dofs, 4), np.tile(dofs, 4)
            out.add("K", r, c, Ke)
            out.add("M", r, c, Me)

    def internal_forces(self, track, relaxation_time_s: float) -> list:
        return []


@dataclasses.dataclass(frozen=True, eq=False)
class Sleepers:
    """Sleepers on ballast (ballasted track): under pad ``i`` a mass ``supports[i]
    .sleeper_mass_kg`` on a ballast spring and dashpot to the ground (diagonal terms); where
    ``gaps[i]`` is not None the sleeper hangs and its ballast is a contact of its own
    (:mod:`railpad_sim.model.hanging`), not a band term."""

    supports: tuple[Support, ...]
    gaps: tuple[float | None, ...] = ()
    name: str = "sleepers"

    def stamp(self, track, out: Stamps) -> None:
        sl = track.dof_map[2]
        s = self.supports
        bonded = np.array([g is None for g in self.gaps]) if self.gaps else \
            np.ones(len(s), dtype=bool)
        out.add_diagonal("K", sl[bonded], [x.ballast_stiffness_N_per_m
                                           for x, b in zip(s, bonded) if b])
        out.add_diagonal("M", sl, [x.sleeper_mass_kg for x in s])
        out.add_diagonal("C", sl[bonded], [x.ballast_damping_N_s_per_m
                                           for x, b in zip(s, bonded) if b])

    def internal_forces(self, track, relaxation_time_s: float) -> list:
        return []


@dataclasses.dataclass(frozen=True, eq=False)
class Railpads:
    """The pads between the rail and the sleeper (the ground on the slab): no linear band
    terms (the static solve and the linearisation take their law about the static state); in
    the time domain :class:`railpad_sim.model.pad_dynamics.NonlinearPads` on the supported pads with
    their own laws (``track.supported_pad_laws``)."""

    name: str = "pads"

    def stamp(self, track, out: Stamps) -> None:
        return None

    def internal_forces(self, track, relaxation_time_s: float) -> list:
        top, bottom = track.pad_pairs
        return [NonlinearPads(track.supported_pad_laws, top, relaxation_time_s,
                              bottom_dofs=bottom)]
