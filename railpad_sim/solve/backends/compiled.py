"""A compiled (numba) Bathe stepper for band systems of any half-bandwidth, linear or with pads.

:class:`CompiledBandStepper` is a :class:`railpad_sim.solve.bathe.BatheStepper` (same constructor,
attributes, counters and errors) whose :meth:`~CompiledBandStepper.advance` runs all its steps in
one compiled kernel, :func:`_advance`. The kernel carries out the specification's algorithm exactly:
the same sub-step rules (:func:`railpad_sim.solve.bathe.substeps`), the same right-hand sides, and
for a nonlinear system the same modified Newton iteration (the pad-local residual identity of
:mod:`railpad_sim.solve.bathe`: no product with A inside the iteration), the same refactor decisions
(:data:`railpad_sim.solve.bathe.REFACTOR_RATIO`) and the same convergence test. Results agree with
:class:`BatheStepper` to rounding (~1e-13 relative): the effective matrices are factored as ``L D
L^T`` (unit L, reciprocal pivots) rather than LAPACK's ``L L^T``, and multiply-adds may be fused.

What it runs (:func:`unsupported_reason` says why not otherwise):

- a system of any half-bandwidth (M, C, K bands of their own widths), one case (an (n,) state);
- no internal force, or ones the kernel has a law for: :class:`~railpad_sim.model.pad_dynamics.
  NonlinearPads`, every pad with its own law (a per-pad parameter table, :func:`_pack_sls`),
  and a hanging sleeper's :class:`~railpad_sim.model.hanging.BallastGaps` as entries of the same
  table (:func:`_pack_gaps`), held together as :class:`~railpad_sim.solve.system.InternalForces`.
  Another pad-like law (a force on ``x = u[top] - u[bottom]`` with per-pad state) is added
  to :func:`_pads_trial` and the kernel's commit plus an entry of :data:`_PACKERS`;
- loads the kernel evaluates itself, at both sub-step times of every step from the step index:
  a :class:`~railpad_sim.solve.loads.HarmonicPointLoad` (scalar amplitude and frequency, any
  ``static_N``), a :class:`~railpad_sim.solve.loads.PointLoad` whose time function is a
  :class:`~railpad_sim.solve.loads.Harmonic`, :class:`~railpad_sim.solve.loads.Step` or
  :class:`~railpad_sim.solve.loads.Ramp` (scalar), a
  :class:`~railpad_sim.solve.loads.ConstantLoad`, and
  :class:`~railpad_sim.solve.loads.SumLoad` s of these; prescribed moving wheel forces
  (:class:`~railpad_sim.solve.moving.MovingForces`), their rows tabulated at both sub-step times of
  every step before the kernel runs;
- no attached bodies, or wheels on Hertz springs (:class:`~railpad_sim.solve.wheels.HertzWheels`,
  any number, any roughness): the same condensation as the specification
  (:mod:`railpad_sim.solve.bathe`), the wheel's scalar equation solved by the same Newton
  iteration (:func:`_wheels_trial`), the rows ``N'`` and tangents of each factor kept beside it.
  The wheels' geometry (rows, roughness, rail offset) depends on time only:
  :meth:`HertzWheels.table <railpad_sim.solve.wheels.HertzWheels.table>` tabulates it for
  :data:`WHEEL_TABLE_STEPS` steps at a time, by the same formulas the specification evaluates
  per sub-step. A vehicle above the wheels (:class:`~railpad_sim.solve.vehicle_wheels.
  VehicleWheels`, a HertzWheels subclass) adds its state ``q, q', q'', q_mid, q'_mid`` and, per
  sub-step rule, ``A^-1``, ``A^-1 P^T``, S and ``S^-1`` (made once per run from the rules):
  :func:`_vehicle_trial` condenses it onto the wheelsets and solves the coupled contacts as the
  specification does (its scalar start, its Newton with the line search, the same tangent);
  ``A^-1`` replaces the specification's Cholesky solve (rounding: tested within 1e-9 of each
  output's range).

Kernel layout: every band is held row-wise, ``B[P + j, k] = A[j, j - k]`` (``0 <= k <= bw_B``),
with ``P = bw`` rows of zeros before and after (vectors likewise padded), so that matvecs,
factorisations and sweeps run over rows ``P .. P + n - 1`` without tests at the ends. The
factor of an effective matrix is ``Lf[P + j, 0] = 1 / D[j]``, ``Lf[P + j, k] = L[j, j - k]``.
Ground pads (``bottom = -1``) point at row 0 of the padding (always zero) for their local
coordinate.

Where the time goes, and what keeps it down (200 bays, P0 = 100 kN, P1 = 10 kN at 500 Hz: per
sub-step 1.11 iterations and 0.11 refactorisations, as the specification decides; with P1 = 1 N
or a wheel passing, one iteration and almost no refactorisations; then about half the step is
the four sweeps, a quarter the pads' trials, two a sub-step):

- the sweeps are chains of dependent multiply-adds, one row after the other: for half-bandwidth
  3 (the Euler-Bernoulli track) the last three rows' pivots, factor entries, ``y`` and the mass
  matvec's ``X`` stay in registers (``if bw == 3`` branches, the general recurrences the
  fallback; same operations in the same order); a refactorisation is folded into the forward
  sweep of the iteration that needs it;
- the pads' trial (:func:`_pads_trial`) runs over all pads in loops LLVM vectorises: the kernel
  divides with numpy's error model (no zero test per division) and the damping law's power is
  taken only above :data:`~railpad_sim.model.pad_dynamics.DAMPING_BETA_MIN` (the spec's own rule),
  over a list of those pads when they are few;
- pads on rows of their own (every track model: a rail node and its own sleeper or the ground)
  store ``B^T r`` into the sweep's right-hand side instead of summing it and clearing it after
  each sweep, and the residual ``max |B^T r|`` is ``max |r|``, taken in the loop that makes
  ``r``, but for the pads on the wheels' rows, whose ``B^T r`` is written on those rows only;
- ``v``, ``a`` and the next sub-step's ``bv``, ``ba``, ``X`` are made in the back sweep
  (:func:`_back`, in two copies: the step start's rows are read after the first
  sub-step only), from each iterate (into spare arrays, swapped in when it converges: most
  sub-steps converge at the first iterate), not in a pass of their own; the first forward
  sweep's mass matvec keeps the entries of M it will need again in registers, and the later
  iterations (rare) make the right-hand side again rather than every first one storing it;
- functions inlined into a row loop take scalars only (an array argument costs reference counts
  on every row).

numba is optional, with the availability of :mod:`railpad_sim.solve.backends.jit`
(:data:`AVAILABLE`, :data:`REASON`: numba importable, neither ``RAILPAD_SIM_NO_JIT`` nor
``NUMBA_DISABLE_JIT`` set). :func:`warmup` compiles or loads the kernel from numba's on-disk cache
(``cache=True``).
"""
from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from railpad_sim.model.hanging import BallastGaps
from railpad_sim.model.pad import PadLaw
from railpad_sim.model.pad_dynamics import DAMPING_BETA_MIN, NonlinearPads
from railpad_sim.solve.backends.jit import AVAILABLE, REASON, jit
from railpad_sim.solve.bathe import (
    REFACTOR_RATIO,
    BatheStepper,
    StepConvergenceError,
    recorded_rows,
)
from railpad_sim.solve.loads import (
    ConstantLoad,
    Harmonic,
    HarmonicPointLoad,
    PointLoad,
    Ramp,
    Step,
    SumLoad,
)
from railpad_sim.solve.moving import MovingForces
from railpad_sim.solve.system import DynamicSystem, InternalForces
from railpad_sim.solve.vehicle_wheels import VehicleWheels
from railpad_sim.solve.wheels import HertzWheels

#: load term kinds: HarmonicPointLoad, Harmonic, Step, Ramp
_K_HPL, _K_HARM, _K_STEP, _K_RAMP = 0, 1, 2, 3
#: kernel status codes
_OK, _NOT_CONVERGED, _NOT_POSITIVE_DEFINITE = 0, 1, 2

COMPILE_SECONDS: float | None = None  # set by warmup()
#: steps of wheel geometry (rows, roughness, moving forces) tabulated at once
WHEEL_TABLE_STEPS = 2048


# -- what the kernel takes ---------------------------------------------------------------------
def _load_terms(force, n: int):
    """(dof, kind, params) rows of the kernel's load table, or a str saying why not."""
    parts = [force]
    terms = []
    while parts:
        p = parts.pop(0)
        if isinstance(p, SumLoad):
            parts[:0] = p.parts
            continue
        if isinstance(p, ConstantLoad):     # the constant part: :func:`_constant_part`
            if p.f.shape != (n,):
                return f"a constant load part has shape {p.f.shape}, the system ({n},)"
            continue
        if isinstance(p, MovingForces):     # tabulated per sub-step: :meth:`_moving_table`
            if p.n_dofs != n:
                return f"a moving-force part has n_dofs = {p.n_dofs}, the system {n}"
            continue
        g = getattr(p, "g", None)
        values: tuple[Any, ...]
        if isinstance(p, HarmonicPointLoad):
            values = (p.amplitude_N, p.omega_rad_s)
        elif isinstance(p, PointLoad) and isinstance(g, Harmonic):
            values = (g.amplitude_N, g.omega_rad_s)
        elif isinstance(p, PointLoad) and isinstance(g, (Step, Ramp)):
            values = ()
        else:
            what = type(p).__name__ + (f" of a {type(g).__name__}" if g is not None else "")
            return f"the load has a part the kernel cannot evaluate ({what})"
        if any(np.ndim(v) for v in values):
            return "the load has more than one case (array amplitude or frequency)"
        if isinstance(p, HarmonicPointLoad):
            row = (_K_HPL, (p.static_N, float(p.amplitude_N), float(p.omega_rad_s), p.t_start_s))
        elif isinstance(g, Harmonic):
            row = (_K_HARM, (float(g.amplitude_N), float(g.omega_rad_s), 0.0, 0.0))
        elif isinstance(g, Step):
            row = (_K_STEP, (g.value_N, g.t_start_s, 0.0, 0.0))
        else:
            assert isinstance(g, Ramp)      # the only case left by the checks above
            row = (_K_RAMP, (g.value_N, g.duration_s, g.t_start_s, 0.0))
        if p.n_dofs != n:
            return f"a load part has n_dofs = {p.n_dofs}, the system {n}"
        if not 0 <= int(p.dof) < n:
            return f"a load part's dof = {p.dof!r} is not allowed: 0 <= dof < {n}"
        terms.append((int(p.dof),) + row)
    return terms


def _constant_part(force, n: int) -> np.ndarray:
    """The sum (N) of the load's :class:`~railpad_sim.solve.loads.ConstantLoad` parts, in order."""
    parts, out = [force], np.zeros(n)
    while parts:
        p = parts.pop(0)
        if isinstance(p, SumLoad):
            parts[:0] = p.parts
        elif isinstance(p, ConstantLoad):
            out = out + p.f
        elif isinstance(p, MovingForces) and p.offset is not None:
            out = out - p.offset
    return out


def _moving_parts(force) -> list:
    """The load's :class:`~railpad_sim.solve.moving.MovingForces` parts."""
    parts, out = [force], []
    while parts:
        p = parts.pop(0)
        if isinstance(p, SumLoad):
            parts[:0] = p.parts
        elif isinstance(p, MovingForces):
            out.append(p)
    return out


#: rows of the kernel's per-pad parameter table (``prm[row, pad]``, SI units): the law's
#: coefficients, clip preload, damping c0, r, p_c, gamma, and 1 / p_c
PAD_PARAMETERS = ("a1_kN_per_mm", "a3_kN_per_mm3", "a5_kN_per_mm5", "a7_kN_per_mm7",
                  "clip_preload_N", "damping_c0_N_s_per_m", "damping_exponent_r",
                  "damping_reference_preload_N", "dynamic_factor_gamma")


#: rows after PAD_PARAMETERS: 1 / p_c, the offset x0 (m) the law acts from (``x - x0``), and
#: 1.0 for a pad (0.0: another contact, e.g. a sleeper's gap: kept out of the pads' counters)
_INV_PC, _X0, _IS_PAD = 9, 10, 11
_ROWS = 12


def _pack_sls(pads: NonlinearPads) -> tuple[float | None, np.ndarray]:
    """Kernel parameters of :class:`NonlinearPads`: ``1 / tau`` (1/s) and the per-pad table
    (:data:`PAD_PARAMETERS` rows, then ``1 / p_c``, ``x0 = 0``, pad flag 1; one column per pad,
    each pad its own law: a :class:`~railpad_sim.model.pad.PadLaw` for all, or a
    :class:`~railpad_sim.model.pad.PadLaws`)."""
    k = pads.top.size
    prm = np.zeros((_ROWS, k))
    for i, name in enumerate(PAD_PARAMETERS):
        prm[i] = np.broadcast_to(np.asarray(getattr(pads.law, name), dtype=float), (k,))
    prm[_INV_PC] = 1.0 / prm[7]
    prm[_IS_PAD] = 1.0
    return float(pads.inv_tau), np.ascontiguousarray(prm)


def _pack_gaps(gaps: BallastGaps) -> tuple[float | None, np.ndarray]:
    """:class:`~railpad_sim.model.hanging.BallastGaps` as entries of the same table: the linear law
    ``a1 = k_b`` from ``x0 = gap``, no clip preload, gamma 1 (no relaxation), damping
    ``c0 = c_b`` (``p_c`` so large that the power term never acts), no tension: exactly
    ``max(k_b (x - g) + c_b x', 0)``."""
    k = gaps.top.size
    prm = np.zeros((_ROWS, k))
    prm[0] = gaps.k / 1e6           # kN/mm
    prm[5] = gaps.c
    prm[6] = 1.0
    prm[7] = 1e300
    prm[8] = 1.0
    prm[_INV_PC] = 1e-300
    prm[_X0] = gaps.g
    return None, np.ascontiguousarray(prm)


#: internal-force class -> parameter packer (1 / tau or None, per-entry table)
_PACKERS: dict[type, Callable[[Any], tuple[float | None, np.ndarray]]] = {
    NonlinearPads: _pack_sls, BallastGaps: _pack_gaps}


def _parts(F) -> tuple:
    return () if F is None else F.parts if isinstance(F, InternalForces) else (F,)


def unsupported_reason(system: DynamicSystem, force) -> str | None:
    """Why :class:`CompiledBandStepper` cannot take this system and load, or None if it can."""
    if not AVAILABLE:
        return REASON
    W = getattr(system, "attached", None)
    if W is not None and type(W) not in (HertzWheels, VehicleWheels):
        return f"the attached bodies are {type(W).__name__}, which the kernel does not step"
    for F in _parts(system.internal):
        if type(F) not in _PACKERS:
            return (f"the internal force is a {type(F).__name__}, which the kernel has no law "
                    "for")
    kinds = [type(F) for F in _parts(system.internal)]
    if any(kinds.count(t) > 1 for t in kinds):
        return "the internal forces hold two parts of one kind"
    terms = _load_terms(force, system.n_dofs)
    return terms if isinstance(terms, str) else None


def _pads(system: DynamicSystem) -> NonlinearPads | None:
    """The system's pads (fenced by :func:`unsupported_reason`), None without."""
    for F in _parts(system.internal):
        if isinstance(F, NonlinearPads):
            return F
    return None


def _gaps(system: DynamicSystem) -> BallastGaps | None:
    for F in _parts(system.internal):
        if isinstance(F, BallastGaps):
            return F
    return None


def _wheels(system: DynamicSystem) -> HertzWheels | None:
    """The system's attached bodies as the kernel's wheels (fenced by
    :func:`unsupported_reason`)."""
    W = system.attached
    assert W is None or isinstance(W, HertzWheels), type(W).__name__
    return W


def supports(system: DynamicSystem, force) -> bool:
    """True if :class:`CompiledBandStepper` runs this system and load."""
    return unsupported_reason(system, force) is None


def _rows(ab: np.ndarray, n: int, P: int) -> np.ndarray:
    """Row-wise padded copy ``B[P + j, k] = A[j, j - k]`` of a lower band storage ``ab``."""
    bw = ab.shape[0] - 1
    out = np.zeros((n + 2 * P, bw + 1))
    for k in range(bw + 1):
        out[P + k:P + n, k] = ab[k, :n - k]
    return out


if AVAILABLE:
    # row indices of the sweeps are unsigned (numba's wraparound test for a negative signed
    # index is a select per access, which LLVM cannot prove dead here): uint64 throughout, as
    # mixing it with int64 gives float64
    from railpad_sim.solve.backends.vmath import exp_small, log_pos

    _u = np.uint64
    _u0, _u1, _u2, _u3 = _u(0), _u(1), _u(2), _u(3)

    @jit(inline="always")
    def _load(t, ldof, lkind, lpar, F0, F):  # pragma: no cover - compiled
        """``F = force.nodal(t)`` at the load dofs (F is the constant part F0 elsewhere)."""
        for q in range(ldof.shape[0]):
            F[ldof[q]] = F0[ldof[q]]
        for q in range(ldof.shape[0]):
            kind = lkind[q]
            if kind == 0:       # HarmonicPointLoad: static + amp sin(omega (t - t_start))
                v = lpar[q, 0] + lpar[q, 1] * np.sin(lpar[q, 2] * (t - lpar[q, 3]))
            elif kind == 1:     # Harmonic: amp sin(omega t)
                v = lpar[q, 0] * np.sin(lpar[q, 1] * t)
            elif kind == 2:     # Step: value from t_start on
                v = lpar[q, 0] if t >= lpar[q, 1] else 0.0
            else:               # Ramp: value min(max((t - t_start) / duration, 0), 1)
                v = lpar[q, 0] * min(max((t - lpar[q, 2]) / lpar[q, 1], 0.0), 1.0)
            F[ldof[q]] += v

    @jit(inline="always")
    def _damping_above(beta, c0, r, inv_pc):  # pragma: no cover - compiled
        """``c = c0 (1 + beta^r)`` (N s/m) and ``dc/dF_e`` of a pad above ``p_c`` (``inv_pc = 1 /
        p_c``); for ``beta <= 0`` a finite number to be selected away."""
        br = exp_small(r * log_pos(beta))
        return c0 * (1.0 + br), c0 * r * (br / beta) * inv_pc

    @jit(inline="always")
    def _pads_trial(inv_tau, prm, ps, x, xd, alpha, w0, wd0, w1, f, kt, ct, fe, tc, tz, tb,
                    c, dc, idx, full, off):  # pragma: no cover - compiled
        """All pads' trials at the end of the sub-step ``x'_new = alpha x_new + w0 x_0 + wd0 x'_0 +
        w1 x_1`` (:class:`~railpad_sim.solve.system.SubStep`) from their compressions ``x`` (m) and
        rates ``xd`` (m/s): :meth:`NonlinearPads.evaluate` into ``f`` (N, ``F - P_clip``), ``kt``
        (N/m), ``ct`` (N s/m), ``fe`` (N, elastic), ``tc`` (1.0 in contact, else 0.0) and ``tz`` (m,
        trial z). ``ps`` rows: committed x, x', z, z_mid, contact. ``tb``, ``c``, ``dc``, ``idx``
        (int): work arrays (bz, damping, its derivative, pads above ``p_c``). ``prm``: every pad's
        law (:func:`_pack_sls`: ``prm[row, pad]``), ``inv_tau`` = 1 / tau. ``full`` (a constant at
        each call): False makes ``f`` only (and ``fe``; the others are left as they are, the work
        arrays as scratch), for Newton's start where no refactorisation needs the tangents. ``off``
        (a constant of the kernel): the law acts on ``x - x0`` (``prm`` row 10), for entries such as
        a sleeper's gap.

        The septic law and its tangent in Horner form (kN, mm inside; N, m outside) for every pad (a
        loop LLVM vectorises: no branches, no gathers; divisions by loop constants as products with
        their reciprocals, an ulp from the spec's quotients), counting the pads above ``p_c``
        (``DAMPING_BETA_MIN``, the spec's rule); the damping law's power (``beta^r`` as ``exp(r ln
        beta)`` by :mod:`railpad_sim.solve.backends.vmath`, ``beta^(r-1)`` as ``beta^r / beta``: a
        few ulp from ``pow``) only for those: gathered into a list when they are fewer than an
        eighth (a track at rest: none), else for every pad, in the loop that makes the contact,
        forces and tangents (vectorised). Terms of the sub-step rule with a zero weight add an
        exact zero (the spec leaves them out)."""
        # dz/dt = (x - z) / tau by the sub-step's rule, solved for z
        inv_denom = 1.0 / (alpha + inv_tau)
        dz_dx = inv_tau * inv_denom
        inv_alpha = 1.0 / alpha
        k = x.shape[0]
        m = 0
        for q in range(k):
            p = np.uint64(q)
            a1, a3, a5, a7 = prm[0, p], prm[1, p], prm[2, p], prm[3, p]
            pclip, g = prm[4, p], prm[8, p]
            zd0 = (ps[0, p] - ps[2, p]) * inv_tau
            zd0 = zd0 if ps[4, p] != 0.0 else 0.0          # z is held while separated
            bz = w0 * ps[2, p] + wd0 * zd0 + w1 * ps[3, p]
            z = (x[p] * inv_tau - bz) * inv_denom
            xm = ((x[p] - prm[10, p]) if off else x[p]) * 1e3    # off: entries with x0
            x2 = xm * xm
            zm = z * 1e3
            z2 = zm * zm
            px = 1e3 * xm * (a1 + x2 * (a3 + x2 * (a5 + x2 * a7)))
            pz = 1e3 * zm * (a1 + z2 * (a3 + z2 * (a5 + z2 * a7)))
            fe_ = pclip + g * px - (g - 1) * pz
            if full:
                ktx = 1e6 * (a1 + x2 * (3 * a3 + x2 * (5 * a5 + x2 * 7 * a7)))
                ktz = 1e6 * (a1 + z2 * (3 * a3 + z2 * (5 * a5 + z2 * 7 * a7)))
                kt[p] = g * ktx - (g - 1) * ktz * dz_dx    # dF_e/dx
                tz[p] = z
                tb[p] = bz
            fe[p] = fe_
            beta = (fe_ - prm[7, p]) * prm[9, p]
            c[p] = beta
            m += beta > DAMPING_BETA_MIN
        if 8 * m < k:       # few above p_c: their betas gathered, the power vectorised over them
            m = 0
            for q in range(k):      # branch-free list
                idx[m] = q
                m += c[np.uint64(q)] > DAMPING_BETA_MIN
            for q in range(m):
                dc[q] = c[np.uint64(idx[q])]
            for q in range(m):      # f, tc: scratch until the last loop
                p = np.uint64(idx[q])
                cq, dq = _damping_above(dc[q], prm[5, p], prm[6, p], prm[9, p])
                tc[q] = cq
                if full:
                    f[q] = dq
            for q in range(k):
                p = np.uint64(q)
                c[p] = prm[5, p]
                if full:
                    dc[p] = 0.0
            for q in range(m):
                p = np.uint64(idx[q])
                c[p] = tc[q]
                if full:
                    dc[p] = f[q]
            for q in range(k):
                p = np.uint64(q)
                total = fe[p] + c[p] * xd[p]
                on = total > 0
                f[p] = (total if on else 0.0) - prm[4, p]
                if full:
                    kt[p] = kt[p] * (1.0 + dc[p] * xd[p]) if on else 0.0
                    ct[p] = c[p] if on else 0.0
                    tc[p] = 1.0 if on else 0.0
                    tz[p] = tz[p] if on else -tb[p] * inv_alpha     # separated: z held
        else:               # the power for every pad (a select keeps c0 below p_c)
            for q in range(k):
                p = np.uint64(q)
                beta = c[p]
                c0 = prm[5, p]
                ca_, dca = _damping_above(beta, c0, prm[6, p], prm[9, p])
                above = beta > DAMPING_BETA_MIN
                cc = ca_ if above else c0
                total = fe[p] + cc * xd[p]
                on = total > 0
                f[p] = (total if on else 0.0) - prm[4, p]
                if full:
                    dcc = dca if above else 0.0
                    kt[p] = kt[p] * (1.0 + dcc * xd[p]) if on else 0.0
                    ct[p] = cc if on else 0.0
                    tc[p] = 1.0 if on else 0.0
                    tz[p] = tz[p] if on else -tb[p] * inv_alpha

    @jit(inline="always")
    def _add_tangent(G, top, bot, d):  # pragma: no cover - compiled
        """``G += B^T diag(d) B`` (padded row-wise band), in the order of
        :func:`railpad_sim.solve.system.add_pair_tangent`."""
        for p in range(top.shape[0]):
            G[top[p], 0] += d[p]
        for p in range(top.shape[0]):
            if bot[p] > 0:
                G[bot[p], 0] += d[p]
        for p in range(top.shape[0]):
            if bot[p] > 0:
                hi = max(top[p], bot[p])
                G[hi, hi - min(top[p], bot[p])] -= d[p]

    @jit(inline="always")
    def _clear_tangent(G, top, bot):  # pragma: no cover - compiled
        """Zero what :func:`_add_tangent` wrote."""
        for p in range(top.shape[0]):
            G[top[p], 0] = 0.0
            if bot[p] > 0:
                G[bot[p], 0] = 0.0
                hi = max(top[p], bot[p])
                G[hi, hi - min(top[p], bot[p])] = 0.0

    @jit(inline="always")
    def _scatter(w, top, bot, r):  # pragma: no cover - compiled
        """``w += B^T r`` (tops, then bottoms, as :func:`railpad_sim.solve.system.scatter`)."""
        for p in range(top.shape[0]):
            w[top[p]] += r[p]
        for p in range(top.shape[0]):
            if bot[p] > 0:
                w[bot[p]] -= r[p]

    @jit(inline="always")
    def _store(w, top, bot, r):  # pragma: no cover - compiled
        """``w = B^T r`` on the pads' rows, which no other pad shares."""
        for p in range(top.shape[0]):
            w[top[p]] = r[p]
        for p in range(top.shape[0]):
            if bot[p] > 0:
                w[bot[p]] = -r[p]

    @jit(inline="always")
    def _clear(w, top, bot):  # pragma: no cover - compiled
        for p in range(top.shape[0]):
            w[top[p]] = 0.0
            w[bot[p]] = 0.0

    # -- attached wheels (HertzWheels): rows (k, 4) of padded dofs (constrained: row 0, weight 0)
    @jit(inline="always")
    def _row_values(u, dofs, wts, out):  # pragma: no cover - compiled
        """``out = N u`` (:func:`railpad_sim.solve.system.row_values`)."""
        for j in range(dofs.shape[0]):
            acc = wts[j, 0] * u[dofs[j, 0]]
            for q in range(1, dofs.shape[1]):
                acc += wts[j, q] * u[dofs[j, q]]
            out[j] = acc

    @jit(inline="always")
    def _row_predicted(u, v, a, h, hh, dofs, wts, out):  # pragma: no cover - compiled
        """``out = N (u + h v + hh a)``: the rows at Newton's start (:func:`bathe._predict`)."""
        for j in range(dofs.shape[0]):
            acc = 0.0
            for q in range(dofs.shape[1]):
                jj = dofs[j, q]
                acc += wts[j, q] * (u[jj] + h * v[jj] + hh * a[jj])
            out[j] = acc

    @jit(inline="always")
    def _row_scatter(w, dofs, wts, g, sign):  # pragma: no cover - compiled
        """``w += sign N^T g`` (:func:`railpad_sim.solve.system.row_scatter`)."""
        for j in range(dofs.shape[0]):
            for q in range(dofs.shape[1]):
                w[dofs[j, q]] += sign * (wts[j, q] * g[j])

    @jit(inline="always")
    def _row_clear(w, dofs):  # pragma: no cover - compiled
        for j in range(dofs.shape[0]):
            for q in range(dofs.shape[1]):
                w[dofs[j, q]] = 0.0

    @jit(inline="always")
    def _row_tangent(G, dofs, wts, kk, clear):  # pragma: no cover - compiled
        """``G += sum_j k_j N_j^T N_j`` (lower band,
        :func:`railpad_sim.solve.system.add_row_tangent`),
        or zero those entries (``clear``); the padding row 0 is left out."""
        for j in range(dofs.shape[0]):
            for a in range(dofs.shape[1]):
                for b in range(dofs.shape[1]):
                    da, db = dofs[j, a], dofs[j, b]
                    if db > 0 and da >= db:
                        if clear:
                            G[da, da - db] = 0.0
                        else:
                            G[da, da - db] += (kk[j] * wts[j, a]) * wts[j, b]

    @jit(inline="always")
    def _wheels_trial(wv, off, rg, wm, wP, C, ws, alpha, w0, wd0, w1, tg, tk, ty, tyd, tydd,
                      tdel, tb, tv, ta, tsv):  # pragma: no cover - compiled
        """:meth:`railpad_sim.solve.wheels.HertzWheels.evaluate` for the trial ``wv = N u`` (m):
        each wheel's ``s delta + C delta^1.5 = b`` solved by the same Newton iteration (all wheels
        together, the same stopping rule), then ``tg = G`` (N), ``tk = dG/dw`` (N/m) and the
        trial state ``ty, tyd, tydd, tdel``. ``ws`` rows: committed y, y', y'', y_mid, y'_mid;
        ``off``, ``rg``: rail offset and roughness under each wheel (m); tb, tv, ta, tsv: work."""
        kw = wv.shape[0]
        a = alpha
        for j in range(kw):
            bv = w0 * ws[0, j]                              # y' = a y + bv
            ba = w0 * ws[1, j]                              # y'' = a y' + ba
            if wd0 != 0.0:
                bv = bv + wd0 * ws[1, j]
                ba = ba + wd0 * ws[2, j]
            if w1 != 0.0:
                bv = bv + w1 * ws[3, j]
                ba = ba + w1 * ws[4, j]
            sj = wm[j] * a * a
            g = wP[j] - wm[j] * (a * bv + ba)
            b = g - sj * ((wv[j] + off[j]) - rg[j])         # s delta + C delta^1.5 = b
            if b > 0:
                tdel[j] = min(b / sj, (b / C) ** (2.0 / 3.0))
            else:
                tdel[j] = b / sj
            tb[j] = b
            tv[j] = bv
            ta[j] = ba
            tsv[j] = sj
        for _ in range(60):
            done = True
            for j in range(kw):
                if tb[j] > 0:
                    d = tdel[j]
                    sq = math.sqrt(d)
                    step = ((tsv[j] * d + C * d * sq) - tb[j]) / (tsv[j] + 1.5 * C * sq)
                    d = d - step
                    tdel[j] = d
                    if not abs(step) <= 1e-15 * d:
                        done = False
            if done:
                break
        for j in range(kw):
            d = tdel[j]
            dp = max(d, 0.0)
            sj = tsv[j]
            kc = 1.5 * C * math.sqrt(dp)
            y = ((d + wv[j]) + off[j]) - rg[j]
            ty[j] = y
            tyd[j] = a * y + tv[j]
            tydd[j] = a * tyd[j] + ta[j]
            tg[j] = -(C * dp * math.sqrt(dp))
            tk[j] = kc * sj / (sj + kc)

    @jit(inline="always")
    def _lu(T, piv):  # pragma: no cover - compiled
        """``T`` (small, dense) into its LU factors in place, partial pivoting (``piv``)."""
        m = T.shape[0]
        for c in range(m):
            pv = c
            for r_ in range(c + 1, m):
                if abs(T[r_, c]) > abs(T[pv, c]):
                    pv = r_
            piv[c] = pv
            if pv != c:
                for q in range(m):
                    T[c, q], T[pv, q] = T[pv, q], T[c, q]
            for r_ in range(c + 1, m):
                fct = T[r_, c] / T[c, c]
                T[r_, c] = fct
                for q in range(c + 1, m):
                    T[r_, q] -= fct * T[c, q]

    @jit(inline="always")
    def _lu_solve(T, piv, b, out):  # pragma: no cover - compiled
        """``out = T^-1 b`` from :func:`_lu`'s factors (``b`` kept)."""
        m = T.shape[0]
        for c in range(m):
            out[c] = b[c]
        for c in range(m):
            pv = piv[c]
            if pv != c:
                out[c], out[pv] = out[pv], out[c]
            for r_ in range(c + 1, m):
                out[r_] -= T[r_, c] * out[c]
        for c in range(m - 1, -1, -1):
            acc = out[c]
            for q in range(c + 1, m):
                acc -= T[c, q] * out[q]
            out[c] = acc / T[c, c]

    @jit()
    def _phi(d, e, Si, C):  # pragma: no cover - compiled
        """The coupled contacts' convex potential (VehicleWheels._contacts' ``phi``)."""
        m = d.shape[0]
        out = 0.0
        for a_ in range(m):
            ua = d[a_] - e[a_]
            acc = 0.0
            for b_ in range(m):
                acc += Si[a_, b_] * (d[b_] - e[b_])
            out += 0.5 * ua * acc
        pw = 0.0
        for a_ in range(m):
            xp = max(d[a_], 0.0)
            pw += xp * xp * math.sqrt(xp)
        return out + 0.4 * C * pw

    @jit()
    def _vehicle_trial(wv, off, rg, C, vq, vM, vC, vf, Ai, X, S, Si, vwd, alpha, w0, wd0, w1,
                       tg, tk, ty, tyd, tydd, tdel, tq, nb, kb, Jm, piv
                       ):  # pragma: no cover - compiled
        """:meth:`railpad_sim.solve.vehicle_wheels.VehicleWheels.evaluate` for the trial
        ``wv = N u`` (m): the vehicle condensed onto its wheelsets with this sub-step's
        ``Ai = A^-1``, ``X = A^-1 P^T``, ``S`` and ``Si = S^-1``; each contact's scalar start by
        the HertzWheels iteration, then the coupled Newton with its line search (the same
        stopping rules); ``tg = G``, ``tk`` the diagonal tangent, the wheelsets' trial ``ty,
        tyd, tydd, tdel`` and the vehicle's ``tq`` (rows q, q', q''). ``vq`` rows: committed
        q, q', q'', q_mid, q'_mid. Work: ``nb`` (4, nq), ``kb`` (9, kw), ``Jm`` (kw, kw),
        ``piv`` (kw,)."""
        nq = vq.shape[1]
        kw = wv.shape[0]
        a = alpha
        bv, ba, gg, q0 = nb[0], nb[1], nb[2], nb[3]
        e, sd, bb, Fc, kc, gv, st, tr, unit = (kb[0], kb[1], kb[2], kb[3], kb[4], kb[5], kb[6],
                                               kb[7], kb[8])
        for m in range(nq):
            b_ = w0 * vq[0, m]
            c_ = w0 * vq[1, m]
            if wd0 != 0.0:
                b_ = b_ + wd0 * vq[1, m]
                c_ = c_ + wd0 * vq[2, m]
            if w1 != 0.0:
                b_ = b_ + w1 * vq[3, m]
                c_ = c_ + w1 * vq[4, m]
            bv[m] = b_
            ba[m] = c_
        for m in range(nq):
            acc = vf[m]
            for q in range(nq):
                acc -= vM[m, q] * (a * bv[q] + ba[q]) + vC[m, q] * bv[q]
            gg[m] = acc
        for m in range(nq):
            acc = 0.0
            for q in range(nq):
                acc += Ai[m, q] * gg[q]
            q0[m] = acc
        for j in range(kw):
            e[j] = q0[vwd[j]] - ((wv[j] + off[j]) - rg[j])
            sd[j] = 1.0 / S[j, j]
            bb[j] = sd[j] * e[j]
            if bb[j] > 0:
                tdel[j] = min(bb[j] / sd[j], (bb[j] / C) ** (2.0 / 3.0))
            else:
                tdel[j] = bb[j] / sd[j]
        for _ in range(60):         # wheels.contact_compression
            done = True
            for j in range(kw):
                if bb[j] > 0:
                    d = tdel[j]
                    sq = math.sqrt(d)
                    step = ((sd[j] * d + C * d * sq) - bb[j]) / (sd[j] + 1.5 * C * sq)
                    d = d - step
                    tdel[j] = d
                    if not abs(step) <= 1e-15 * d:
                        done = False
            if done:
                break
        if kw > 1:                  # VehicleWheels._contacts: the coupled Newton
            for _ in range(50):
                for j in range(kw):
                    xp = max(tdel[j], 0.0)
                    kc[j] = 1.5 * C * math.sqrt(xp)
                    Fc[j] = C * xp * math.sqrt(xp)
                for j in range(kw):
                    acc = 0.0
                    for q in range(kw):
                        acc += S[j, q] * Fc[q]
                        Jm[j, q] = S[j, q] * kc[q] + (1.0 if j == q else 0.0)
                    gv[j] = tdel[j] + acc - e[j]
                _lu(Jm, piv)
                _lu_solve(Jm, piv, gv, st)
                scale = 1e-9
                big = 0.0
                for j in range(kw):
                    scale = max(scale, abs(tdel[j]))
                    big = max(big, abs(st[j]))
                if big <= 1e-14 * scale:
                    break
                h = 1.0
                p0 = _phi(tdel, e, Si, C)
                while True:
                    for j in range(kw):
                        tr[j] = tdel[j] - h * st[j]
                    if not (h > 1e-6 and _phi(tr, e, Si, C) > p0 + 1e-12 * abs(p0)):
                        break
                    h *= 0.5
                for j in range(kw):
                    tdel[j] = tdel[j] - h * st[j]
        for j in range(kw):
            xp = max(tdel[j], 0.0)
            kc[j] = 1.5 * C * math.sqrt(xp)
            Fc[j] = C * xp * math.sqrt(xp)
            tg[j] = -Fc[j]
        if kw == 1:
            tk[0] = kc[0] / (1.0 + S[0, 0] * kc[0])
        else:       # diag of K_c (I + S K_c)^-1: kc_j (B^-1)_jj
            for j in range(kw):
                for q in range(kw):
                    Jm[j, q] = S[j, q] * kc[q] + (1.0 if j == q else 0.0)
            _lu(Jm, piv)
            for j in range(kw):
                for q in range(kw):
                    unit[q] = 0.0
                unit[j] = 1.0
                _lu_solve(Jm, piv, unit, st)
                tk[j] = kc[j] * st[j]
        for m in range(nq):
            acc = q0[m]
            for j in range(kw):
                acc -= X[m, j] * Fc[j]
            tq[0, m] = acc
            tq[1, m] = a * acc + bv[m]
            tq[2, m] = a * tq[1, m] + ba[m]
        for j in range(kw):
            ty[j] = tq[0, vwd[j]]
            tyd[j] = tq[1, vwd[j]]
            tydd[j] = tq[2, vwd[j]]

    @jit(inline="always")
    def _back(bw, first, ulo, uhi, y, Lfi, uo, vo, ao, bvo, bao, Xo, bv, ba, cu, cv, ca, alpha,
              an, nw0, nwd0, nw1):  # pragma: no cover - compiled
        """Back substitution (descending) of ``y`` into ``uo``, and per row v, a (``vo``, ``ao``)
        and the next sub-step's (rule ``an, nw0, nwd0, nw1``) bv, ba, X (``bvo``, ``bao``,
        ``Xo``), from the step start ``cu, cv, ca`` after the first sub-step (``first``: a
        constant at each call, so the second's copy has no loads of them), from this end after
        the second. ``bw``, the half-bandwidth, is a constant at the call too: bw 3 keeps the
        last three rows' u in registers. At module level, not in :func:`_kernels`: numba does
        not cache on disk a kernel that calls a jitted closure (every process compiled it)."""
        y1 = y2 = y3 = 0.0
        for jj in range(_u0, uhi - ulo):
            jr = (uhi - _u1) - jj
            r_ = y[jr] * Lfi[jr, 0]
            if bw == 3:
                r_ = ((r_ - Lfi[jr + _u3, 3] * y3) - Lfi[jr + _u2, 2] * y2) \
                    - Lfi[jr + _u1, 1] * y1
                y3 = y2
                y2 = y1
                y1 = r_
            else:
                for kk in range(bw, 0, -1):
                    r_ -= Lfi[jr + _u(kk), kk] * y[jr + _u(kk)]
                y[jr] = r_
            v = alpha * r_ + bv[jr]
            a = alpha * v + ba[jr]
            if first:
                b_ = nw0 * cu[jr]
                c_ = nw0 * cv[jr]
                if nwd0 != 0.0:
                    b_ = b_ + nwd0 * cv[jr]
                    c_ = c_ + nwd0 * ca[jr]
            else:
                b_ = nw0 * r_
                c_ = nw0 * v
                if nwd0 != 0.0:
                    b_ = b_ + nwd0 * v
                    c_ = c_ + nwd0 * a
            if nw1 != 0.0:
                b_ = b_ + nw1 * r_
                c_ = c_ + nw1 * v
            vo[jr] = v
            ao[jr] = a
            bvo[jr] = b_
            bao[jr] = c_
            Xo[jr] = an * b_ + c_
            uo[jr] = r_


def _kernels(bw: int, bwm: int, bwc: int, offsets: bool = False):
    """:func:`_kernels_for` (one cache key per kernel, however the flag is passed)."""
    return _kernels_for(int(bw), int(bwm), int(bwc), bool(offsets))


@functools.cache
def _kernels_for(bw: int, bwm: int, bwc: int, offsets: bool):
    """(advance, ldl) compiled for effective half-bandwidth ``bw``, M's ``bwm`` and C's ``bwc``
    (-1: no damping); constants of the closures, so every band loop is unrolled. ``offsets``:
    the table has entries acting from an offset or other contacts (:func:`_pack_gaps`); False
    keeps the pads-only loops as they were. Each key compiles once and is then loaded from
    numba's cache (keyed by the closure's values)."""

    @jit()
    def ldl(T, Lf, lo, hi):  # pragma: no cover - compiled
        """``T = L D L^T`` (rows lo..hi-1, padded row-wise band, zero padding) into Lf: L's
        entries below the diagonal, ``1 / D`` on it. First row whose pivot is not > 0, or -1."""
        W = np.zeros(bw + 1)    # W[k] = L[j, j-k] D[j-k] of row j
        for j in range(lo, hi):
            d = T[j, 0]
            for k in range(bw, 0, -1):
                c = j - k
                s = T[j, k]
                for m in range(bw, k, -1):      # columns j-m < c: L[c, j-m] = Lf[c, m-k]
                    s -= W[m] * Lf[c, m - k]
                W[k] = s
                Lf[j, k] = s * Lf[c, 0]
                d -= (s * s) * Lf[c, 0]
            if not d > 0.0:
                return j
            Lf[j, 0] = 1.0 / d
        return -1

    # IEEE division (numpy's error model): no zero test per division, so the pad loops vectorise
    @jit(error_model="numpy")
    def advance(nsteps, n0, t0, dt, g, rules, Mb, Cb, A, Lf, G, U, V, Acc, ldof, lkind, lpar,
                F0, md, mf, top, bot, inv_tau, prm, ps, have, Dt, tol, rtol, fref, maxit, counts,
                stats, wd, ww, wr, wo, wm, wP, wC, ws, wloss, vq, vM, vC, vf, vAi, vX, vS, vSi,
                vwd, vbd, fd, fw, fk, pmax, rec, rows, out, outv, wout, pout,
                info):  # pragma: no cover - compiled
        """``nsteps`` Bathe steps in place (padded row-wise arrays, see the module notes).

        rules[i] = (alpha, w0, wd0, w1) of sub-step i; A[i] its linear effective band, Lf[i]
        its factor (``have[i]``: made), Dt[i] the pad tangent in it; G a zero band that holds
        the tangent ``B^T diag(D) B`` of a pending refactorisation. Pads: ``top``, ``bot``
        (padded rows; ground: 0), ``ps`` their committed state (x, x', z, z_mid, contact),
        ``fref`` their committed local force (the relative tolerance's reference, updated at
        every step's end). counts: n_solves, n_factorizations, n_iterations,
        max_substep_iterations, separations of pads, of other contacts (``prm`` row 11 = 0);
        stats: last_residual_N, max_elastic_N, min_elastic_N (pads), the failing residual;
        pmax the pads' largest total force at a step's
        end. F0: the load's constant part; md[s, i], mf[s, i]: the dofs and nodal forces of
        prescribed moving wheel forces at sub-step i of step s. Wheels (:func:`_wheels_trial`):
        per step s and sub-step i their rows ``wd[s, i], ww[s, i]``, roughness ``wr[s, i]``
        and rail offset ``wo[s, i]``; masses ``wm``, static loads ``wP``, Hertz constant
        ``wC``, committed state ``ws`` (y, y', y'', y_mid, y'_mid, delta, contact), losses of
        contact ``wloss``; a vehicle above them (:func:`_vehicle_trial`, ``vq.shape[1] > 0``
        dofs): committed state ``vq``, M, C, gravity, per sub-step ``A^-1``, ``A^-1 P^T``, S and
        ``S^-1``, the wheelsets' dofs ``vwd`` and the body dofs ``vbd`` (their accelerations go
        into wout's rows after the first two); fd[i], fw[i], fk[i] the rows and tangents in
        factor i. After step s,
        if ``rows[s] >= 0`` (:func:`~railpad_sim.solve.bathe.recorded_rows`), row ``o = rows[s]`` of
        the outputs: out[o] = U[rec] (outv[o] = V[rec] if outv has rows; wout[o] = the wheels' y
        and delta, as HertzWheels.recorded(), if wout has rows; pout[o] = the pads' total forces,
        as NonlinearPads.recorded(), if pout has rows). info = (status, failing step, sub-step,
        pivot row).
        """
        N = U.shape[0]
        lo = bw
        ulo = _u(bw)     # unsigned row indices: no wraparound selects in the sweeps
        uhi = _u(N - bw)
        k = top.shape[0]
        kw = wm.shape[0]
        nq = vq.shape[1]        # a vehicle's dofs (0: independent wheels)
        tq = np.zeros((3, nq))  # its trial q, q', q''
        vnb = np.zeros((4, nq))     # _vehicle_trial's work
        vkb = np.zeros((9, kw))
        vJm = np.zeros((kw, kw))
        vpiv = np.zeros(kw, np.int64)
        nl = k > 0 or kw > 0    # Newton (else linear: one solve a sub-step)
        W = np.zeros(bw + 1)
        S = np.zeros((3, 3, N))     # state buffers (u, v, a): current, next, first sub-step
        for j in range(N):
            S[0, 0, j] = U[j]
            S[0, 1, j] = V[j]
            S[0, 2, j] = Acc[j]
        cur = 0
        mid = S[2]
        bv = np.zeros(N)
        ba = np.zeros(N)
        X = np.zeros(N)
        bv2 = np.zeros(N)     # Newton: the next bv, ba, X of the latest iterate, made in its
        ba2 = np.zeros(N)     # back sweep and swapped in when it converges
        X2 = np.zeros(N)
        y = np.zeros(N)
        F = F0.copy()
        wv = np.zeros(kw)       # N u at the trial
        tg = np.zeros(kw)
        tgo = np.zeros(kw)
        tk = np.zeros(kw)
        ty = np.zeros(kw)
        tyd = np.zeros(kw)
        tydd = np.zeros(kw)
        tdel = np.zeros(kw)
        twb = np.zeros(kw)
        twv = np.zeros(kw)
        twa = np.zeros(kw)
        tws = np.zeros(kw)
        fu = np.zeros(kw)       # N' u of the iterate in the right-hand side
        fu2 = np.zeros(kw)
        fku = np.zeros(kw)
        w = np.zeros(N)
        xl = np.zeros(k)
        lbv = np.zeros(k)
        f = np.zeros(k)
        kt = np.zeros(k)
        ct = np.zeros(k)
        tfe = np.zeros(k)
        tz = np.zeros(k)
        txd = np.zeros(k)
        tc = np.zeros(k)
        r = np.zeros(k)
        xn = np.zeros(k)
        xdn = np.zeros(k)
        fn = np.zeros(k)
        tb = np.zeros(k)
        tcw = np.zeros(k)
        tdc = np.zeros(k)
        tix = np.zeros(k, np.int64)
        # pads on rows of their own: B^T r is stored (no sums, nothing to clear: the wheels'
        # rows are cleared after each use), and without wheels the largest |B^T r| is max |r|
        sep = True
        mark = np.zeros(N, np.int64)
        for p in range(k):
            mark[top[p]] += 1
            if bot[p] > 0:
                mark[bot[p]] += 1
        for p in range(k):
            sep = sep and mark[top[p]] == 1 and mark[bot[p]] <= 1
        ground = True       # every pad on the ground (bottom: the zero padding row 0)
        for p in range(k):
            ground = ground and bot[p] == 0
        # with wheels (sep): the pad on each row and its sign in B^T, and a mask of the pads on
        # the wheels' rows, whose residual the wheels' rows carry (the others': |r| itself)
        prow = np.full(N, -1, np.int64)
        psg = np.zeros(N)
        for p in range(k):
            prow[top[p]] = p
            psg[top[p]] = 1.0
            if bot[p] > 0:
                prow[bot[p]] = p
                psg[bot[p]] = -1.0
        off = np.zeros(k)
        status = 0
        ready = False
        for s in range(nsteps):
            t = t0 + (n0 + s) * dt
            cu, cv, ca = S[cur, 0], S[cur, 1], S[cur, 2]
            nxt = S[1 - cur]
            for i in range(2):
                alpha, w0, wd0, w1 = rules[i, 0], rules[i, 1], rules[i, 2], rules[i, 3]
                t_new = t + g * dt if i == 0 else t + dt
                if i == 0:
                    uo, vo, ao = mid[0], mid[1], mid[2]
                else:
                    uo, vo, ao = nxt[0], nxt[1], nxt[2]
                u1 = mid[0]
                v1 = mid[1]
                Lfi = Lf[i]
                Ai = A[i]
                Dti = Dt[i]
                nx = 1 - i          # the next sub-step's rule
                an, nw0, nwd0, nw1 = rules[nx, 0], rules[nx, 1], rules[nx, 2], rules[nx, 3]
                first = i == 0
                # bv, ba (v_new = alpha u_new + bv, a_new = alpha v_new + ba), X = alpha bv + ba;
                # made by the previous sub-step's back sweep but at the first step
                if not ready:
                    for jr in range(ulo, uhi):
                        b_ = w0 * cu[jr]
                        c_ = w0 * cv[jr]
                        if wd0 != 0.0:
                            b_ = b_ + wd0 * cv[jr]
                            c_ = c_ + wd0 * ca[jr]
                        if w1 != 0.0:
                            b_ = b_ + w1 * u1[jr]
                            c_ = c_ + w1 * v1[jr]
                        bv[jr] = b_
                        ba[jr] = c_
                        X[jr] = alpha * b_ + c_
                ready = False
                if s > 0 or i > 0:      # the previous sub-step's moving forces off
                    mp = md[s, 0] if i == 1 else md[s - 1, 1]
                    for j in range(mp.shape[0]):
                        for q in range(mp.shape[1]):
                            F[mp[j, q]] = F0[mp[j, q]]
                _load(t_new, ldof, lkind, lpar, F0, F)
                mp = md[s, i]
                for j in range(mp.shape[0]):
                    for q in range(mp.shape[1]):
                        F[mp[j, q]] += mf[s, i, j, q]
                dW, wW, rW, oW = wd[s, i], ww[s, i], wr[s, i], wo[s, i]
                fdi, fwi, fki = fd[i], fw[i], fk[i]
                # the pads at the guess (u_0, then u_1); w = B^T (D x - f)
                refac = have[i] == 0
                # Newton's start: the Taylor prediction of bathe._predict, at the pads' dofs only
                if i == 0:
                    gu, gv, ga, h = cu, cv, ca, g * dt
                else:
                    gu, gv, ga, h = mid[0], mid[1], mid[2], (1 - g) * dt
                hh = 0.5 * h * h
                if ground:      # (the same values: row 0 is zero)
                    for p in range(k):
                        jt = top[p]
                        xl[p] = gu[jt] + h * gv[jt] + hh * ga[jt]
                        lbv[p] = bv[jt]
                        txd[p] = alpha * xl[p] + lbv[p]
                else:
                    for p in range(k):
                        jt = top[p]
                        jb = bot[p]
                        xl[p] = (gu[jt] + h * gv[jt] + hh * ga[jt]) - (gu[jb] + h * gv[jb]
                                                                      + hh * ga[jb])
                        lbv[p] = bv[jt] - bv[jb]
                        txd[p] = alpha * xl[p] + lbv[p]
                if refac:       # the tangents too (two copies: see _pads_trial)
                    _pads_trial(inv_tau, prm, ps, xl, txd, alpha, w0, wd0, w1, f, kt, ct, tfe, tc,
                                tz, tb, tcw, tdc, tix, True, offsets)
                else:
                    _pads_trial(inv_tau, prm, ps, xl, txd, alpha, w0, wd0, w1, f, kt, ct, tfe, tc,
                                tz, tb, tcw, tdc, tix, False, offsets)
                if kw > 0:      # the wheels at the guess
                    _row_predicted(gu, gv, ga, h, hh, dW, wW, wv)
                    if nq > 0:
                        _vehicle_trial(wv, oW, rW, wC, vq, vM, vC, vf, vAi[i], vX[i], vS[i],
                                       vSi[i], vwd, alpha, w0, wd0, w1, tg, tk, ty, tyd, tydd,
                                       tdel, tq, vnb, vkb, vJm, vpiv)
                    else:
                        _wheels_trial(wv, oW, rW, wm, wP, wC, ws, alpha, w0, wd0, w1, tg, tk,
                                      ty, tyd, tydd, tdel, twb, twv, twa, tws)
                if refac:
                    counts[1] += 1
                    for p in range(k):
                        Dti[p] = kt[p] + alpha * ct[p]
                    _add_tangent(G, top, bot, Dti)
                    fdi[:] = dW
                    fwi[:] = wW
                    fki[:] = tk
                    _row_tangent(G, fdi, fwi, fki, False)
                for p in range(k):
                    r[p] = Dti[p] * xl[p] - f[p]
                if sep:
                    _store(w, top, bot, r)
                else:
                    _scatter(w, top, bot, r)
                if kw > 0:      # w += N'^T k N' u - N^T G at the guess
                    _row_predicted(gu, gv, ga, h, hh, fdi, fwi, fu)
                    for j in range(kw):
                        fku[j] = fki[j] * fu[j]
                    _row_scatter(w, fdi, fwi, fku, 1.0)
                    _row_scatter(w, dW, wW, tg, -1.0)
                previous = np.inf
                residual = np.inf
                it = 0
                while True:
                    it += 1
                    # ascending: (refactorisation,) right-hand side, forward substitution of
                    # rhs + w
                    # bw 3: the last three rows' pivots, factor entries and y in registers
                    # (the same operations in the same order as the general recurrences)
                    i1 = i2 = i3 = l11 = l12 = l21 = y1 = y2 = y3 = 0.0    # padding rows
                    xm3, xm2, xm1, x0, xp1, xp2 = (X[lo - 3], X[lo - 2], X[lo - 1], X[lo],
                                                   X[lo + 1], X[lo + 2]) if bwm == 3 else \
                        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
                    # M's entries below the diagonal of row jr were loaded as the entries above
                    # it of rows jr - 1 .. jr - 3 (zero before the first row)
                    m1 = m2a = m2b = m3a = m3b = m3c = 0.0
                    lin3 = bw == 3 and bwm == 3 and it == 1 and not refac
                    for jr in range(ulo, uhi if lin3 else ulo):     # the loop below, unswitched
                        xp3 = X[jr + _u3]
                        n1 = Mb[jr + _u1, 1]
                        n2 = Mb[jr + _u2, 2]
                        n3 = Mb[jr + _u3, 3]
                        r_ = Mb[jr, 0] * x0
                        r_ += m1 * xm1
                        r_ += n1 * xp1
                        r_ += m2a * xm2
                        r_ += n2 * xp2
                        r_ += m3a * xm3
                        r_ += n3 * xp3
                        m1 = n1
                        m2a = m2b
                        m2b = n2
                        m3a = m3b
                        m3b = m3c
                        m3c = n3
                        xm3 = xm2
                        xm2 = xm1
                        xm1 = x0
                        x0 = xp1
                        xp1 = xp2
                        xp2 = xp3
                        r_ = F[jr] - r_
                        if bwc >= 0:
                            q_ = Cb[jr, 0] * bv[jr]
                            for kk in range(1, bwc + 1):
                                q_ += Cb[jr, kk] * bv[jr - _u(kk)]
                                q_ += Cb[jr + _u(kk), kk] * bv[jr + _u(kk)]
                            r_ = r_ - q_
                        if nl:
                            r_ = r_ + w[jr]
                        r_ = ((r_ - Lfi[jr, 3] * y3) - Lfi[jr, 2] * y2) - Lfi[jr, 1] * y1
                        y3 = y2
                        y2 = y1
                        y1 = r_
                        y[jr] = r_
                    for jr in range(ulo, ulo if lin3 else uhi):
                        if bw == 3:
                            if refac:
                                s3 = Ai[jr, 3] + G[jr, 3]
                                L3 = s3 * i3
                                d = (Ai[jr, 0] + G[jr, 0]) - (s3 * s3) * i3
                                s2 = (Ai[jr, 2] + G[jr, 2]) - s3 * l21
                                L2 = s2 * i2
                                d -= (s2 * s2) * i2
                                s1 = ((Ai[jr, 1] + G[jr, 1]) - s3 * l12) - s2 * l11
                                L1 = s1 * i1
                                d -= (s1 * s1) * i1
                                if not d > 0.0:
                                    status = 2
                                    info[3] = jr - ulo
                                    break
                                inv = 1.0 / d
                                Lfi[jr, 0] = inv
                                Lfi[jr, 1] = L1
                                Lfi[jr, 2] = L2
                                Lfi[jr, 3] = L3
                                i3 = i2
                                i2 = i1
                                i1 = inv
                                l21 = l11
                                l12 = L2
                                l11 = L1
                            else:
                                L1 = Lfi[jr, 1]
                                L2 = Lfi[jr, 2]
                                L3 = Lfi[jr, 3]
                        elif refac:
                            d = Ai[jr, 0] + G[jr, 0]
                            for kk in range(bw, 0, -1):
                                c = jr - _u(kk)
                                s_ = Ai[jr, kk] + G[jr, kk]
                                for m in range(bw, kk, -1):
                                    s_ -= W[m] * Lfi[c, m - kk]
                                W[kk] = s_
                                Lfi[jr, kk] = s_ * Lfi[c, 0]
                                d -= (s_ * s_) * Lfi[c, 0]
                            if not d > 0.0:
                                status = 2
                                info[3] = jr - ulo
                                break
                            Lfi[jr, 0] = 1.0 / d
                        # the same sums as the loop above, from memory; the later iterations
                        # make them again (X, bv and F are the same): cheaper than a stored rhs
                        r_ = Mb[jr, 0] * X[jr]
                        for kk in range(1, bwm + 1):
                            r_ += Mb[jr, kk] * X[jr - _u(kk)]
                            r_ += Mb[jr + _u(kk), kk] * X[jr + _u(kk)]
                        r_ = F[jr] - r_
                        if bwc >= 0:
                            q_ = Cb[jr, 0] * bv[jr]
                            for kk in range(1, bwc + 1):
                                q_ += Cb[jr, kk] * bv[jr - _u(kk)]
                                q_ += Cb[jr + _u(kk), kk] * bv[jr + _u(kk)]
                            r_ = r_ - q_
                        if nl:
                            r_ = r_ + w[jr]
                        if bw == 3:
                            r_ = ((r_ - L3 * y3) - L2 * y2) - L1 * y1
                            y3 = y2
                            y2 = y1
                            y1 = r_
                        else:
                            for kk in range(bw, 0, -1):
                                r_ -= Lfi[jr, kk] * y[jr - _u(kk)]
                        y[jr] = r_
                    if refac:
                        _clear_tangent(G, top, bot)
                        _row_tangent(G, fdi, fwi, fki, True)
                        have[i] = 1
                    if status:
                        break
                    if it > maxit:      # the refactorisation after the last iteration is done
                        status = 1
                        break
                    if not sep:
                        _clear(w, top, bot)
                    _row_clear(w, fdi)
                    _row_clear(w, dW)
                    # descending: back substitution, v, a; then the pads' trials, tangents and
                    # local residuals D (x_new - x) - (f_new - f)
                    # linear: final now; the next bv, ba, X in place. Newton: final if this
                    # iterate converges (into bv2, ba2, X2; bv, ba kept)
                    bvo, bao, Xo = (bv, ba, X) if not nl else (bv2, ba2, X2)
                    if first:       # two copies: the step start's rows read by the first only
                        _back(bw, True, ulo, uhi, y, Lfi, uo, vo, ao, bvo, bao, Xo, bv, ba, cu, cv,
                              ca, alpha, an, nw0, nwd0, nw1)
                    else:
                        _back(bw, False, ulo, uhi, y, Lfi, uo, vo, ao, bvo, bao, Xo, bv, ba, cu,
                              cv, ca, alpha, an, nw0, nwd0, nw1)
                    if ground:
                        for p in range(k):
                            xn[p] = uo[top[p]]
                            xdn[p] = alpha * xn[p] + lbv[p]
                    else:
                        for p in range(k):
                            xn[p] = uo[top[p]] - uo[bot[p]]
                            xdn[p] = alpha * xn[p] + lbv[p]
                    _pads_trial(inv_tau, prm, ps, xn, xdn, alpha, w0, wd0, w1, fn, kt, ct, tfe, tc,
                                tz, tb, tcw, tdc, tix, True, offsets)
                    residual = 0.0
                    change = 0.0        # the pads' largest force change over the step
                    nan_ = False        # max() skips NaN; the spec's np.max keeps it
                    wsep = sep and kw > 0
                    if wsep:
                        for j in range(kw):
                            for q in range(dW.shape[1]):
                                jx = prow[dW[j, q]]
                                if jx >= 0:
                                    off[jx] = 1.0
                                jx = prow[fdi[j, q]]
                                if jx >= 0:
                                    off[jx] = 1.0
                    for p in range(k):
                        r_ = Dti[p] * (xn[p] - xl[p]) - (fn[p] - f[p])
                        r[p] = r_
                        xl[p] = xn[p]
                        f[p] = fn[p]
                        txd[p] = xdn[p]
                        residual = max(residual, abs(r_) if off[p] == 0.0 else 0.0)
                        change = max(change, abs(fn[p] - fref[p]))
                        nan_ = nan_ or r_ != r_
                    counts[0] += 1
                    if not nl:
                        ready = True
                        break
                    if not sep:
                        _scatter(w, top, bot, r)
                    elif kw > 0:    # B^T r on the wheels' rows only: the others are |r|
                        for j in range(kw):
                            for q in range(dW.shape[1]):
                                jx = dW[j, q]
                                w[jx] = psg[jx] * r[prow[jx]] if prow[jx] >= 0 else 0.0
                                jx = fdi[j, q]
                                w[jx] = psg[jx] * r[prow[jx]] if prow[jx] >= 0 else 0.0
                    if kw > 0:  # the wheels at the new iterate; N'^T k N' du - N^T dG
                        for j in range(kw):
                            tgo[j] = tg[j]
                        _row_values(uo, dW, wW, wv)
                        if nq > 0:
                            _vehicle_trial(wv, oW, rW, wC, vq, vM, vC, vf, vAi[i], vX[i],
                                           vS[i], vSi[i], vwd, alpha, w0, wd0, w1, tg, tk, ty,
                                           tyd, tydd, tdel, tq, vnb, vkb, vJm, vpiv)
                        else:
                            _wheels_trial(wv, oW, rW, wm, wP, wC, ws, alpha, w0, wd0, w1, tg,
                                          tk, ty, tyd, tydd, tdel, twb, twv, twa, tws)
                        _row_values(uo, fdi, fwi, fu2)
                        for j in range(kw):
                            fku[j] = fki[j] * (fu2[j] - fu[j])
                            tgo[j] = tg[j] - tgo[j]
                        _row_scatter(w, fdi, fwi, fku, 1.0)
                        _row_scatter(w, dW, wW, tgo, -1.0)
                    if not sep or kw > 0:
                        if not sep:
                            residual = 0.0
                            for p in range(k):
                                residual = max(residual, abs(w[top[p]]), abs(w[bot[p]]))
                        for j in range(kw):
                            for q in range(dW.shape[1]):
                                residual = max(residual, abs(w[dW[j, q]]), abs(w[fdi[j, q]]))
                                nan_ = nan_ or w[dW[j, q]] != w[dW[j, q]] \
                                    or w[fdi[j, q]] != w[fdi[j, q]]
                                if wsep:
                                    if prow[dW[j, q]] >= 0:
                                        off[prow[dW[j, q]]] = 0.0
                                    if prow[fdi[j, q]] >= 0:
                                        off[prow[fdi[j, q]]] = 0.0
                        if not sep:
                            _clear(w, top, bot)
                        _row_clear(w, fdi)
                        _row_clear(w, dW)
                    if nan_:    # not converged: the spec's residual is NaN (max(NaN, x) = NaN)
                        residual = np.nan
                    if residual <= tol + rtol * change:
                        counts[2] += it
                        counts[3] = max(counts[3], it)
                        stats[0] = residual
                        bv, bv2 = bv2, bv       # uo, vo, ao and these: made in the back sweep
                        ba, ba2 = ba2, ba
                        X, X2 = X2, X
                        ready = True
                        break
                    refac = it == 1 or residual > REFACTOR_RATIO * previous
                    previous = residual
                    if refac:       # done by the next forward sweep
                        counts[1] += 1
                        for p in range(k):
                            Dti[p] = kt[p] + alpha * ct[p]
                        _add_tangent(G, top, bot, Dti)
                        fdi[:] = dW
                        fwi[:] = wW
                        fki[:] = tk
                        _row_tangent(G, fdi, fwi, fki, False)
                    elif it == maxit:
                        status = 1
                        break
                    for p in range(k):
                        r[p] = Dti[p] * xl[p] - f[p]
                    if sep:
                        _store(w, top, bot, r)
                    else:
                        _scatter(w, top, bot, r)
                    if kw > 0:
                        _row_values(uo, fdi, fwi, fu)
                        for j in range(kw):
                            fku[j] = fki[j] * fu[j]
                        _row_scatter(w, fdi, fwi, fku, 1.0)
                        _row_scatter(w, dW, wW, tg, -1.0)
                if status:
                    _clear(w, top, bot)
                    _row_clear(w, fdi)
                    _row_clear(w, dW)
                    info[0] = status
                    info[1] = s
                    info[2] = i
                    stats[3] = residual
                    break
                # commit the pads (NonlinearPads.commit)
                if i == 0:
                    for p in range(k):
                        ps[3, p] = tz[p]
                    for j in range(kw):     # HertzWheels.commit
                        ws[3, j] = ty[j]
                        ws[4, j] = tyd[j]
                    for m in range(nq):     # VehicleWheels.commit
                        vq[3, m] = tq[0, m]
                        vq[4, m] = tq[1, m]
                else:
                    for m in range(nq):
                        vq[0, m] = tq[0, m]
                        vq[1, m] = tq[1, m]
                        vq[2, m] = tq[2, m]
                    for j in range(kw):
                        on = tdel[j] > 0
                        if ws[6, j] != 0.0 and not on:
                            wloss[j] += 1
                        ws[0, j] = ty[j]
                        ws[1, j] = tyd[j]
                        ws[2, j] = tydd[j]
                        ws[5, j] = tdel[j]
                        ws[6, j] = 1.0 if on else 0.0
                    emax = stats[1]
                    emin = stats[2]
                    lost = 0
                    lostg = 0
                    for p in range(k):      # branch-free
                        on = tc[p] != 0.0
                        gone = ps[4, p] != 0.0 and not on
                        if offsets:
                            ispad = prm[11, p] != 0.0
                            lostg += gone and not ispad
                            gone = gone and ispad
                            on = on and ispad       # the pads' extremes: pads only
                        lost += gone
                        ps[0, p] = xl[p]
                        ps[1, p] = txd[p]
                        ps[2, p] = tz[p]
                        ps[4, p] = tc[p]
                        fref[p] = f[p]
                        pmax[p] = max(pmax[p], f[p] + prm[4, p])
                        emax = max(emax, tfe[p] if on else -np.inf)
                        emin = min(emin, tfe[p] if on else np.inf)
                    counts[4] += lost
                    counts[5] += lostg
                    stats[1] = emax
                    stats[2] = emin
            if status:
                break
            cur = 1 - cur           # the new state becomes the current one
            ro = rows[s]
            if ro < 0:
                continue
            for q in range(rec.shape[0]):
                out[ro, q] = S[cur, 0, rec[q]]
            if outv.shape[0] > 0:
                for q in range(rec.shape[0]):
                    outv[ro, q] = S[cur, 1, rec[q]]
            if wout.shape[0] > 0:
                for j in range(kw):
                    wout[ro, 0, j] = ws[0, j]
                    wout[ro, 1, j] = ws[5, j]
                for m in range(vbd.shape[0]):   # VehicleWheels.recorded: packed after them
                    wout[ro, 2 + m // kw, m % kw] = vq[2, vbd[m]]
            if pout.shape[0] > 0:
                for p in range(k):
                    pout[ro, p] = f[p] + prm[4, p]
        for j in range(N):
            U[j] = S[cur, 0, j]
            V[j] = S[cur, 1, j]
            Acc[j] = S[cur, 2, j]

    return advance, ldl

class CompiledBandStepper(BatheStepper):
    """:class:`BatheStepper` whose steps run in one compiled kernel (see the module notes).

    Same constructor, attributes (``u, v, a, t_s, n_steps, n_solves, n_factorizations,
    n_iterations, max_substep_iterations, last_residual_N``), methods, results and errors
    (:class:`~railpad_sim.solve.bathe.StepConvergenceError`) as the plain stepper, to rounding; one
    case only. The state ``u, v, a``, the load and the internal force's state (for
    :class:`NonlinearPads`: ``x, xd, z, z_mid, contact`` and its counters ``separations``,
    ``max_elastic_N``, ``min_elastic_N``, ``peak_N``; for :class:`HertzWheels`: ``y, yd, ydd,
    y_mid, yd_mid, delta_m, in_contact, losses_of_contact``) are read at every :meth:`advance`
    and written back after it, so assigning them between calls is honoured and callers read
    them as with the plain stepper. The wheels' geometry is tabulated ahead (a function of time
    only: their positions, the rail rows and the roughness must not be changed during a run).
    ``force`` may be replaced by any load :func:`unsupported_reason` accepts.
    """

    def __init__(self, system: DynamicSystem, dt_s: float, force, *, u0=None, v0=None,
                 t0_s: float = 0.0, gamma: float = 0.5, residual_tolerance_N: float = 1e-6,
                 relative_tolerance: float = 1e-3, max_iterations: int = 25):
        if not AVAILABLE:
            raise RuntimeError(f"compiled stepper unavailable: {REASON}")
        reason = unsupported_reason(system, force)
        if reason:
            raise TypeError(f"CompiledBandStepper cannot run this case: {reason}")
        n, P = system.n_dofs, system.bandwidth
        self._P = P             # the padding (a property that scans the pads: read once)
        C = system.damping_band
        bwc = -1 if not np.any(C) else C.shape[0] - 1
        self._advance, self._ldl = _kernels(P, system.mass_band.shape[0] - 1, bwc,
                                            _gaps(system) is not None)
        super().__init__(system, dt_s, force, u0=u0, v0=v0, t0_s=t0_s, gamma=gamma,
                         residual_tolerance_N=residual_tolerance_N,
                         relative_tolerance=relative_tolerance, max_iterations=max_iterations)
        self._Mb = _rows(system.mass_band, n, P)
        self._Cb = _rows(C, n, P)
        self._A = np.stack([_rows(ab, n, P) for ab in self._linear])
        self._G = np.zeros_like(self._A[0])
        self._Lf = np.zeros_like(self._A)
        self._have = np.zeros(2, dtype=np.int64)
        for i, chol in enumerate(self._chol):      # linear: factored by BatheStepper.__init__
            if chol is not None:
                self._Lf[i] = chol
                self._have[i] = 1
        F = system.internal
        if F is None:
            self._inv_tau, self._prm = 0.0, np.zeros((_ROWS, 0))
            top = bot = np.zeros(0, dtype=np.int64)
        else:
            packs = [_PACKERS[type(part)](part) for part in _parts(F)]
            self._inv_tau = next((t for t, _ in packs if t is not None), 0.0)
            self._prm = np.ascontiguousarray(np.concatenate([m for _, m in packs], axis=1))
            top = F.top + P
            bot = np.where(F.bottom >= 0, F.bottom + P, 0)      # ground: padding row 0
        self._top = np.ascontiguousarray(top, dtype=np.uint64)
        self._bot = np.ascontiguousarray(bot, dtype=np.uint64)
        self._Dt = np.zeros((2, self._top.size))
        self._rules = np.array([(r.alpha, r.w0, r.wd0, r.w1) for r in self.rules])
        W = _wheels(system)
        kw = 0 if W is None else W.wheels.n_wheels
        self._fd = np.zeros((2, kw, 4), dtype=np.int64)   # rows and tangents in each factor
        self._fw = np.zeros((2, kw, 4))
        self._fk = np.zeros((2, kw))
        self._tables: dict = {}     # time-only tables: _ahead

    def _factor(self, ab: np.ndarray):
        """The kernel's ``L D L^T`` factor (padded rows) of a linear effective band."""
        P = self._P
        T = _rows(ab, ab.shape[1], P)
        Lf = np.zeros_like(T)
        row = self._ldl(T, Lf, P, T.shape[0] - P)
        if row >= 0:
            raise np.linalg.LinAlgError(f"{row - P + 1}-th leading minor not positive definite")
        self.n_factorizations += 1
        return Lf

    def moved(self) -> None:
        """:meth:`BatheStepper.moved`; the tables of time alone (the wheels' rows) are made
        again too."""
        super().moved()
        if not self.system.linear:
            self._have[:] = 0
        self._tables.clear()

    # -- the load ---------------------------------------------------------------------------
    @property
    def force(self):
        return self._force

    @force.setter
    def force(self, force) -> None:
        terms = _load_terms(force, self.system.n_dofs)
        if isinstance(terms, str):
            raise TypeError(f"CompiledBandStepper cannot take this load: {terms}; use "
                            "BatheStepper")
        self._force = force

    def _load_table(self):
        """(dofs, kinds, params) of the load, read now (its attributes may have changed)."""
        terms = _load_terms(self._force, self.system.n_dofs)
        if isinstance(terms, str):
            raise TypeError(f"CompiledBandStepper cannot take this load: {terms}")
        P = self._P
        dofs = np.array([t[0] + P for t in terms], dtype=np.int64)
        kinds = np.array([t[1] for t in terms], dtype=np.int64)
        par = np.array([t[2] for t in terms], dtype=float).reshape(len(terms), 4)
        base = np.zeros(self.system.n_dofs + 2 * P)
        base[P:P + self.system.n_dofs] = _constant_part(self._force, self.system.n_dofs)
        return dofs, kinds, par, base

    def _times(self, m: int) -> np.ndarray:
        """(m, 2): both sub-step end times of the next m steps, as :meth:`BatheStepper.step`."""
        t = self._t0_s + (self.n_steps + np.arange(m)) * self.dt_s
        return np.stack([t + self.gamma * self.dt_s, t + self.dt_s], axis=1)

    def _moving_table(self, n: int):
        """Padded dofs and nodal forces ``N^T P`` (n, 2, k, 4) of the load's moving forces."""
        parts = _moving_parts(self._force)
        P = self._P
        if not parts:
            return np.zeros((n, 2, 0, 4), dtype=np.int64), np.zeros((n, 2, 0, 4))

        def build(m):
            times = self._times(m).reshape(-1)
            dofs, forces = [], []
            for p in parts:
                x = p.wheels.positions_at(times)
                d, w = p.points.rows(x.reshape(-1))
                k = p.wheels.n_wheels
                dofs.append(np.where(d >= 0, d + P, 0).reshape(m, 2, k, 4))
                forces.append((w * np.repeat(p.wheels.loads[None, :], 2 * m, axis=0).reshape(
                    -1)[:, None]).reshape(m, 2, k, 4))
            return np.concatenate(dofs, axis=2), np.concatenate(forces, axis=2)
        return self._ahead("moving", n, build)

    def _ahead(self, name: str, n: int, build):
        """Steps ``n_steps .. n_steps + n`` of a table of time alone (``build(m)``: arrays
        ``(m, ...)`` from the present step on), built :data:`WHEEL_TABLE_STEPS` steps at a time
        and kept while the times (``t0_s, dt_s, gamma``) and the load stay."""
        key = (self._t0_s, self.dt_s, self.gamma, self._force)
        c = self._tables.get(name)
        if c is None or c[0] != key or not c[1] <= self.n_steps <= self.n_steps + n <= c[2]:
            m = max(n, WHEEL_TABLE_STEPS)
            c = self._tables[name] = (key, self.n_steps, self.n_steps + m,
                                      tuple(np.ascontiguousarray(x) for x in build(m)))
        a = slice(self.n_steps - c[1], self.n_steps - c[1] + n)
        return tuple(x[a] for x in c[3])

    def _wheel_table(self, n: int):
        """The wheels' rows (padded dofs), weights, roughness and rail offset at both sub-step
        times of the next n steps (the times :meth:`BatheStepper.step` uses), and their state."""
        W, P = _wheels(self.system), self._P
        if W is None:
            z = np.zeros((n, 2, 0))
            return (np.zeros((n, 2, 0, 4), dtype=np.int64), np.zeros((n, 2, 0, 4)), z, z,
                    np.zeros(0), np.zeros(0), 1.0, np.zeros((7, 0)), np.zeros(0, dtype=np.int64),
                    *self._vehicle_arrays(None, 0))
        k = W.wheels.n_wheels

        def build(m):
            dofs, weights, r, off = W.table(self._times(m).reshape(-1))
            return (np.where(dofs >= 0, dofs + P, 0).reshape(m, 2, k, 4),
                    weights.reshape(m, 2, k, 4), r.reshape(m, 2, k), off.reshape(m, 2, k))
        rows = self._ahead("wheels", n, build)
        state = np.array([W.y, W.yd, W.ydd, W.y_mid, W.yd_mid, W.delta_m, W.in_contact],
                         dtype=float).reshape(7, k)
        return (*rows, W.mass_kg,
                np.ascontiguousarray(W.P, dtype=float), float(W.C), state,
                W.losses_of_contact.astype(np.int64),
                *self._vehicle_arrays(W if isinstance(W, VehicleWheels) else None, k))

    def _vehicle_arrays(self, W: VehicleWheels | None, k: int) -> tuple:
        """The kernel's vehicle arrays (:func:`_vehicle_trial`): committed state (5, nq), M, C,
        gravity, per sub-step rule ``A^-1``, ``A^-1 P^T``, S, ``S^-1``, the wheelsets' and the
        bodies' dofs; empty (nq = 0) for independent wheels."""
        if W is None:
            z2, z3 = np.zeros((2, 0, 0)), np.zeros((2, 0, k))
            return (np.zeros((5, 0)), np.zeros((0, 0)), np.zeros((0, 0)), np.zeros(0), z2, z3,
                    np.zeros((2, k, k)), np.zeros((2, k, k)), np.zeros(k, dtype=np.int64),
                    np.zeros(0, dtype=np.int64))
        mats = []
        for rule in self.rules:
            a = rule.alpha
            A = a * a * W.M + a * W.Cv + W.K
            _, X, S, Si, _ = W._rule(rule)
            mats.append((np.linalg.inv(A), X, S, Si))
        state = np.ascontiguousarray(np.stack([W.q, W.qd, W.qdd, W.q_mid, W.qd_mid]))
        return (state, np.ascontiguousarray(W.M), np.ascontiguousarray(W.Cv),
                np.ascontiguousarray(W.f, dtype=float),
                *(np.ascontiguousarray(np.stack([m[q] for m in mats])) for q in range(4)),
                np.ascontiguousarray(W.wdofs, dtype=np.int64),
                np.ascontiguousarray(W.vehicle.body_dofs, dtype=np.int64))

    # -- stepping -----------------------------------------------------------------------------
    def step(self) -> None:
        """Advance one step of ``dt_s``."""
        self.advance(1)

    def advance(self, n: int, record_dofs=None) -> np.ndarray | None:
        """Take ``n`` steps in one compiled call; with ``record_dofs`` return ``u[record_dofs]``
        after every step, shape ``(n,) + u[record_dofs].shape`` (as :meth:`BatheStepper.advance`).
        """
        return self._run(n, record_dofs, False)

    def advance_with_rates(self, n: int, record_dofs) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`BatheStepper.advance_with_rates` in one compiled call."""
        return self._run(n, record_dofs, True)

    def advance_recording(self, n: int, record_dofs, *, bodies: bool = False,
                          internal: bool = False, steps=None):
        """:meth:`BatheStepper.advance_recording` in one compiled call."""
        if bodies and _wheels(self.system) is None:
            raise ValueError("advance_recording: bodies=True but the system has no attached "
                             "bodies")
        if internal and self.system.internal is None:
            raise ValueError("advance_recording: internal=True but the system has no internal "
                             "force")
        return self._run(n, record_dofs, True, bodies=bodies, internal=internal, steps=steps,
                         all_four=True)

    def _run(self, n: int, record_dofs, record_rates: bool, bodies: bool = False,
             internal: bool = False, steps=None, all_four: bool = False):
        n = int(n)
        if n < 0:
            raise ValueError(f"n = {n!r} is not allowed: >= 0")
        rows = recorded_rows(n, steps)
        r = n if steps is None else int(np.count_nonzero(rows >= 0))
        if COMPILE_SECONDS is None:
            warmup()
        nd, P = self.system.n_dofs, self._P
        inner = slice(P, P + nd)
        if record_dofs is None:
            idx = None
            rec = np.zeros(0, dtype=np.int64)
        else:
            idx = np.arange(nd)[record_dofs]
            rec = np.ascontiguousarray(idx.ravel(), dtype=np.int64) + P
        state = []
        for x in (self.u, self.v, self.a):
            xp = np.zeros(nd + 2 * P)
            xp[inner] = x
            state.append(xp)
        F, Gp = _pads(self.system), _gaps(self.system)
        k = self._top.size
        ps = np.zeros((5, k))
        stats = np.array([self.last_residual_N, -np.inf, np.inf, 0.0])
        counts = np.array([0, 0, 0, self.max_substep_iterations, 0, 0], dtype=np.int64)
        fref = np.zeros(k)
        pmax = np.full(k, -np.inf)
        at = {}         # each part's columns of the table, in the order of its parts
        start = 0
        for part in _parts(self.system.internal):
            at[type(part)] = slice(start, start + part.top.size)
            start += part.top.size
        if F is not None:
            c = at[NonlinearPads]
            ps[0, c], ps[1, c], ps[2, c], ps[3, c], ps[4, c] = F.x, F.xd, F.z, F.z_mid, \
                F.contact
            fref[c] = F.current_force()
            stats[1], stats[2] = F.max_elastic_N, F.min_elastic_N
            counts[4] = F.separations
            pmax[c] = F.peak_N
        if Gp is not None:
            c = at[BallastGaps]
            ps[4, c] = Gp.contact
            fref[c] = Gp.current_force()
            counts[5] = Gp.separations
        out = np.empty((r, rec.size))
        outv = np.empty((r if record_rates else 0, rec.size))
        W = _wheels(self.system)
        rows_w = 2 + W.body_rows if isinstance(W, VehicleWheels) else 2
        wout = np.zeros((r, rows_w, W.y.size) if bodies and W is not None else (0, 2, 0))
        pout = np.empty((r, k) if internal else (0, k))
        info = np.zeros(4, dtype=np.int64)
        wheels = self._wheel_table(n)
        self._advance(n, int(self.n_steps), float(self._t0_s), float(self.dt_s),
                      float(self.gamma), self._rules, self._Mb, self._Cb, self._A, self._Lf,
                      self._G, *state, *self._load_table(), *self._moving_table(n), self._top,
                      self._bot, self._inv_tau,
                      self._prm, ps,
                      self._have, self._Dt, float(self.residual_tolerance_N),
                      float(self.relative_tolerance), fref, int(self.max_iterations), counts,
                      stats, *wheels, self._fd, self._fw, self._fk, pmax, rec, rows, out, outv,
                      wout, pout, info)
        done = n if info[0] == _OK else int(info[1])
        self.u, self.v = state[0][inner].copy(), state[1][inner].copy()
        if done:
            self.a = state[2][inner].copy()
        self.n_steps += done
        self.n_solves += int(counts[0])
        self.n_factorizations += int(counts[1])
        self.n_iterations += int(counts[2])
        self.max_substep_iterations = int(counts[3])
        self.last_residual_N = float(stats[0])
        for i in range(2):
            if self._have[i]:
                self._chol[i], self._d[i] = self._Lf[i], self._Dt[i].copy()
        if F is not None:
            c = at[NonlinearPads]
            F.x, F.xd, F.z, F.z_mid = (ps[q, c].copy() for q in range(4))
            F.contact = ps[4, c] != 0.0
            if done:
                F.remember_force(fref[c])   # the accepted trial's, as NonlinearPads.commit
            F.separations = int(counts[4])
            F.max_elastic_N, F.min_elastic_N = float(stats[1]), float(stats[2])
            F.peak_N = pmax[c]
        if Gp is not None:
            c = at[BallastGaps]
            Gp.contact = ps[4, c] != 0.0
            if done:
                Gp.f = fref[c].copy()
            Gp.separations = int(counts[5])
            Gp._trial = None
        W = _wheels(self.system)
        if W is not None:
            ws = wheels[7]
            W.y, W.yd, W.ydd, W.y_mid, W.yd_mid, W.delta_m = (ws[q].copy() for q in range(6))
            W.in_contact = ws[6] != 0.0
            W.losses_of_contact = wheels[8]
            W._trial = None
            if isinstance(W, VehicleWheels):
                vq = wheels[9]
                W.q, W.qd, W.qdd, W.q_mid, W.qd_mid = (vq[q].copy() for q in range(5))
                W._vtrial = None
        if info[0] == _NOT_CONVERGED:
            t, i = self.t_s, int(info[2])
            raise StepConvergenceError(self.n_steps + 1, t + self.gamma * self.dt_s if i == 0
                                       else t + self.dt_s, i, float(stats[3]),
                                       self.max_iterations, self.residual_tolerance_N,
                                       self.relative_tolerance)
        if info[0] == _NOT_POSITIVE_DEFINITE:
            raise np.linalg.LinAlgError(f"{int(info[3]) + 1}-th leading minor not positive "
                                        f"definite (time step {self.n_steps + 1})")
        if all_four:
            assert idx is not None
            return (out.reshape((r,) + idx.shape), outv.reshape((r,) + idx.shape),
                    wout if bodies else None, pout if internal else None)
        if idx is None:
            return None
        if record_rates:
            return out.reshape((r,) + idx.shape), outv.reshape((r,) + idx.shape)
        return out.reshape((r,) + idx.shape)


def warmup() -> float:
    """Compile (or load from the on-disk cache) the kernel; seconds taken the first time.

    Later calls return the first call's figure. Raises RuntimeError when unavailable.
    """
    global COMPILE_SECONDS
    if COMPILE_SECONDS is not None:
        return COMPILE_SECONDS
    if not AVAILABLE:
        raise RuntimeError(f"compiled stepper unavailable: {REASON}")
    start = time.perf_counter()
    COMPILE_SECONDS = 0.0           # advance() below must not come back here
    try:
        n = 4
        ab = np.zeros((2, n))
        ab[0], ab[1, :n - 1] = 2.0, -0.5
        pads = NonlinearPads(PadLaw(), [1, 2], 1.0)
        for F in (None, pads):
            system = DynamicSystem(ab, ab * 0.0, ab * 1e7, F)
            CompiledBandStepper(system, 1e-3, HarmonicPointLoad(n, 1, 1.0, 10.0)).advance(2, 1)
    except BaseException:
        COMPILE_SECONDS = None
        raise
    COMPILE_SECONDS = time.perf_counter() - start
    return COMPILE_SECONDS
