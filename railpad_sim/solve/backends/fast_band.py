"""A compiled Bathe stepper for linear systems of any half-bandwidth with banded damping.

:class:`BandBatheStepper` is a :class:`railpad_sim.solve.bathe.BatheStepper` (same constructor,
attributes, counters, consistent acceleration and step formulas) for a *linear* system under a
:class:`~railpad_sim.solve.loads.HarmonicPointLoad`, whose ``n`` steps run in one compiled kernel.
It is the fast path of the cases the fused kernel of :mod:`railpad_sim.solve.backends.fast` does not
take: a half-bandwidth above 3 (the ballasted track's interleaved sleepers: 4) or a damping that is
not diagonal (the ballasted track's pads between rail and sleeper, the absorbing ends' 2 x 2 end
dashpots). One case (state ``(n,)``) or m cases (``(n, m)``, m loads) alike.

Each sub-step is the specification's: ``bv, ba`` from the step's start (and the first sub-step's
end), ``rhs = f - M (alpha bv + ba) - C bv``, the Cholesky solve with the factor of
``alpha^2 M + alpha C + K`` (factored once, as BatheStepper does), ``v = alpha u + bv``,
``a = alpha v + ba``. Two passes per sub-step: an ascending one (``bv, ba``, the matvecs, lagging
the half-bandwidth behind, and the forward substitution) and a descending one (back
substitution and the updates). Results agree with BatheStepper to rounding (the triangular
solves multiply by reciprocal diagonals; sums in another order).

numba is optional (:mod:`railpad_sim.solve.backends.jit`): without it :func:`unsupported_reason`
says so and :func:`railpad_sim.solve.stepper.make_stepper` hands out the plain stepper.
"""
from __future__ import annotations

import numpy as np

from railpad_sim.solve.backends.jit import AVAILABLE, REASON, jit
from railpad_sim.solve.bathe import BatheStepper
from railpad_sim.solve.loads import HarmonicPointLoad
from railpad_sim.solve.system import DynamicSystem

#: widest half-bandwidth the kernel takes (the padding of the row arrays)
MAX_BW = 8
P = MAX_BW
#: cases per block of the batched kernel
MB = 8


def unsupported_reason(system: DynamicSystem, force) -> str | None:
    """Why this stepper cannot take the system and load, or None if it can."""
    if not AVAILABLE:
        return REASON
    if not isinstance(force, HarmonicPointLoad):
        return f"the load is a {type(force).__name__}, not a HarmonicPointLoad"
    if not system.linear or system.attached is not None:
        return "the system is not linear (internal force or attached bodies)"
    if system.bandwidth > MAX_BW:
        return f"half-bandwidth {system.bandwidth} > {MAX_BW}"
    if len(np.broadcast_shapes(np.shape(force.amplitude_N), np.shape(force.omega_rad_s))) > 1:
        return "the load's amplitude and frequency have more than one dimension"
    return None


if AVAILABLE:

    _u = np.uint64
    _u0, _u1, _uMB = _u(0), _u(1), _u(MB)

    @jit()
    def _substep(b, alpha, w0, wd0, w1, Mr, Cr, Lr, invd, u0, v0, a0, u1, v1, f,
                 u, v, a, bv, ba, X, z):  # pragma: no cover - compiled
        """One sub-step of one case on padded arrays (entries P .. N - P hold the dofs; the
        row arrays Mr, Cr, Lr are flat, b + 1 entries a row). Indices are unsigned (numba
        guards signed ones against wrap-around, which costs and stops vectorisation)."""
        N = _u(u.shape[0])
        lo, hi = _u(P), N - _u(P)
        bu = _u(b)
        w = bu + _u1
        for i in range(lo, min(lo + bu, hi)):
            bvi = w0 * u0[i] + wd0 * v0[i] + w1 * u1[i]
            bai = w0 * v0[i] + wd0 * a0[i] + w1 * v1[i]
            bv[i] = bvi
            ba[i] = bai
            X[i] = alpha * bvi + bai
        for i in range(lo, hi):
            ia = i + bu
            if ia < hi:
                bvi = w0 * u0[ia] + wd0 * v0[ia] + w1 * u1[ia]
                bai = w0 * v0[ia] + wd0 * a0[ia] + w1 * v1[ia]
                bv[ia] = bvi
                ba[ia] = bai
                X[ia] = alpha * bvi + bai
            # four independent partial sums for the matvecs (they do not wait on the
            # recurrence), then the substitution, its newest term (z[i - 1]) last: the
            # row-to-row dependency is one multiply-add and one multiply
            o = i * w
            m_up = Mr[o] * X[i]
            c_up = Cr[o] * bv[i]
            m_lo = 0.0
            c_lo = 0.0
            for k in range(_u1, w):
                ok = (i - k) * w + k
                m_up += Mr[o + k] * X[i + k]
                m_lo += Mr[ok] * X[i - k]
                c_up += Cr[o + k] * bv[i + k]
                c_lo += Cr[ok] * bv[i - k]
            r = f[i] - ((m_up + m_lo) + (c_up + c_lo))
            for t in range(_u0, bu):
                kb = bu - t
                r -= Lr[(i - kb) * w + kb] * z[i - kb]
            z[i] = r * invd[i]
        for t in range(_u0, hi - lo):
            ib = hi - _u1 - t
            ob = ib * w
            r = z[ib]
            for s in range(_u0, bu):
                kb = bu - s
                r -= Lr[ob + kb] * u[ib + kb]
            ui = r * invd[ib]
            u[ib] = ui
            vi = alpha * ui + bv[ib]
            v[ib] = vi
            a[ib] = alpha * vi + ba[ib]

    @jit()
    def _advance(nsteps, n0, t0, dt, g, b, rules, Mr, Cr, L1, d1, L2, d2, S, dof, amp, omega,
                 static, tstart, rec, out):  # pragma: no cover - compiled
        """``nsteps`` Bathe steps of the m cases (columns of S's last axis) in place on the
        padded state ``S`` (3, m, N): u, v, a; ``out[s, r, j] = u[j, rec[r]]``."""
        r1a, r1w0, r1wd0, r1w1, r2a, r2w0, r2wd0, r2w1 = rules
        N = S.shape[2]
        u, v, a = np.empty(N), np.empty(N), np.empty(N)
        u1, v1, a1 = np.zeros(N), np.zeros(N), np.zeros(N)
        f, bv, ba, X, z = np.zeros(N), np.zeros(N), np.zeros(N), np.zeros(N), np.zeros(N)
        for j in range(S.shape[1]):
            u[:] = S[0, j]
            v[:] = S[1, j]
            a[:] = S[2, j]
            f[:] = 0.0
            for s in range(nsteps):
                tk = t0 + (n0 + s) * dt
                f[dof] = static + amp[j] * np.sin(omega[j] * ((tk + g * dt) - tstart))
                _substep(b, r1a, r1w0, r1wd0, r1w1, Mr, Cr, L1, d1, u, v, a, u, v, f,
                         u1, v1, a1, bv, ba, X, z)
                f[dof] = static + amp[j] * np.sin(omega[j] * ((tk + dt) - tstart))
                # the second sub-step overwrites u, v, a in its descending pass, after its
                # ascending pass has read all of them (into bv, ba)
                _substep(b, r2a, r2w0, r2wd0, r2w1, Mr, Cr, L2, d2, u, v, a, u1, v1, f,
                         u, v, a, bv, ba, X, z)
                for r in range(rec.shape[0]):
                    out[s, r, j] = u[rec[r]]
            S[0, j] = u
            S[1, j] = v
            S[2, j] = a


    @jit()
    def _substep_m(b, alpha, w0, wd0, w1, Mr, Cr, Lr, invd, u0, v0, a0, u1, v1, f,
                   u, v, a, bv, ba, X, z, acc):  # pragma: no cover - compiled
        """:func:`_substep` for a block of MB cases: flat (N * MB) arrays, entry i * MB + j
        for dof row i and case j; the case loops are innermost and vectorise, so the
        substitutions' row-to-row latency is spread over MB cases."""
        N = _u(u.shape[0]) // _uMB
        lo, hi = _u(P), N - _u(P)
        bu = _u(b)
        w = bu + _u1
        for i in range(lo, min(lo + bu, hi)):
            for j in range(_u0, _uMB):
                q = i * _uMB + j
                bvi = w0 * u0[q] + wd0 * v0[q] + w1 * u1[q]
                bai = w0 * v0[q] + wd0 * a0[q] + w1 * v1[q]
                bv[q] = bvi
                ba[q] = bai
                X[q] = alpha * bvi + bai
        for i in range(lo, hi):
            ia = i + bu
            if ia < hi:
                for j in range(_u0, _uMB):
                    q = ia * _uMB + j
                    bvi = w0 * u0[q] + wd0 * v0[q] + w1 * u1[q]
                    bai = w0 * v0[q] + wd0 * a0[q] + w1 * v1[q]
                    bv[q] = bvi
                    ba[q] = bai
                    X[q] = alpha * bvi + bai
            o = i * w
            d = invd[i]
            q0 = i * _uMB
            # the case loops innermost (contiguous, vectorised); acc holds the row's sums
            for j in range(_u0, _uMB):
                acc[j] = f[q0 + j] - (Mr[o] * X[q0 + j] + Cr[o] * bv[q0 + j])
            for k in range(_u1, w):
                ok = (i - k) * w + k
                mu, ml, cu, cl = Mr[o + k], Mr[ok], Cr[o + k], Cr[ok]
                qu, ql = q0 + k * _uMB, q0 - k * _uMB
                for j in range(_u0, _uMB):
                    acc[j] -= (mu * X[qu + j] + ml * X[ql + j]) + (cu * bv[qu + j]
                                                                  + cl * bv[ql + j])
            for t in range(_u0, bu):
                kb = bu - t
                lk = Lr[(i - kb) * w + kb]
                ql = q0 - kb * _uMB
                for j in range(_u0, _uMB):
                    acc[j] -= lk * z[ql + j]
            for j in range(_u0, _uMB):
                z[q0 + j] = acc[j] * d
        for t in range(_u0, hi - lo):
            ib = hi - _u1 - t
            ob = ib * w
            d = invd[ib]
            q0 = ib * _uMB
            for j in range(_u0, _uMB):
                acc[j] = z[q0 + j]
            for s in range(_u0, bu):
                kb = bu - s
                lk = Lr[ob + kb]
                qu = q0 + kb * _uMB
                for j in range(_u0, _uMB):
                    acc[j] -= lk * u[qu + j]
            for j in range(_u0, _uMB):
                q = q0 + j
                ui = acc[j] * d
                u[q] = ui
                vi = alpha * ui + bv[q]
                v[q] = vi
                a[q] = alpha * vi + ba[q]

    @jit()
    def _advance_m(nsteps, n0, t0, dt, g, b, rules, Mr, Cr, L1, d1, L2, d2, S, dof, amp,
                   omega, static, tstart, rec, out):  # pragma: no cover - compiled
        """:func:`_advance` for blocks of MB cases: ``S`` (3, blocks, N * MB), ``amp``,
        ``omega`` (blocks * MB,); ``out[s, r, c]`` for case c."""
        r1a, r1w0, r1wd0, r1w1, r2a, r2w0, r2wd0, r2w1 = rules
        NM = S.shape[2]
        u1, v1, a1 = np.zeros(NM), np.zeros(NM), np.zeros(NM)
        f, bv, ba, X, z = np.zeros(NM), np.zeros(NM), np.zeros(NM), np.zeros(NM), np.zeros(NM)
        acc = np.zeros(MB)
        for blk in range(S.shape[1]):
            u, v, a = S[0, blk].copy(), S[1, blk].copy(), S[2, blk].copy()
            f[:] = 0.0
            for s in range(nsteps):
                tk = t0 + (n0 + s) * dt
                for j in range(MB):
                    c = blk * MB + j
                    f[dof * MB + j] = static + amp[c] * np.sin(omega[c] * ((tk + g * dt)
                                                                            - tstart))
                _substep_m(b, r1a, r1w0, r1wd0, r1w1, Mr, Cr, L1, d1, u, v, a, u, v, f,
                           u1, v1, a1, bv, ba, X, z, acc)
                for j in range(MB):
                    c = blk * MB + j
                    f[dof * MB + j] = static + amp[c] * np.sin(omega[c] * ((tk + dt) - tstart))
                _substep_m(b, r2a, r2w0, r2wd0, r2w1, Mr, Cr, L2, d2, u, v, a, u1, v1, f,
                           u, v, a, bv, ba, X, z, acc)
                for r in range(rec.shape[0]):
                    for j in range(MB):
                        out[s, r, blk * MB + j] = u[rec[r] * MB + j]
            S[0, blk] = u
            S[1, blk] = v
            S[2, blk] = a


def _rows(ab: np.ndarray, b: int, n: int) -> np.ndarray:
    """Lower band (<= b + 1, n) as padded rows (n + 2P, b + 1): row P + i holds
    ``A[i + k, i]``, k = 0..b."""
    out = np.zeros((n + 2 * P, b + 1))
    out[P:P + n, :ab.shape[0]] = ab.T
    return out.ravel()


class BandBatheStepper(BatheStepper):
    """:class:`BatheStepper` for linear systems under a :class:`HarmonicPointLoad`, its steps
    in one compiled kernel (any half-bandwidth up to :data:`MAX_BW`, banded damping). Same
    attributes, counters and results as the plain stepper, to rounding; ``u, v, a`` are plain
    arrays (assigning them between calls is honoured); ``force`` may be replaced by another
    HarmonicPointLoad of the same case shape."""

    def __init__(self, system: DynamicSystem, dt_s: float, force: HarmonicPointLoad, *, u0=None,
                 v0=None, t0_s: float = 0.0, gamma: float = 0.5, **_newton_settings):
        reason = unsupported_reason(system, force)
        if reason:
            raise ValueError(f"BandBatheStepper cannot run this case: {reason}")
        super().__init__(system, dt_s, force, u0=u0, v0=v0, t0_s=t0_s, gamma=gamma)
        n, b = system.n_dofs, system.bandwidth
        self._b = b
        self._Mr = _rows(system.mass_band, b, n)
        self._Cr = _rows(system.damping_band, b, n)
        self._L = []
        for chol, _lower in self._chol:
            Lr = _rows(chol, b, n)
            d = np.zeros(n + 2 * P)
            d[P:P + n] = 1.0 / chol[0]
            self._L.append((Lr, d))
        r1, r2 = self.rules
        self._rules = np.array([r1.alpha, r1.w0, r1.wd0, r1.w1, r2.alpha, r2.w0, r2.wd0, r2.w1])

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
        force = self.force
        if not isinstance(force, HarmonicPointLoad):
            raise TypeError(f"BandBatheStepper needs a HarmonicPointLoad, got "
                            f"{type(force).__name__}: use BatheStepper for other loads")
        nd = self.system.n_dofs
        shape = self.u.shape
        m = shape[1] if len(shape) > 1 else 1
        amp = np.broadcast_to(np.asarray(force.amplitude_N, dtype=float), shape[1:]).reshape(-1)
        omega = np.broadcast_to(np.asarray(force.omega_rad_s, dtype=float),
                                shape[1:]).reshape(-1)
        if amp.size != m or force.n_dofs != nd or not 0 <= int(force.dof) < nd:
            raise ValueError(f"the load (dof {force.dof}, {force.n_dofs} dofs, shape "
                             f"{np.shape(force.amplitude_N)}) does not fit the state {shape}")
        idx = np.arange(nd)[record_dofs] if record_dofs is not None else np.zeros(0, int)
        rec = np.ascontiguousarray(np.ravel(idx), dtype=np.int64) + P
        (L1, d1), (L2, d2) = self._L
        N = nd + 2 * P
        args = (n, int(self.n_steps), float(self._t0_s), float(self.dt_s), float(self.gamma),
                self._b, self._rules, self._Mr, self._Cr, L1, d1, L2, d2)
        load = (int(force.dof) + P,)
        if len(shape) == 1:
            S = np.zeros((3, 1, N))
            for k, x in enumerate((self.u, self.v, self.a)):
                S[k, 0, P:P + nd] = x
            out = np.empty((n, rec.size, 1))
            _advance(*args, S, *load, amp, omega, float(force.static_N),
                     float(force.t_start_s), rec, out)
            self.u, self.v, self.a = (S[k, 0, P:P + nd].copy() for k in range(3))
        else:
            nb = -(-m // MB)
            S = np.zeros((3, nb, N, MB))
            for k, x in enumerate((self.u, self.v, self.a)):
                xp = np.zeros((nd, nb * MB))
                xp[:, :m] = x
                S[k, :, P:P + nd, :] = xp.reshape(nd, nb, MB).transpose(1, 0, 2)
            ap, op = np.zeros(nb * MB), np.zeros(nb * MB)
            ap[:m], op[:m] = amp, omega
            out = np.empty((n, rec.size, nb * MB))
            _advance_m(*args, S.reshape(3, nb, N * MB), *load, ap, op,
                       float(force.static_N), float(force.t_start_s), rec, out)
            self.u, self.v, self.a = (np.ascontiguousarray(
                S[k, :, P:P + nd, :].transpose(1, 0, 2).reshape(nd, nb * MB)[:, :m])
                for k in range(3))
            out = out[:, :, :m]
        self.n_steps += n
        self.n_solves += 2 * n
        if record_dofs is None:
            return None
        return np.ascontiguousarray(out).reshape((n,) + np.shape(idx) + shape[1:])
