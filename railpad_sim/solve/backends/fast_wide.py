"""The fused linear Bathe kernel of :mod:`railpad_sim.solve.backends.fast` for any half-bandwidth,
banded damping.

:class:`FusedBandStepper` is a :class:`railpad_sim.solve.bathe.BatheStepper` (same constructor,
attributes, counters, consistent acceleration and step formulas) for one case of a *linear*
system under a :class:`~railpad_sim.solve.loads.HarmonicPointLoad` without static part, whose ``n``
steps run in one compiled call: the cases the fused kernel of
:mod:`railpad_sim.solve.backends.fast` does not
take because the half-bandwidth is above 3 (the ballasted track's interleaved sleepers: 4) or the
damping is not diagonal (the ballasted track's rail-sleeper dashpots, the absorbing ends' end
dashpots). m cases at once stay with :mod:`railpad_sim.solve.backends.fast_band`.

Why a module of its own, not a wider :mod:`railpad_sim.solve.backends.fast`: fast.py's one-case
kernel is written out by hand for half-bandwidth 3 and a diagonal damping (its register names are
the band offsets), and its batched kernel is built on that layout; this one is the same two-pass
scheme with the band loops written once and unrolled by the compiler. The kernel is a closure of the
half-bandwidths (:func:`_kernel`), so they are compile-time constants; the recurrences, the matvec
arguments and the pending sums live in tuples of constant length, shifted by one each row, which
LLVM keeps in registers once the band loops are unrolled (at (4, 4, 2): one spilled value in the
ascending loop). One variant compiles per (half-bandwidth, mass reach, damping reach): the ballasted
track's (4, 4, 2) and the absorbing ends' (3, 3, 1), about 1.5 s each when cold, then loaded from
numba's on-disk cache (the closure holds numbers only, so its cache key is stable).

Each step is two fused sweeps (as in fast.py; the second effective matrix factored ``U U^T`` so
that its triangular sweeps run opposite to the first solve's):

- descending: solve 1's back substitution at row i (``u1``, ``v1``, ``p = c1 u + c2 u1``,
  ``X = c1 v + c2 v1 + c3 p``) and, ``lag`` rows behind it (where ``X`` and ``p`` are complete),
  solve 2's right-hand side ``f2 - M X - C p`` and its first (descending) sweep;
- ascending: solve 2's second sweep at row i (``u2, v2, a2``, then ``X = a1 u + 2 b1 v + a`` and
  ``d = b1 u + v`` of the next step), and ``lag`` rows behind it the next step's right-hand side
  ``f1 + M X + C d`` and solve 1's forward substitution.

``lag = max(mass reach, damping reach)``: a row's right-hand side needs ``X`` and ``p`` (``d``)
that far on each side. The reaches are the highest nonzero diagonals of M and C (dropping zero
diagonals drops terms that are exactly zero). The kernel is bound by loads, so each band
coefficient is loaded once per pass: a row of M (and of C) is stored as its two halves, the
pass's own half (``M[j, j-k]`` descending, ``M[j, j+k]`` ascending) multiplies the ``X`` already
there, and the same coefficients times ``X[j]`` are added to pending sums of the rows still to
come (the symmetric half). The right-hand sides add their oldest terms first, so the newest
``X`` enters last (one multiply-add of latency between a row's update and its use). Results
agree with BatheStepper to rounding (measured: 1e-12 of u and v, 1e-11 of a; reciprocal
diagonals, the second solve's other factorisation, sums in another order, FMAs).

numba is optional (:mod:`railpad_sim.solve.backends.jit`): without it :func:`unsupported_reason`
says so.
"""
from __future__ import annotations

import functools
import time

import numpy as np

from railpad_sim.solve.backends import fast
from railpad_sim.solve.backends.jit import AVAILABLE, REASON, jit  # noqa: F401 (REASON re-exported)
from railpad_sim.solve.bathe import BatheStepper
from railpad_sim.solve.loads import HarmonicPointLoad
from railpad_sim.solve.system import DynamicSystem

if AVAILABLE:
    from numba.cpython.unsafe.tuple import tuple_setitem  # a tuple with one entry replaced

    @jit(inline="always")
    def _band(r, sign, K, kj, c0, b, lag, w, pend, xj):  # pragma: no cover - compiled
        """``r + sign (A x)[j]`` for a symmetric band A of reach ``b``. ``K[kj + c0 + k]``,
        k = 0..b, is row j's half towards the rows still to come in the pass (``A[j, j -+ k]``),
        whose x the window already holds (``w[lag - k]``: x runs lag rows ahead); ``pend[0]``
        holds row j's products with the rows done before it (added then: A is symmetric).
        Returns the sum and the pending sums of the next rows, to which x[j] times the same
        coefficients is added (each coefficient loaded once)."""
        r = r + sign * pend[0]
        for k in range(b + 1):
            r = r + sign * (K[kj + np.uint64(c0 + k)] * w[lag - k])
        nxt = pend[1:] + (0.0,)
        for k in range(1, b + 1):
            nxt = tuple_setitem(nxt, k - 1, nxt[k - 1] + K[kj + np.uint64(c0 + k)] * xj)
        return r, nxt


#: widest half-bandwidth taken (register windows grow with it, and so does the compile time)
MAX_BW = 8
#: state fields per row: u, v, a, Y (solve 1: forward result, then u1), Z (solve 2: first
#: sweep), F (the load: zero but in the load dof's row), X, D (the first right-hand side's
#: matvec arguments, made once per call; later ones live in registers)
NF = 8
_U, _V, _A, _Y, _Z, _F, _X, _D = range(NF)

#: compile seconds of each variant the first time this process used it (cache load or compile)
COMPILE_SECONDS: dict[tuple[int, int, int], float] = {}


def reach(band: np.ndarray) -> int:
    """The highest diagonal of a lower band storage with a nonzero entry (0 for a diagonal or
    zero matrix)."""
    nz = np.flatnonzero(np.any(band != 0.0, axis=1))
    return int(nz[-1]) if nz.size else 0


def unsupported_reason(system: DynamicSystem, force) -> str | None:
    """Why this stepper cannot take the system and load, or None if it can."""
    reason = fast.harmonic_reason(system, force)
    if reason:
        return reason
    if system.bandwidth > MAX_BW:
        return f"half-bandwidth {system.bandwidth} > {MAX_BW}"
    if np.broadcast_shapes(np.shape(force.amplitude_N), np.shape(force.omega_rad_s)):
        return "more than one case (the batched kernels take those)"
    return None


def _layout(bw: int, bm: int, bc: int) -> tuple[int, ...]:
    """Coefficient offsets in a row, and the row length: row j holds (cMr) ``M[j, j+k]`` and
    (cMl) ``M[j, j-k]``, k = 0..bm (the ascending and the descending pass's halves: the
    diagonal is in both); (cCr, cCl) the same of C, k = 0..bc; (cL) ``1 / L[j, j]``,
    ``L[j, j-k] / L[j, j]`` and ``L[j+k, j] / L[j, j]``, k = 1..bw (``A1 = L L^T``); (cU)
    ``1 / U[j, j]``, ``U[j, j+k] / U[j, j]`` and ``U[j-k, j] / U[j, j]`` (``A2 = U U^T``)."""
    cMr = 0
    cMl = cMr + bm + 1
    cCr = cMl + bm + 1
    cCl = cCr + bc + 1
    cL = cCl + bc + 1
    cU = cL + 2 * bw + 1
    return cMr, cMl, cCr, cCl, cL, cU, cU + 2 * bw + 1


@functools.cache
def _kernel(bw: int, bm: int, bc: int):
    """The advance kernel for half-bandwidth ``bw``, mass reach ``bm``, damping reach ``bc``
    (all constants of the closure: every band loop unrolls, every window is registers)."""
    lag = max(bm, bc)
    cMr, cMl, cCr, cCl, cL, cU, NC = _layout(bw, bm, bc)
    cLf, cLb = cL + 1, cL + 1 + bw        # forward (L[j, j-k]), back (L[j+k, j]) coefficients
    cUf, cUb = cU + 1, cU + 1 + bw        # first sweep (U[j, j+k]), second (U[j-k, j])
    zq = (0.0,) * bw                      # recurrence windows: rows i -+ 1 .. i -+ bw
    zx = (0.0,) * (lag + 1)               # X, p (descending), d (ascending) at rows i .. i -+ lag
    zm = (0.0,) * max(bm, 1)              # pending sums of the mass and damping products
    zc = (0.0,) * max(bc, 1)
    _u = np.uint64
    uNF, uNC, ulag, upad = _u(NF), _u(NC), _u(lag), _u(bw)
    fU, fV, fA, fY, fZ, fF, fX, fD = (_u(f) for f in range(NF))

    @jit()
    def advance(nsteps, n0, t0, dt, g, a1, b1, c1, c2, c3, K, S, fo, amp, omega, tstart, rec,
                out):  # pragma: no cover - compiled
        """``nsteps`` Bathe steps of one case in place on the flat state ``S`` (row i: fields
        ``S[i * NF + f]``; bw rows of zero padding at each end, zero coefficients there);
        ``out[s, r] = u[rec[r]]`` (padded row index) after step s; step s starts at
        ``t0 + (n0 + s) dt``; ``fo``: the load's entry in S."""
        if nsteps <= 0:
            return
        N = _u(S.shape[0] // NF)
        lo = upad
        hi = N - upad
        b2 = b1 * 2.0
        nrec = rec.shape[0]
        # the first right-hand side: rhs = f1 + M X + C d, then the forward substitution
        for i in range(_u(0), N):
            o = i * uNF
            S[o + fX] = a1 * S[o + fU] + b2 * S[o + fV] + S[o + fA]
            S[o + fD] = b1 * S[o + fU] + S[o + fV]
        S[fo] = amp * np.sin(omega * ((t0 + n0 * dt + g * dt) - tstart))
        for j in range(lo, hi):
            oj = j * uNF
            kj = j * uNC
            r = S[oj + fF] + K[kj + _u(cMr)] * S[oj + fX] + K[kj + _u(cCr)] * S[oj + fD]
            for k in range(1, bm + 1):
                r += K[kj + _u(cMr + k)] * S[oj + _u(k) * uNF + fX]
                r += K[kj + _u(cMl + k)] * S[oj - _u(k) * uNF + fX]
            for k in range(1, bc + 1):
                r += K[kj + _u(cCr + k)] * S[oj + _u(k) * uNF + fD]
                r += K[kj + _u(cCl + k)] * S[oj - _u(k) * uNF + fD]
            y = r * K[kj + _u(cL)]
            for t in range(bw):
                kk = bw - t     # newest (row j - 1) last
                y -= K[kj + _u(cLf + kk - 1)] * S[oj - _u(kk) * uNF + fY]
            S[oj + fY] = y
        for s in range(nsteps):
            tk = t0 + (n0 + s) * dt
            S[fo] = amp * np.sin(omega * ((tk + dt) - tstart))
            q, z, xw, pw, pm, pc = zq, zq, zx, zx, zm, zc
            top = hi - _u(1)
            # descending: q = u1 at rows i+1.., z = solve 2 at rows j+1.., xw[m] = X at row
            # i + m, pw[m] = p at row i + m (row j = i + lag: xw[lag - k] is X at j - k); pm, pc:
            # the pending mass and damping terms of rows j, j-1, ..
            for h in range(_u(0), hi - lo + ulag):     # j = i + lag covers lo .. hi - 1
                i = top - h  # type: ignore[assignment]  # numba: uint64 rows
                o = i * uNF
                k = i * uNC  # type: ignore[assignment]  # numba: uint64 rows
                w1 = S[o + fY] * K[k + _u(cL)]
                for t in range(bw):
                    kk = bw - 1 - t
                    w1 -= K[k + _u(cLb + kk)] * q[kk]
                S[o + fY] = w1
                ui = S[o + fU]
                vi = S[o + fV]
                v1 = b1 * (w1 - ui) - vi
                p = c1 * ui + c2 * w1
                xw = (c1 * vi + c2 * v1 + c3 * p,) + xw[:-1]
                pw = (p,) + pw[:-1]
                j = i + ulag  # type: ignore[assignment]  # numba: uint64 rows
                oj = j * uNF
                kj = j * uNC
                # f2 - C p - M X, the row's left halves C[j, j-k], M[j, j-k] (k = 0..b): the
                # newest X (row i) enters last
                r, pc = _band(S[oj + fF], -1.0, K, kj, cCl, bc, lag, pw, pc, pw[lag])
                r, pm = _band(r, -1.0, K, kj, cMl, bm, lag, xw, pm, xw[lag])
                zj = r * K[kj + _u(cU)]
                for t in range(bw):
                    kk = bw - 1 - t
                    zj -= K[kj + _u(cUf + kk)] * z[kk]
                S[oj + fZ] = zj
                q = (w1,) + q[:-1]
                z = (zj,) + z[:-1]
            tk = t0 + (n0 + s + 1) * dt
            S[fo] = amp * np.sin(omega * ((tk + g * dt) - tstart))
            q, e, xw, dw, pm, pc = zq, zq, zx, zx, zm, zc
            # ascending: q = u2 at rows i-1.., e = solve 1 at rows j-1.., xw[m] = X at row
            # i - m, dw[m] = d at row i - m (row j = i - lag: xw[lag - k] is X at j + k); pm, pc:
            # the pending mass and damping terms of rows j, j+1, ..
            for i in range(lo, hi + ulag):
                o = i * uNF
                k = i * uNC  # type: ignore[assignment]  # numba: uint64 rows
                w2 = S[o + fZ] * K[k + _u(cU)]
                for t in range(bw):
                    kk = bw - 1 - t
                    w2 -= K[k + _u(cUb + kk)] * q[kk]
                ui = S[o + fU]
                vi = S[o + fV]
                w1 = S[o + fY]
                v1 = b1 * (w1 - ui) - vi
                p = c1 * ui + c2 * w1
                vn = p + c3 * w2
                an = c1 * vi + c2 * v1 + c3 * vn
                S[o + fU] = w2
                S[o + fV] = vn
                S[o + fA] = an
                xw = (a1 * w2 + b2 * vn + an,) + xw[:-1]
                dw = (b1 * w2 + vn,) + dw[:-1]
                j = i - ulag  # type: ignore[assignment]  # numba: uint64 rows
                oj = j * uNF
                kj = j * uNC
                # f1 + C d + M X, the row's right halves C[j, j+k], M[j, j+k] (k = 0..b)
                r, pc = _band(S[oj + fF], 1.0, K, kj, cCr, bc, lag, dw, pc, dw[lag])
                r, pm = _band(r, 1.0, K, kj, cMr, bm, lag, xw, pm, xw[lag])
                y = r * K[kj + _u(cL)]
                for t in range(bw):
                    kk = bw - 1 - t
                    y -= K[kj + _u(cLf + kk)] * e[kk]
                S[oj + fY] = y
                q = (w2,) + q[:-1]
                e = (y,) + e[:-1]
            for r_ in range(nrec):
                out[s, r_] = S[_u(rec[r_]) * uNF + fU]
        S[fo] = 0.0

    return advance


def _halves(ab: np.ndarray, b: int, pad: int) -> np.ndarray:
    """Row halves of the symmetric band ``ab`` (lower storage; its first b + 1 rows): shape
    (2 b + 2, n + 2 pad), entries (k, j) = ``A[j, j+k]`` and (b + 1 + k, j) = ``A[j, j-k]``,
    k = 0..b, in padded index, zero outside the matrix."""
    lb = fast._padded_band(ab[:b + 1], b, pad)           # lb[k, i] = A[i+k, i]
    N = lb.shape[1]
    out = np.zeros((2 * b + 2, N))
    out[:b + 1] = lb                                     # A[j, j+k] = A[j+k, j]
    for k in range(b + 1):
        out[b + 1 + k, k:] = lb[k, :N - k]               # A[j, j-k] = lb[k, j-k]
    return out


class FusedBandStepper(fast.CompiledBatheStepper):
    """:class:`BatheStepper` whose steps run in one fused compiled kernel: one case, a linear
    system of any half-bandwidth up to :data:`MAX_BW` with any banded damping, a
    :class:`HarmonicPointLoad` without static part. Attributes, counters, load handling and
    results as :class:`railpad_sim.solve.backends.fast.CompiledBatheStepper` (to rounding);
    ``u, v, a`` are plain arrays, assigning them between calls is honoured."""

    def __init__(self, system: DynamicSystem, dt_s: float, force: HarmonicPointLoad, *, u0=None,
                 v0=None, t0_s: float = 0.0, gamma: float = 0.5):
        fast.refuse("FusedBandStepper", force, unsupported_reason(system, force))
        bw = max(system.bandwidth, 1)
        bm, bc = reach(system.mass_band), reach(system.damping_band)
        self._bands = (bw, bm, bc)
        self._pad = bw
        self._factor_forms = [functools.partial(fast._ll_rows, bw=bw, pad=bw),
                              functools.partial(fast._ul_rows, bw=bw, pad=bw)]
        BatheStepper.__init__(self, system, dt_s, force, u0=u0, v0=v0, t0_s=t0_s, gamma=gamma)
        assert not self._factor_forms, "BatheStepper no longer factors A1 and A2 via _factor"
        K = np.concatenate([_halves(system.mass_band, bm, bw),
                            _halves(system.damping_band, bc, bw), *self._chol])
        assert K.shape[0] == _layout(bw, bm, bc)[-1]
        self._K = np.ascontiguousarray(K.T).ravel()
        self._advance = _compiled(bw, bm, bc)

    def _run(self, n: int, rec: np.ndarray) -> np.ndarray:
        """The kernel's ``n`` steps from ``u, v, a`` (set to the new state), recording the padded
        rows ``rec``: ``(n, rec.size)``."""
        nd = self.system.n_dofs
        P = self._pad
        dof, amp, omega, tstart = self._load_params(self._force)
        S = np.zeros((nd + 2 * P, NF))
        S[P:P + nd, _U], S[P:P + nd, _V], S[P:P + nd, _A] = self.u, self.v, self.a
        out = np.empty((n, rec.size))
        self._advance(n, int(self.n_steps), float(self._t0_s), float(self.dt_s),
                      float(self.gamma), *self._kernel_coefficients(), self._K, S.reshape(-1),
                      (dof + P) * NF + _F, amp, omega, tstart, rec, out)
        self.u, self.v = S[P:P + nd, _U].copy(), S[P:P + nd, _V].copy()
        if n:
            self.a = S[P:P + nd, _A].copy()
        return out


def _compiled(bw: int, bm: int, bc: int):
    """The variant's kernel, compiled (or loaded from the on-disk cache) on first use; the
    seconds that took go into :data:`COMPILE_SECONDS`."""
    key = (bw, bm, bc)
    kernel = _kernel(*key)
    if key not in COMPILE_SECONDS:
        start = time.perf_counter()
        S = np.zeros((2 * bw + 1) * NF)
        K = np.zeros((2 * bw + 1) * _layout(*key)[-1])
        kernel(1, 0, 0.0, 1e-3, 0.5, 1.0, 1.0, 1.0, 1.0, 1.0, K, S, _F, 0.0, 1.0, 0.0,
               np.zeros(0, dtype=np.int64), np.empty((1, 0)))
        COMPILE_SECONDS[key] = time.perf_counter() - start
    return kernel
