"""The dynamic system every time stepper and frequency solver here works on.

``M a + C v + K u + F(u, v) + N(t)^T G = f(t)``: mass, damping and stiffness are symmetric band
matrices in LAPACK lower storage (:mod:`railpad_sim.model.banded`) of any half-bandwidth; ``F`` is
an optional nonlinear internal force (:class:`InternalForce`) acting on pairs of dofs, e.g. railpads
between the rail and the ground; ``G`` the optional forces of *attached bodies*
(:class:`AttachedBodies`): bodies with dofs of their own outside the band (wheels), each coupled
to the band dofs through a time-dependent row ``N_j(t)`` (the shape functions of the element
under a moving contact point). Without ``F`` and ``G`` the system is linear.

Units: SI on the free dofs (m, rad; N, N m; kg, N s/m, N/m).
"""
from __future__ import annotations

import dataclasses
from typing import Protocol

import numpy as np


@dataclasses.dataclass(frozen=True)
class SubStep:
    """How one implicit sub-step ties a quantity's new rate to its new value.

    Every sub-step of the Bathe scheme is ``x'_new = alpha x_new + beta`` with
    ``beta = w0 x_0 + wd0 x'_0 + w1 x_1``: ``x_0, x'_0`` the value and rate at the step's start,
    ``x_1`` the value at the end of the first sub-step (trapezoidal rule: ``alpha = 2 / h``,
    ``beta = -alpha x_0 - x'_0``; three-point Euler backward: ``alpha = c3``,
    ``beta = c1 x_0 + c2 x_1``). The integrator applies it to the displacement, the velocity and
    any internal state (a pad's relaxed compression), so all of them follow one rule.
    """

    index: int       # 0: first sub-step (to t + gamma dt), 1: second (to t + dt)
    alpha: float     # 1/s
    w0: float        # 1/s
    wd0: float       # -
    w1: float        # 1/s

    def beta(self, x0, xd0, x1):
        out = self.w0 * x0
        if self.wd0:
            out = out + self.wd0 * xd0
        if self.w1:
            out = out + self.w1 * x1
        return out


class InternalForce(Protocol):
    """A nonlinear force acting on ``k`` local coordinates ``x = u[top] - u[bottom]``.

    ``top`` and ``bottom`` are free-dof indices (``bottom = -1``: the ground). A positive local
    force pushes ``top`` up (against the positive, downward displacement) and ``bottom`` down.
    The force may carry internal state (e.g. a relaxed compression); the integrator calls, per
    sub-step, :meth:`evaluate` for trial values and :meth:`commit` once the trial is accepted.
    """

    top: np.ndarray
    bottom: np.ndarray

    def start(self, x: np.ndarray, xd: np.ndarray) -> None:
        """Set the internal state at the initial time from the local coordinates and rates."""

    def evaluate(self, x: np.ndarray, xd: np.ndarray, rule: SubStep
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Force (N), ``dF/dx`` (N/m) and ``dF/dx'`` (N s/m) at the end of sub-step ``rule`` for
        trial ``x`` and ``x'`` (its internal state advanced by ``rule`` from the committed one).
        ``dF/dx`` includes the internal state's dependence on ``x``: the consistent tangent."""

    def commit(self, rule: SubStep) -> None:
        """Accept the last :meth:`evaluate` as the state at the end of sub-step ``rule``."""

    def current_force(self) -> np.ndarray:
        """Force (N) at the committed state (for the consistent acceleration)."""

    def force_at_rest(self, x: np.ndarray) -> np.ndarray:
        """Force (N) at local coordinates ``x`` and zero rate, the internal state relaxed."""

    def recorded(self) -> np.ndarray:
        """Its outputs at the committed state, ``(k,)``: what a stepper's ``advance_recording``
        records after every step with ``internal=True``."""


class AttachedBodies(Protocol):
    """Bodies outside the band (k of them), each touching the band dofs at one moving point.

    Body ``j`` sees the band through ``w_j = N_j(t) . u`` (m): :meth:`rows` gives, at time t, the
    dofs ``(k, r)`` (-1: none) and weights ``(k, r)`` of every row. It pushes back with the local
    force ``G_j`` (N; positive resists positive ``w_j``, like a pad; a wheel pressing the rail
    down has ``G_j = -F_contact``). Its own dofs live inside the object and are eliminated
    exactly: for a trial ``w`` of a sub-step, :meth:`evaluate` solves the body's equations of
    motion (advanced by the sub-step rule) and returns ``G`` and the condensed tangent
    ``dG/dw >= 0`` (N/m). :meth:`commit` accepts the last trial, as for :class:`InternalForce`.
    """

    def rows(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(dofs, weights), both ``(k, r)``, of the rows ``N_j`` at time t (s)."""

    def start(self, w: np.ndarray, wd: np.ndarray, t: float) -> None:
        """Set the bodies' state at the initial time from the band's ``w = N u`` and rate."""

    def evaluate(self, w: np.ndarray, t: float, rule: SubStep
                 ) -> tuple[np.ndarray, np.ndarray]:
        """``G`` (N) and ``dG/dw`` (N/m) at the end of sub-step ``rule`` (time t), trial ``w``."""

    def commit(self, rule: SubStep) -> None:
        """Accept the last :meth:`evaluate` as the state at the end of sub-step ``rule``."""

    def current_force(self) -> np.ndarray:
        """``G`` (N) at the committed state."""

    def recorded(self) -> np.ndarray:
        """The bodies' own outputs at the committed state, ``(q, k)``: what a stepper's
        ``advance_with_bodies`` records after every step."""

    #: largest index difference between two dofs of any row the bodies can have (band width)
    span: int


class InternalForces:
    """Several internal forces as one (:class:`InternalForce`): their local coordinates end
    to end (``top``, ``bottom`` concatenated), each part evaluated on its own slice. What a
    :class:`DynamicSystem` holds when given more than one (pads and a sleeper's gap contact)."""

    def __init__(self, parts):
        self.parts = tuple(parts)
        self.top = np.concatenate([p.top for p in self.parts]).astype(np.int64)
        self.bottom = np.concatenate([p.bottom for p in self.parts]).astype(np.int64)
        ends = np.cumsum([0] + [p.top.size for p in self.parts])
        self._slices = [slice(a, b) for a, b in zip(ends[:-1], ends[1:])]

    def _each(self, *arrays):
        return zip(self.parts, *([a[s] for s in self._slices] for a in arrays))

    def start(self, x, xd) -> None:
        for p, xi, xdi in self._each(x, xd):
            p.start(xi, xdi)

    def evaluate(self, x, xd, rule: SubStep):
        out = [p.evaluate(xi, xdi, rule) for p, xi, xdi in self._each(x, xd)]
        return tuple(np.concatenate([o[j] for o in out]) for j in range(3))

    def commit(self, rule: SubStep) -> None:
        for p in self.parts:
            p.commit(rule)

    def current_force(self) -> np.ndarray:
        return np.concatenate([p.current_force() for p in self.parts])

    def force_at_rest(self, x) -> np.ndarray:
        return np.concatenate([p.force_at_rest(xi) for p, xi in self._each(x)])

    def recorded(self) -> np.ndarray:
        return np.concatenate([p.recorded() for p in self.parts])


def combine(forces) -> InternalForce | None:
    """Any number of internal forces as one: None for none, the force itself for one, else
    :class:`InternalForces`."""
    parts = [f for f in forces if f is not None]
    if not parts:
        return None
    return parts[0] if len(parts) == 1 else InternalForces(parts)


@dataclasses.dataclass(frozen=True)
class DynamicSystem:
    """``M a + C v + K u + F(u, v) + N^T G = f``: lower band storages of equal length, any
    widths; ``internal`` (pads; any number of internal forces as one: :func:`combine`) and
    ``attached`` (wheels) optional."""

    mass_band: np.ndarray
    damping_band: np.ndarray
    stiffness_band: np.ndarray
    internal: InternalForce | None = None
    attached: AttachedBodies | None = None

    def __post_init__(self):
        n = {b.shape[1] for b in (self.mass_band, self.damping_band, self.stiffness_band)}
        if len(n) != 1:
            raise ValueError(f"band storages of different sizes {sorted(n)}: one system, one n")

    @property
    def internal_forces(self) -> tuple:
        """The internal forces, each on its own (``()`` for none)."""
        F = self.internal
        if F is None:
            return ()
        return F.parts if isinstance(F, InternalForces) else (F,)

    @classmethod
    def with_diagonal_damping(cls, mass_band, stiffness_band, c_diag, internal=None):
        """A system whose damping is the diagonal ``c_diag`` (N s/m)."""
        c = np.asarray(c_diag, dtype=float)[None, :]
        return cls(np.asarray(mass_band, dtype=float), c, np.asarray(stiffness_band, dtype=float),
                   internal)

    @property
    def n_dofs(self) -> int:
        return self.mass_band.shape[1]

    @property
    def bandwidth(self) -> int:
        """Half-bandwidth of the linear part, the widest of M, C and K (and of ``F``'s pairs)."""
        bw = max(b.shape[0] for b in (self.mass_band, self.damping_band, self.stiffness_band)) - 1
        if self.internal is not None:
            pairs = self.internal.bottom >= 0
            if pairs.any():
                bw = max(bw, int(np.max(np.abs(self.internal.top[pairs]
                                               - self.internal.bottom[pairs]))))
        if self.attached is not None:
            bw = max(bw, int(self.attached.span))
        return bw

    @property
    def linear(self) -> bool:
        return self.internal is None and self.attached is None

    @property
    def c_diag(self) -> np.ndarray | None:
        """The damping's diagonal if C is diagonal (no off-diagonal entries), else None."""
        C = self.damping_band
        if C.shape[0] > 1 and np.any(C[1:]):
            return None
        return C[0]

    def effective_band(self, m_coef: float, c_coef: float) -> np.ndarray:
        """``m_coef M + c_coef C + K`` in lower band storage of half-bandwidth :attr:`bandwidth`."""
        out = np.zeros((self.bandwidth + 1, self.n_dofs))
        for coef, band in ((m_coef, self.mass_band), (c_coef, self.damping_band),
                           (1.0, self.stiffness_band)):
            out[:band.shape[0]] += coef * band
        return out

    def without_internal(self) -> DynamicSystem:
        return dataclasses.replace(self, internal=None, attached=None)


def add_pair_tangent(ab: np.ndarray, top: np.ndarray, bottom: np.ndarray, k: np.ndarray) -> None:
    """Add ``B^T diag(k) B`` to the lower band storage ``ab`` in place,
    ``B u = u[top] - u[bottom]``."""
    np.add.at(ab[0], top, k)
    pair = bottom >= 0
    if pair.any():
        t, b, kk = top[pair], bottom[pair], k[pair]
        np.add.at(ab[0], b, kk)
        lo, hi = np.minimum(t, b), np.maximum(t, b)
        np.add.at(ab, (hi - lo, lo), -kk)


def local(u: np.ndarray, top: np.ndarray, bottom: np.ndarray) -> np.ndarray:
    """``u[top] - u[bottom]`` (the ground where ``bottom < 0``)."""
    x = u[top].copy()
    pair = bottom >= 0
    if pair.any():
        x[pair] -= u[bottom[pair]]
    return x


def scatter(n: int, top: np.ndarray, bottom: np.ndarray, f: np.ndarray) -> np.ndarray:
    """``B^T f``: a local force vector onto the n dofs."""
    out = np.zeros(n)
    np.add.at(out, top, f)
    pair = bottom >= 0
    if pair.any():
        np.add.at(out, bottom[pair], -f[pair])
    return out


# -- rows of attached bodies: ``w_j = sum_r weights[j, r] u[dofs[j, r]]`` (dofs -1: no term) ------
def row_values(u: np.ndarray, dofs: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """``N u``: one value per row."""
    return np.sum(np.where(dofs >= 0, weights * u[np.maximum(dofs, 0)], 0.0), axis=1)


def row_scatter(n: int, dofs: np.ndarray, weights: np.ndarray, g: np.ndarray) -> np.ndarray:
    """``N^T g``: row forces onto the n dofs."""
    out = np.zeros(n)
    ok = dofs >= 0
    np.add.at(out, dofs[ok], (weights * g[:, None])[ok])
    return out


def add_row_tangent(ab: np.ndarray, dofs: np.ndarray, weights: np.ndarray, k: np.ndarray) -> None:
    """Add ``sum_j k_j N_j^T N_j`` to the lower band storage ``ab`` in place."""
    hi, lo = dofs[:, :, None], dofs[:, None, :]
    ok = (lo >= 0) & (hi >= lo)
    vals = k[:, None, None] * weights[:, :, None] * weights[:, None, :]
    hi, lo = np.broadcast_to(hi, ok.shape)[ok], np.broadcast_to(lo, ok.shape)[ok]
    np.add.at(ab, (hi - lo, lo), vals[ok])
