"""A compiled Bathe stepper: the whole :meth:`BatheStepper.advance` loop fused in one numba call.

:class:`CompiledBatheStepper` is a :class:`railpad_sim.solve.stepper.BatheStepper` (same
constructor, attributes, counters, consistent acceleration and step formulas) that takes its ``n``
steps inside one compiled kernel. The load must be a :class:`HarmonicPointLoad`; the kernel
evaluates ``P1 sin(w (t - t_start))`` at both sub-step times of every step from the step index (step
``k`` runs from ``t0 + k dt``, never an accumulated time). Each step is two fused sweeps over the
band (see the layout notes below): the second effective matrix is factored as ``U U^T`` rather than
``L L^T`` so that its triangular sweeps run opposite to the first solve's and the two solves, the
mass matvecs and the velocity/acceleration updates all share two passes. One case runs as scalar
code; m cases run in blocks of :data:`MB` columns, vectorised across the columns.

Results agree with the plain stepper to rounding (~1e-13 relative): the triangular solves
multiply by reciprocal diagonals, the second one uses the other factorisation and products are
fused into FMAs where LLVM sees fit, so they are not bit for bit LAPACK's. Systems of
half-bandwidth below 3 are padded with zero diagonals; wider ones are not supported
(:func:`unsupported_reason`).

numba is optional: without it (or with ``RAILPAD_SIM_NO_JIT=1``, or numba's own
``NUMBA_DISABLE_JIT=1``) :data:`AVAILABLE` is False, :data:`REASON` says why, and
:func:`railpad_sim.solve.stepper.make_stepper` hands out the plain stepper. The kernels are compiled
on first use and cached on disk (``cache=True``); :func:`warmup` compiles or loads them and
returns the seconds that took (kept in :data:`COMPILE_SECONDS`).
"""
from __future__ import annotations

import contextlib
import time

import numpy as np
from scipy.linalg import cholesky_banded

from railpad_sim.solve.backends.jit import (  # noqa: F401 (re-exported)
    AVAILABLE,
    REASON,
    jit,
    numba,
    warn_once,
)
from railpad_sim.solve.bathe import BatheStepper
from railpad_sim.solve.loads import HarmonicPointLoad, Load
from railpad_sim.solve.system import DynamicSystem

BW = 3  # half-bandwidth the kernels are written for (narrower bands are zero-padded)

COMPILE_SECONDS: float | None = None  # set by warmup()
_warming = False


def harmonic_reason(system: DynamicSystem, force) -> str | None:
    """What keeps any fused linear-harmonic kernel off this case (numba, the load's kind, a
    constant part, a nonlinear system), or None."""
    if not AVAILABLE:
        return REASON
    if not isinstance(force, HarmonicPointLoad):
        return f"the load is a {type(force).__name__}, not a HarmonicPointLoad"
    if force.static_N != 0.0:
        return "the load has a constant part (static_N)"
    if not system.linear:
        return "the system has a nonlinear internal force"
    return None


def refuse(name: str, force, reason: str | None) -> None:
    """Raise, naming the stepper ``name``, if it cannot run: RuntimeError without numba,
    TypeError for another kind of load, ValueError for another ``reason``."""
    if not AVAILABLE:
        raise RuntimeError(f"compiled stepper unavailable: {REASON}")
    if reason:
        error = TypeError if not isinstance(force, HarmonicPointLoad) else ValueError
        raise error(f"{name} cannot run this case: {reason}")


def unsupported_reason(system: DynamicSystem, force) -> str | None:
    """Why the compiled stepper cannot take this system and load, or None if it can."""
    reason = harmonic_reason(system, force)
    if reason:
        return reason
    if system.c_diag is None:
        return "the damping is not diagonal"
    bw = system.bandwidth
    if bw > BW:
        return f"half-bandwidth {bw} > {BW}"
    if len(np.broadcast_shapes(np.shape(force.amplitude_N), np.shape(force.omega_rad_s))) > 1:
        return "the load's amplitude and frequency have more than one dimension"
    return None


# Layout. Every array the kernels touch is flat (one base pointer, constant offsets) and indexed
# with uint64 (numba wraps negative signed indices with a select that LLVM cannot prove dead
# here, which costs instructions and stops vectorisation), so LLVM sees exact dependence
# distances. Row i (padded index: P rows of zeros at each end; dof k lives in row k + P) of the
# state holds NF fields: u, v, a, X (matvec argument; the one-case kernel keeps it in registers
# inside the step loop), Y (solve 1: forward result, then u1),
# Z (solve 2: first-sweep result), F (the load: zero except in the load dof's row, so the rhs
# needs no branch and the column loops read nothing but S and hoisted scalars).
# One case: S[i * NF + f]. Batched, in blocks of MB columns: S[((b * N + i) * NF + f) * MB + j].
# Coefficients, row i: K[i * NC + c] with c =
#   0-3   mass band M[i, i], M[i+1, i], M[i+2, i], M[i+3, i]
#   4     damping C[i, i]
#   5     1 / L[i, i]         (A1 = L L^T, lower band Cholesky factor)
#   6-8   L[i, i-k] / L[i, i]  k = 1..3 (forward substitution)
#   9-11  L[i+k, i] / L[i, i]  k = 1..3 (back substitution)
#   12    1 / U[i, i]         (A2 = U U^T, U upper: Cholesky of the reversed matrix)
#   13-15 U[i, i+k] / U[i, i]  k = 1..3 (first sweep, descending)
#   16-18 U[i-k, i] / U[i, i]  k = 1..3 (second sweep, ascending)
# The two solves run their sweeps in opposite orders, so each step is two fused sweeps:
#   descending: back substitution of solve 1 at row i (u1, v1, p, X = c1 v + c2 v1 + c3 p),
#               and 3 rows behind it (X complete there) the rhs and first sweep of solve 2;
#   ascending:  second sweep of solve 2 at row i (u2, v2, a2, X = a1 u + 2 b1 v + a),
#               and 3 rows behind it the next step's rhs and forward substitution of solve 1.
# Rows in the padding have zero coefficients, so the lagged sweeps run over them harmlessly.
P = 6
NF = 7
_U, _V, _A, _X, _Y, _Z, _F = range(NF)
NC = 19
MB = 8

if AVAILABLE:

    _u = np.uint64
    _u1, _u2, _u3 = _u(1), _u(2), _u(3)
    _uNF, _uNC, _uMB, _uR = _u(NF), _u(NC), _u(MB), _u(NF * MB)
    _fU, _fV, _fA, _fX, _fY, _fZ, _fF = (_u(f) for f in range(NF))              # one case
    _oU, _oV, _oA, _oX, _oY, _oZ, _oF = (_u(f * MB) for f in range(NF))       # batched

    @jit(inline="always")
    def _mv_1(K, S, j):  # pragma: no cover - compiled
        """(M X)[j], in the order of :func:`railpad_sim.model.banded.matvec`."""
        o = j * _uNF + _fX
        k = j * _uNC
        r = K[k] * S[o]
        r += K[k - _uNC + _u1] * S[o - _uNF]
        r += K[k + _u1] * S[o + _uNF]
        r += K[k - _u2 * _uNC + _u2] * S[o - _u2 * _uNF]
        r += K[k + _u2] * S[o + _u2 * _uNF]
        r += K[k - _u3 * _uNC + _u3] * S[o - _u3 * _uNF]
        r += K[k + _u3] * S[o + _u3 * _uNF]
        return r

    @jit()
    def _advance_1(nsteps, n0, t0, dt, g, a1, b1, c1, c2, c3, K, S,
                   dof, amp, omega, tstart, rec, out):  # pragma: no cover - compiled
        """``nsteps`` Bathe steps of one case in place on the flat state ``S``; ``out[s, r] =
        u[rec[r]]`` (padded row index) after step s; step s starts at ``t0 + (n0 + s) dt``."""
        if nsteps <= 0:
            return
        N = _u(S.shape[0] // NF)
        lo = _u(P)
        hi = N - _u(P)
        b2 = b1 * 2.0
        fo = _u(dof + P) * _uNF + _fF
        nrec = rec.shape[0]
        for i in range(lo, hi):
            o = i * _uNF
            S[o + _fX] = a1 * S[o + _fU] + b2 * S[o + _fV] + S[o + _fA]
        # forward substitution of solve 1, step 0: rhs = f1 + M X + C (b1 u + v)
        tk = t0 + n0 * dt
        S[fo] = amp * np.sin(omega * ((tk + g * dt) - tstart))
        e1 = 0.0
        e2 = 0.0
        e3 = 0.0
        for j in range(lo, hi):
            o = j * _uNF
            k = j * _uNC
            r = S[o + _fF] + _mv_1(K, S, j)
            r = r + K[k + _u(4)] * (b1 * S[o + _fU] + S[o + _fV])
            yj = r * K[k + _u(5)] - K[k + _u(8)] * e3 - K[k + _u(7)] * e2 - K[k + _u(6)] * e1
            S[o + _fY] = yj
            e3 = e2
            e2 = e1
            e1 = yj
        for s in range(nsteps):
            tk = t0 + (n0 + s) * dt
            S[fo] = amp * np.sin(omega * ((tk + dt) - tstart))
            # descending: solve 1 back substitution at i; solve 2 rhs + first sweep at j = i + 3.
            # Registers carry the recurrences (q: u1 at i+1..i+3, z: solve 2 at j+1..j+3), p at
            # i+1..i+3, the matvec argument x0..x6 at rows i..i+6, and the mass band entries
            # loaded for an earlier row that later rows need again (m1n: M[j+1, j]; m2n, m2nn:
            # M[j+2, j], M[j+1, j-1]; m3n, m3nn, m3nnn: M[j+3, j], M[j+2, j-1], M[j+1, j-2]).
            q1 = 0.0
            q2 = 0.0
            q3 = 0.0
            p1 = 0.0
            p2 = 0.0
            p3 = 0.0
            z1 = 0.0
            z2 = 0.0
            z3 = 0.0
            x1 = 0.0
            x2 = 0.0
            x3 = 0.0
            x4 = 0.0
            x5 = 0.0
            x6 = 0.0
            top = hi - _u1
            j = hi + _u2  # type: ignore[assignment]  # numba: uint64 rows
            k = j * _uNC
            m1n = K[k + _u1]          # M[j+1, j] of the row C' will treat next (M1 of row j)
            m2n = K[k + _u2]          # M2 of rows j and j - 1
            m2nn = K[k - _uNC + _u2]
            m3n = K[k + _u3]          # M3 of rows j, j - 1, j - 2
            m3nn = K[k - _uNC + _u3]
            m3nnn = K[k - _u2 * _uNC + _u3]
            for ii in range(_u(0), hi - lo + _u3):
                i = top - ii  # type: ignore[assignment]  # numba: uint64 rows
                o = i * _uNF
                k = i * _uNC
                w1 = S[o + _fY] * K[k + _u(5)] - K[k + _u(11)] * q3 - K[k + _u(10)] * q2 \
                    - K[k + _u(9)] * q1
                S[o + _fY] = w1
                q3 = q2
                q2 = q1
                q1 = w1
                ui = S[o + _fU]
                vi = S[o + _fV]
                v1 = b1 * (w1 - ui) - vi
                p = c1 * ui + c2 * w1
                x0 = c1 * vi + c2 * v1 + c3 * p
                # C' at row j = i + 3: x at rows j-3..j+3 are x0..x6
                j = i + _u3  # type: ignore[assignment]  # numba: uint64 rows
                oj = j * _uNF
                kj = j * _uNC
                m1a = K[kj - _uNC + _u1]               # M[j, j-1]
                m2a = K[kj - _u2 * _uNC + _u2]         # M[j, j-2]
                m3a = K[kj - _u3 * _uNC + _u3]         # M[j, j-3]
                r = K[kj] * x3
                r += m1a * x2
                r += m1n * x4
                r += m2a * x1
                r += m2n * x5
                r += m3a * x0
                r += m3n * x6
                m1n = m1a
                m2n = m2nn
                m2nn = m2a
                m3n = m3nn
                m3nn = m3nnn
                m3nnn = m3a
                x6 = x5
                x5 = x4
                x4 = x3
                x3 = x2
                x2 = x1
                x1 = x0
                r = S[oj + _fF] - r
                r = r - K[kj + _u(4)] * p3
                p3 = p2
                p2 = p1
                p1 = p
                zj = r * K[kj + _u(12)] - K[kj + _u(15)] * z3 - K[kj + _u(14)] * z2 \
                    - K[kj + _u(13)] * z1
                S[oj + _fZ] = zj
                z3 = z2
                z2 = z1
                z1 = zj
            # ascending: solve 2 second sweep at i; next step's solve 1 rhs + forward at j = i - 3;
            # x0..x6 at rows i..i-6, d0..d3 the damping-term argument b1 u + v at rows i..i-3
            tk = t0 + (n0 + s + 1) * dt
            S[fo] = amp * np.sin(omega * ((tk + g * dt) - tstart))
            q1 = 0.0
            q2 = 0.0
            q3 = 0.0
            e1 = 0.0
            e2 = 0.0
            e3 = 0.0
            x1 = 0.0
            x2 = 0.0
            x3 = 0.0
            x4 = 0.0
            x5 = 0.0
            x6 = 0.0
            d1 = 0.0
            d2 = 0.0
            d3 = 0.0
            m1p = 0.0     # M1 of row j - 1 (the padding below row lo - 3 is zero)
            m2p = 0.0     # M2 of rows j - 1, j - 2
            m2pp = 0.0
            m3p = 0.0     # M3 of rows j - 1, j - 2, j - 3
            m3pp = 0.0
            m3ppp = 0.0
            for i in range(lo, hi + _u3):
                o = i * _uNF
                k = i * _uNC
                w2 = S[o + _fZ] * K[k + _u(12)] - K[k + _u(18)] * q3 - K[k + _u(17)] * q2 \
                    - K[k + _u(16)] * q1
                q3 = q2
                q2 = q1
                q1 = w2
                ui = S[o + _fU]
                vi = S[o + _fV]
                w1 = S[o + _fY]
                v1 = b1 * (w1 - ui) - vi
                p = c1 * ui + c2 * w1
                vn = p + c3 * w2
                an = c1 * vi + c2 * v1 + c3 * vn
                S[o + _fU] = w2
                S[o + _fV] = vn
                S[o + _fA] = an
                x0 = a1 * w2 + b2 * vn + an
                d0 = b1 * w2 + vn
                # A at row j = i - 3: x at rows j+3..j-3 are x0..x6
                j = i - _u3  # type: ignore[assignment]  # numba: uint64 rows
                oj = j * _uNF
                kj = j * _uNC
                m1b = K[kj + _u1]
                m2b = K[kj + _u2]
                m3b = K[kj + _u3]
                r = K[kj] * x3
                r += m1p * x4
                r += m1b * x2
                r += m2pp * x5
                r += m2b * x1
                r += m3ppp * x6
                r += m3b * x0
                m1p = m1b
                m2pp = m2p
                m2p = m2b
                m3ppp = m3pp
                m3pp = m3p
                m3p = m3b
                x6 = x5
                x5 = x4
                x4 = x3
                x3 = x2
                x2 = x1
                x1 = x0
                r = S[oj + _fF] + r
                r = r + K[kj + _u(4)] * d3
                d3 = d2
                d2 = d1
                d1 = d0
                yj = r * K[kj + _u(5)] - K[kj + _u(8)] * e3 - K[kj + _u(7)] * e2 \
                    - K[kj + _u(6)] * e1
                S[oj + _fY] = yj
                e3 = e2
                e2 = e1
                e1 = yj
            for r_ in range(nrec):
                out[s, r_] = S[_u(rec[r_]) * _uNF + _fU]
        S[fo] = 0.0

    # Batched: the column loops are fully unrolled and SLP-vectorised (see _slp_vectorize).
    @jit(contract=False, inline="always")
    def _fwd1_row_m(K, S, base, j, b1):  # pragma: no cover - compiled
        """Row j of solve 1: rhs ``F + M X + C (b1 u + v)``, forward substitution into Y."""
        R = _uR
        k = j * _uNC
        m0 = K[k]
        m1a = K[k - _uNC + _u1]
        m1b = K[k + _u1]
        m2a = K[k - _u2 * _uNC + _u2]
        m2b = K[k + _u2]
        m3a = K[k - _u3 * _uNC + _u3]
        m3b = K[k + _u3]
        cj = K[k + _u(4)]
        dj = K[k + _u(5)]
        fa = K[k + _u(8)]
        fb = K[k + _u(7)]
        fc = K[k + _u(6)]
        o = base + j * R
        for jj in range(_uMB):
            x = o + _oX + jj
            r = m0 * S[x]
            r += m1a * S[x - R]
            r += m1b * S[x + R]
            r += m2a * S[x - _u2 * R]
            r += m2b * S[x + _u2 * R]
            r += m3a * S[x - _u3 * R]
            r += m3b * S[x + _u3 * R]
            r = S[o + _oF + jj] + r
            r = r + cj * (b1 * S[o + _oU + jj] + S[o + _oV + jj])
            y = o + _oY + jj
            S[y] = r * dj - fa * S[y - _u3 * R] - fb * S[y - _u2 * R] - fc * S[y - R]

    @jit(contract=False)
    def _advance_m(nsteps, n0, t0, dt, g, a1, b1, c1, c2, c3, K, S, N,
                   dof, amp, omega, tstart, rec, out):  # pragma: no cover - compiled
        """As :func:`_advance_1` for blocks of MB cases (state layout: see above), ``amp,
        omega`` of shape (n_blocks MB,), ``out[s, r, c] = u[rec[r], c]``."""
        if nsteps <= 0:
            return
        R = _uR
        uN = _u(N)
        nb = S.shape[0] // (N * NF * MB)
        lo = _u(P)
        hi = uN - _u(P)
        b2 = b1 * 2.0
        d = _u(dof + P)
        nrec = rec.shape[0]
        for b in range(nb):
            base = _u(b) * uN * R
            fo = base + d * R + _oF
            c0 = b * MB
            for i in range(lo, hi):
                o = base + i * R
                for jj in range(_uMB):
                    S[o + _oX + jj] = a1 * S[o + _oU + jj] + b2 * S[o + _oV + jj] \
                        + S[o + _oA + jj]
            tk = t0 + n0 * dt
            t1 = (tk + g * dt) - tstart
            for jj in range(MB):
                S[fo + _u(jj)] = amp[c0 + jj] * np.sin(omega[c0 + jj] * t1)
            for j in range(lo, hi):
                _fwd1_row_m(K, S, base, j, b1)
            for s in range(nsteps):
                tk = t0 + (n0 + s) * dt
                t2 = (tk + dt) - tstart
                for jj in range(MB):
                    S[fo + _u(jj)] = amp[c0 + jj] * np.sin(omega[c0 + jj] * t2)
                # descending: solve 1 back substitution at i, solve 2 rhs + first sweep at i + 3
                top = hi - _u1
                for ii in range(_u(0), hi - lo + _u3):
                    i = top - ii  # type: ignore[assignment]  # numba: uint64 rows
                    k = i * _uNC
                    d5 = K[k + _u(5)]
                    b11 = K[k + _u(9)]
                    b12 = K[k + _u(10)]
                    b13 = K[k + _u(11)]
                    o = base + i * R
                    for jj in range(_uMB):
                        y = o + _oY + jj
                        w1 = S[y] * d5 - b13 * S[y + _u3 * R] - b12 * S[y + _u2 * R] \
                            - b11 * S[y + R]
                        S[y] = w1
                        ui = S[o + _oU + jj]
                        vi = S[o + _oV + jj]
                        v1 = b1 * (w1 - ui) - vi
                        p = c1 * ui + c2 * w1
                        S[o + _oX + jj] = c1 * vi + c2 * v1 + c3 * p
                    j = i + _u3  # type: ignore[assignment]  # numba: uint64 rows
                    k = j * _uNC
                    m0 = K[k]
                    m1a = K[k - _uNC + _u1]
                    m1b = K[k + _u1]
                    m2a = K[k - _u2 * _uNC + _u2]
                    m2b = K[k + _u2]
                    m3a = K[k - _u3 * _uNC + _u3]
                    m3b = K[k + _u3]
                    cj = K[k + _u(4)]
                    ej = K[k + _u(12)]
                    ga = K[k + _u(15)]
                    gb = K[k + _u(14)]
                    gc = K[k + _u(13)]
                    o = base + j * R
                    for jj in range(_uMB):
                        x = o + _oX + jj
                        r = m0 * S[x]
                        r += m1a * S[x - R]
                        r += m1b * S[x + R]
                        r += m2a * S[x - _u2 * R]
                        r += m2b * S[x + _u2 * R]
                        r += m3a * S[x - _u3 * R]
                        r += m3b * S[x + _u3 * R]
                        r = S[o + _oF + jj] - r
                        p = c1 * S[o + _oU + jj] + c2 * S[o + _oY + jj]
                        r = r - cj * p
                        z = o + _oZ + jj
                        S[z] = r * ej - ga * S[z + _u3 * R] - gb * S[z + _u2 * R] \
                            - gc * S[z + R]
                tk = t0 + (n0 + s + 1) * dt
                t1 = (tk + g * dt) - tstart
                for jj in range(MB):
                    S[fo + _u(jj)] = amp[c0 + jj] * np.sin(omega[c0 + jj] * t1)
                # ascending: solve 2 second sweep at i, next step's solve 1 at i - 3
                for i in range(lo, hi + _u3):
                    k = i * _uNC
                    e12 = K[k + _u(12)]
                    h1 = K[k + _u(16)]
                    h2 = K[k + _u(17)]
                    h3 = K[k + _u(18)]
                    o = base + i * R
                    for jj in range(_uMB):
                        u = o + _oU + jj
                        w2 = S[o + _oZ + jj] * e12 - h3 * S[u - _u3 * R] - h2 * S[u - _u2 * R] \
                            - h1 * S[u - R]
                        ui = S[u]
                        vi = S[o + _oV + jj]
                        w1 = S[o + _oY + jj]
                        v1 = b1 * (w1 - ui) - vi
                        p = c1 * ui + c2 * w1
                        vn = p + c3 * w2
                        an = c1 * vi + c2 * v1 + c3 * vn
                        S[u] = w2
                        S[o + _oV + jj] = vn
                        S[o + _oA + jj] = an
                        S[o + _oX + jj] = a1 * w2 + b2 * vn + an
                    _fwd1_row_m(K, S, base, i - _u3, b1)
                for r_ in range(nrec):
                    o = base + _u(rec[r_]) * R + _oU
                    for jj in range(MB):
                        out[s, r_, c0 + jj] = S[o + _u(jj)]
            for jj in range(MB):
                S[fo + _u(jj)] = 0.0


def _padded_band(ab: np.ndarray, bw: int = BW, pad: int = P) -> np.ndarray:
    """(bw + 1, n + 2 pad) copy of a lower band storage, zero in the padding and the tails."""
    b, n = ab.shape[0] - 1, ab.shape[1]
    out = np.zeros((bw + 1, n + 2 * pad))
    for k in range(b + 1):
        out[k, pad:pad + n - k] = ab[k, :n - k]
    return out


def _ll_rows(ab: np.ndarray, bw: int = BW, pad: int = P) -> np.ndarray:
    """Rows 5-11 of K (see the layout above) for ``A = L L^T``; shape (7, n + 2 P). For a
    half-bandwidth ``bw`` and padding ``pad``: (2 bw + 1, n + 2 pad), the same order."""
    lb = _padded_band(cholesky_banded(ab, lower=True), bw, pad)     # lb[k, i] = L[i+k, i]
    N = lb.shape[1]
    rows = np.zeros((2 * bw + 1, N))
    inner = slice(pad, N - pad)
    diag = lb[0, inner]
    rows[0, inner] = 1.0 / diag
    for k in range(1, bw + 1):
        rows[k, inner] = lb[k, pad - k:N - pad - k] / diag      # L[i, i-k] / L[i, i]
        rows[bw + k, inner] = lb[k, inner] / diag               # L[i+k, i] / L[i, i]
    return rows


def _ul_rows(ab: np.ndarray, bw: int = BW, pad: int = P) -> np.ndarray:
    """Rows 12-18 of K for ``A = U U^T`` with U upper: U = J L' J for the Cholesky factor L' of
    the reversed matrix J A J; shape (7, n + 2 P) (for ``bw, pad``: as :func:`_ll_rows`)."""
    b, n = ab.shape[0] - 1, ab.shape[1]
    rev = np.zeros_like(ab)
    for k in range(b + 1):
        rev[k, :n - k] = ab[k, :n - k][::-1]                # (J A J)[i+k, i]
    lr = cholesky_banded(rev, lower=True)                  # lr[k, i] = L'[i+k, i]
    # U[i, i+k] = L'[n-1-i, n-1-i-k] = lr[k, n-1-i-k]: reversing row k's first n-k entries
    # gives ub[k, i] = U[i, i+k], the upper band in the same "lower" layout as M's
    ub = np.zeros_like(lr)
    for k in range(b + 1):
        ub[k, :n - k] = lr[k, :n - k][::-1]
    ub = _padded_band(ub, bw, pad)                         # ub[k, i] = U[i, i+k]
    N = ub.shape[1]
    rows = np.zeros((2 * bw + 1, N))
    inner = slice(pad, N - pad)
    diag = ub[0, inner]
    rows[0, inner] = 1.0 / diag
    for k in range(1, bw + 1):
        rows[k, inner] = ub[k, inner] / diag                    # U[i, i+k] / U[i, i]
        rows[bw + k, inner] = ub[k, pad - k:N - pad - k] / diag  # U[i-k, i] / U[i, i]
    return rows


class CompiledBatheStepper(BatheStepper):
    """:class:`BatheStepper` whose steps run in one compiled kernel; the load must be a
    :class:`HarmonicPointLoad` (one case: scalars; m cases: (m,) arrays, state (n, m)).

    Same attributes (``u, v, a, dt_s, gamma, force, n_steps, n_solves, n_factorizations,
    system``, ``t_s``), methods and results as the plain stepper, to rounding. ``force`` may be
    replaced at any time by another HarmonicPointLoad of the same case shape; its amplitude,
    frequency, start time and dof are read at every :meth:`advance`. ``u, v, a`` are plain
    arrays: assigning or editing them between calls is honoured, and each call hands out new
    arrays (as the plain stepper does).

    The second effective matrix is factored as ``U U^T`` (the Cholesky factor of the matrix in
    reversed dof order) rather than ``L L^T``, so that the two solves sweep in opposite
    directions and fuse; each effective matrix is still factored once.
    """

    _force: HarmonicPointLoad     # the force setter admits no other load

    def __init__(self, system: DynamicSystem, dt_s: float, force: HarmonicPointLoad, *, u0=None,
                 v0=None, t0_s: float = 0.0, gamma: float = 0.5):
        refuse("CompiledBatheStepper", force, unsupported_reason(system, force))
        self._factor_forms = [_ll_rows, _ul_rows]   # BatheStepper factors A1, then A2
        super().__init__(system, dt_s, force, u0=u0, v0=v0, t0_s=t0_s, gamma=gamma)
        assert not self._factor_forms, "BatheStepper no longer factors A1 and A2 via _factor"
        n = system.n_dofs
        K = np.zeros((NC, n + 2 * P))
        K[0:BW + 1] = _padded_band(system.mass_band)
        K[4, P:P + n] = system.c_diag
        K[5:12] = self._chol[0]
        K[12:19] = self._chol[1]
        self._K = np.ascontiguousarray(K.T).ravel()

    def _factor(self, ab: np.ndarray):
        """Kernel rows of one effective matrix: A1 as L L^T, A2 as U U^T."""
        self.n_factorizations += 1
        return self._factor_forms.pop(0)(ab)

    def _kernel_coefficients(self) -> tuple[float, ...]:
        """(a1, b1, c1, c2, c3) of the kernels: a1 = b1^2, b1 = 2 / (gamma dt) of the
        trapezoidal sub-step; c1, c2, c3 of the Euler-backward one (:func:`bathe.substeps`)."""
        r1, r2 = self.rules
        return (r1.alpha ** 2, r1.alpha, r2.w0, r2.w1, r2.alpha)

    # -- the load -------------------------------------------------------------------------
    @property
    def force(self) -> HarmonicPointLoad:
        return self._force

    @force.setter
    def force(self, force: Load) -> None:
        if not isinstance(force, HarmonicPointLoad):
            raise TypeError(f"CompiledBatheStepper needs a HarmonicPointLoad, got "
                            f"{type(force).__name__}: use BatheStepper for other loads")
        self._load_params(force)
        self._force = force

    def _load_params(self, force: HarmonicPointLoad):
        """(dof, amplitude, omega, t_start) as the kernel takes them, checked against the state."""
        n = self.system.n_dofs
        if force.n_dofs != n:
            raise ValueError(f"force.n_dofs = {force.n_dofs} does not match the system's {n}")
        dof = int(force.dof)
        if not 0 <= dof < n:
            raise ValueError(f"force.dof = {force.dof!r} is not allowed: 0 <= dof < {n}")
        amp = np.asarray(force.amplitude_N, dtype=float)
        omega = np.asarray(force.omega_rad_s, dtype=float)
        shape = np.broadcast_shapes(amp.shape, omega.shape)
        if len(shape) > 1:
            raise ValueError(f"load of shape {shape}: one case (scalars) or m cases (m,) only")
        u = self.__dict__.get("u")
        if u is not None and shape != u.shape[1:]:
            raise ValueError(f"load of shape {shape} does not fit the state of shape {u.shape}")
        if shape:
            mp = -(-shape[0] // MB) * MB
            amp_p, omega_p = np.zeros(mp), np.zeros(mp)
            amp_p[:shape[0]] = np.broadcast_to(amp, shape)
            omega_p[:shape[0]] = np.broadcast_to(omega, shape)
            return dof, amp_p, omega_p, float(force.t_start_s)
        return dof, float(amp), float(omega), float(force.t_start_s)

    # -- stepping -------------------------------------------------------------------------
    def step(self) -> None:
        """Advance one step of ``dt_s``."""
        self.advance(1)

    def advance(self, n: int, record_dofs=None) -> np.ndarray | None:
        """Take ``n`` steps in one compiled call; with ``record_dofs`` return ``u[record_dofs]``
        after every step, shape ``(n,) + u[record_dofs].shape`` (as :meth:`BatheStepper.advance`).
        """
        n = int(n)
        if n < 0:
            raise ValueError(f"n = {n!r} is not allowed: >= 0")
        nd = self.system.n_dofs
        shape: tuple[int, ...] = self.u.shape
        if record_dofs is None:
            rec = np.zeros(0, dtype=np.int64)
        else:
            idx = np.arange(nd)[record_dofs]
            rec = np.ascontiguousarray(idx.ravel(), dtype=np.int64) + self._pad
        out = self._run(n, rec)
        self.n_steps += n
        self.n_solves += 2 * n
        if record_dofs is None:
            return None
        return np.ascontiguousarray(out).reshape((n,) + idx.shape + shape[1:])

    _pad = P    # padding rows of the kernel's state

    def _run(self, n: int, rec: np.ndarray) -> np.ndarray:
        """The kernel's ``n`` steps from ``u, v, a`` (set to the new state), recording the padded
        rows ``rec``: ``(n, rec.size)`` or, m cases, ``(n, rec.size, m)``."""
        nd = self.system.n_dofs
        N = nd + 2 * P
        shape: tuple[int, ...] = self.u.shape
        if COMPILE_SECONDS is None and not _warming:
            warmup()
        dof, amp, omega, tstart = self._load_params(self._force)
        args = (n, int(self.n_steps), float(self._t0_s), float(self.dt_s), float(self.gamma),
                *self._kernel_coefficients(), self._K)
        if len(shape) == 1:
            S = np.zeros((N, NF))
            S[P:P + nd, _U], S[P:P + nd, _V], S[P:P + nd, _A] = self.u, self.v, self.a
            out = np.empty((n, rec.size))
            _advance_1(*args, S.reshape(-1), dof, amp, omega, tstart, rec, out)
            self.u, self.v = S[P:P + nd, _U].copy(), S[P:P + nd, _V].copy()
            if n:
                self.a = S[P:P + nd, _A].copy()
            return out
        m = shape[1]
        nb = amp.size // MB
        S = np.zeros((nb, N, NF, MB))
        for f, x in ((_U, self.u), (_V, self.v), (_A, self.a)):
            xp = np.zeros((nd, nb * MB))
            xp[:, :m] = x
            S[:, P:P + nd, f, :] = xp.reshape(nd, nb, MB).transpose(1, 0, 2)
        out = np.empty((n, rec.size, nb * MB))
        _advance_m(*args, S.reshape(-1), N, dof, amp, omega, tstart, rec, out)

        def field(f):
            return np.ascontiguousarray(
                S[:, P:P + nd, f, :].transpose(1, 0, 2).reshape(nd, nb * MB)[:, :m])
        self.u, self.v = field(_U), field(_V)
        if n:
            self.a = field(_A)
        return out[:, :, :m]


def warmup() -> float:
    """Compile (or load from the on-disk cache) both kernels; seconds taken the first time.

    Later calls return the first call's figure. Raises RuntimeError when unavailable.
    """
    global COMPILE_SECONDS
    if COMPILE_SECONDS is not None:
        return COMPILE_SECONDS
    if not AVAILABLE:
        raise RuntimeError(f"compiled stepper unavailable: {REASON}")
    global _warming
    start = time.perf_counter()
    _warming = True
    try:
        with _slp_vectorize():
            _warmup_calls()
    finally:
        _warming = False
    COMPILE_SECONDS = time.perf_counter() - start
    return COMPILE_SECONDS


@contextlib.contextmanager
def _slp_vectorize():
    """numba's LLVM pipeline runs without SLP vectorisation by default; the batched kernel's
    fully unrolled column loops need it. Enabled only while these kernels compile (numba reads
    the setting per module); it changes no arithmetic (no reassociation: only "contract")."""
    assert numba is not None, "only compiled where jit.AVAILABLE"
    old = numba.config.SLP_VECTORIZE
    numba.config.SLP_VECTORIZE = 1
    try:
        yield
    finally:
        numba.config.SLP_VECTORIZE = old


def _warmup_calls() -> None:
    n = 4
    ab = np.zeros((BW + 1, n))
    ab[0] = 2.0
    ab[1, :n - 1] = -0.5
    system = DynamicSystem.with_diagonal_damping(ab, ab * 10.0, np.ones(n))
    CompiledBatheStepper(system, 1e-3, HarmonicPointLoad(n, 1, 1.0, 10.0)).advance(2, 1)
    CompiledBatheStepper(system, 1e-3, HarmonicPointLoad(n, 1, np.ones(2), [10.0, 20.0])
                         ).advance(2, 1)
