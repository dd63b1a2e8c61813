"""Bathe & Irfan-Baig (2005) composite implicit time integration: the executable specification.

Integrates ``M a + C v + K u + F(u, v) = f(t)`` (:class:`railpad_sim.solve.system.DynamicSystem`).
Each step of length ``dt`` is a trapezoidal-rule sub-step to ``t + gamma dt`` followed by a
three-point Euler-backward sub-step to ``t + dt`` (:class:`~railpad_sim.solve.system.SubStep` states
both rules). With ``gamma = 0.5`` the scheme is second-order accurate and unconditionally
stable, with numerical damping of unresolved high-frequency modes.

Linear systems: both effective matrices ``alpha^2 M + alpha C + K`` are constant for a constant
step and are Cholesky-factored once, in band form. The state may be one case ``(n,)`` or many
cases advanced together ``(n, m)``.

Nonlinear systems (an internal force ``F``, one case): each sub-step solves
``R(u) = rhs - A u - B^T F(B u, B v(u)) = 0`` (``v = alpha u + beta``) by modified Newton.
The iteration matrix ``T = A + B^T diag(D) B`` holds the consistent tangent
``D = dF/dx + alpha dF/dx'`` of the last refactorisation; it is refactored when an iteration
reduces the residual by less than :data:`REFACTOR_RATIO` (the next iteration is a full Newton step)
and after a first iteration that has not converged. Each sub-step's iteration starts from
the Taylor prediction ``u + h v + h^2 a / 2`` of its end state (:func:`_predict`). Small motions
thus run on one factorisation, one iteration per sub-step; large ones converge quadratically.
Because ``T u_{k+1} = T u_k + R(u_k)``, the iterate is ``T^-1 (rhs + B^T (D x_k - F_k))`` and
the new residual is ``B^T (D (x_{k+1} - x_k) - (F_{k+1} - F_k))``: no product with A is formed, and
the residual is exact up to the solve's rounding. Convergence: the largest residual force at
most ``residual_tolerance_N + relative_tolerance * dF``, ``dF`` the largest change of a local
(pad) force over the step so far; else :class:`StepConvergenceError` after ``max_iterations``.
The relative part (default 1e-3) keeps large motions from iterating to an absolute 1e-6 N:
measured on 200 bays at 100 kN + 10-30 kN at 500 Hz, it changes the response by at most
2e-5 of its dynamic amplitude (two orders below the scheme's own error at 40 steps a period)
and takes 1.1-1.3 iterations and 0.2-0.55 refactorisations per sub-step instead of 2 and 1;
near rest ``dF`` vanishes and the absolute tolerance decides.

Attached bodies (:class:`~railpad_sim.solve.system.AttachedBodies`: wheels on Hertz springs at
moving contact points). Body j has its own dof ``y_j`` outside the band, mass ``m_j``, and touches
the band at ``w_j = N_j(t) u`` (the Hermite row of the element under the contact); its contact force
``F_c(delta)``, ``delta = y_j - w_j + r_j(t)``. Within a sub-step ``y'' = alpha^2 y + known``, so
the wheel's equation ``m y'' + F_c = P`` reads ``s y + F_c(y - w + r) = g`` with ``s = m alpha^2``
and ``g`` known: for a given ``w`` it has one solution ``y(w)`` (``F_c`` does not decrease), which
the body finds itself (:meth:`AttachedBodies.evaluate`). Eliminating ``y`` this way is the Schur
complement of the coupled Newton system ``[[T + k_c N^T N, -k_c N^T], [-k_c N, s + k_c]]``, taken
exactly: the band sees the local force ``G(w) = -F_c`` on the row N with tangent ``dG/dw = k_c s /
(s + k_c)`` (the contact spring in series with the wheel's inertia over the step, >= 0), a rank-1
4x4 block on the element's dofs, inside the band. So an attached body is one more local coordinate
of the same iteration, with a row that moves: ``T = A + B^T diag(D) B + sum_j k_j N'_j^T N'_j``
holds the rows ``N'`` and tangents ``k`` of its last refactorisation (``N'`` lags ``N(t)`` between
refactorisations, which only slows convergence, never changes the converged answer). With ``T u_k``
expanded, the iterate is ``T^-1 (rhs + B^T (D x_k - F_k) + sum_j N'_j^T k_j N'_j u_k - N^T G_k)``
and the new residual ``B^T (D dx - dF) + sum_j N'_j^T k_j N'_j du - N^T dG``: still no product with
A. The rows are those at the sub-step's end time (the load acts where the wheel is at that time).
"""
from __future__ import annotations

import dataclasses

import numpy as np
from scipy.linalg import cho_solve_banded, cholesky_banded

from railpad_sim.errors import RailpadSimError
from railpad_sim.model.banded import matvec
from railpad_sim.model.params import ParamGroup, param
from railpad_sim.solve.loads import Load, as_load
from railpad_sim.solve.system import (
    DynamicSystem,
    SubStep,
    add_pair_tangent,
    add_row_tangent,
    local,
    row_scatter,
    row_values,
    scatter,
)

#: refactor the iteration matrix after a first iteration that has not converged, and after any
#: later one that leaves more than this share of the previous residual
REFACTOR_RATIO = 0.1


@dataclasses.dataclass(frozen=True)
class NewtonStepSettings(ParamGroup):
    """Convergence criteria of the Newton iteration in each time step (nonlinear systems)."""

    section = "integration"

    residual_tolerance_N: float = param(
        1e-6, "largest out-of-balance force allowed at the end of each sub-step (N)",
        low=0.0, low_open=True, high=1e6)
    relative_tolerance: float = param(
        1e-3, "and out-of-balance force allowed relative to the largest change of a pad's force "
        "over the step (-): 0 = the absolute tolerance alone", low=0.0, high=0.5)
    max_iterations: int = param(25, "Newton iterations per sub-step before the step fails (-)",
                                low=1, high=1000)

    def kwargs(self) -> dict:
        return {"residual_tolerance_N": self.residual_tolerance_N,
                "relative_tolerance": self.relative_tolerance,
                "max_iterations": self.max_iterations}


class StepConvergenceError(RailpadSimError):
    """A time step's Newton iteration did not converge."""

    def __init__(self, step: int, t_s: float, substep: int, residual_N: float, iterations: int,
                 tolerance_N: float, relative_tolerance: float = 0.0):
        self.step, self.t_s, self.residual_N = step, t_s, residual_N
        allowed = f"{tolerance_N:g} N" + (f" + {relative_tolerance:g} x the pads' force change"
                                          if relative_tolerance else "")
        super().__init__(
            f"time step {step} (t = {t_s:.9g} s, sub-step {substep + 1} of 2) did not converge in "
            f"{iterations} Newton iterations: residual {residual_N:.3g} N, allowed {allowed} "
            "(integration.residual_tolerance_N, relative_tolerance, max_iterations)")


def substeps(dt_s: float, gamma: float) -> tuple[SubStep, SubStep]:
    """The two sub-step rules of the Bathe scheme for step ``dt_s`` and split ``gamma``."""
    h = gamma * dt_s
    b1 = 2.0 / h
    c1 = (1 - gamma) / (gamma * dt_s)
    c2 = -1.0 / ((1 - gamma) * gamma * dt_s)
    c3 = (2 - gamma) / ((1 - gamma) * dt_s)
    return (SubStep(0, b1, -b1, -1.0, 0.0), SubStep(1, c3, c1, 0.0, c2))


def _predict(u, v, a, h: float):
    """Newton's start for a sub-step of length ``h``: the Taylor polynomial ``u + h v + h^2 a / 2``
    (error O(h^3): the iteration then corrects a small error, mostly in one iteration)."""
    return u + h * v + (0.5 * h * h) * a


class BatheStepper:
    """State ``(t_s, u, v, a)``, :meth:`step`, :meth:`advance`, counters.

    ``u`` (m, rad), ``v`` and ``a`` on the free dofs. The initial acceleration is made consistent
    with the equation of motion at ``t0``. Counters: ``n_steps``, ``n_solves`` (triangular solve
    pairs), ``n_factorizations``; nonlinear systems also ``n_iterations`` (Newton iterations,
    all sub-steps), ``max_substep_iterations`` and ``last_residual_N``.
    """

    def __init__(self, system: DynamicSystem, dt_s: float, force, *, u0=None, v0=None,
                 t0_s: float = 0.0, gamma: float = 0.5, residual_tolerance_N: float = 1e-6,
                 relative_tolerance: float = 1e-3,
                 max_iterations: int = 25):
        if not (np.isfinite(dt_s) and dt_s > 0):
            raise ValueError(f"dt_s = {dt_s!r} is not allowed: a finite number > 0")
        if not 0.0 < gamma < 1.0:
            raise ValueError(f"gamma = {gamma!r} is not allowed: 0 < gamma < 1")
        if not (np.isfinite(residual_tolerance_N) and residual_tolerance_N > 0):
            raise ValueError(f"residual_tolerance_N = {residual_tolerance_N!r} is not allowed: "
                             "a finite number > 0")
        self.system, self.dt_s, self.gamma = system, float(dt_s), float(gamma)
        self.force = force
        self.residual_tolerance_N = float(residual_tolerance_N)
        if not (np.isfinite(relative_tolerance) and 0 <= relative_tolerance < 1):
            raise ValueError(f"relative_tolerance = {relative_tolerance!r} is not allowed: "
                             "0 <= value < 1")
        self.relative_tolerance = float(relative_tolerance)
        self.max_iterations = int(max_iterations)
        self.n_steps = self.n_solves = self.n_factorizations = 0
        self.n_iterations = self.max_substep_iterations = 0
        self.last_residual_N = 0.0
        self._t0_s = float(t0_s)
        self.rules = substeps(self.dt_s, self.gamma)
        self._linear = [system.effective_band(r.alpha ** 2, r.alpha) for r in self.rules]
        self._chol_m: tuple[np.ndarray, bool] | None = None     # M's Cholesky factor
        self._chol: list = [None, None]
        self._d: list = [None, None]
        self._rows: list = [None, None]   # attached bodies: (dofs, weights, k) factored in
        f0 = self._nodal(self._t0_s)
        shape = f0.shape
        if not system.linear and len(shape) != 1:
            raise ValueError("a nonlinear system runs one case at a time (an (n,) state)")
        self.u = np.zeros(shape) if u0 is None else np.array(u0, dtype=float).reshape(shape)
        self.v = np.zeros(shape) if v0 is None else np.array(v0, dtype=float).reshape(shape)
        if not system.linear:
            self._start_internal()
        else:
            self._chol = [self._factor(ab) for ab in self._linear]
        self.a = self.consistent_acceleration(f0)

    # -- pieces -------------------------------------------------------------------------------
    @property
    def force(self) -> Load:
        return self._force

    @force.setter
    def force(self, force) -> None:
        self._force = as_load(force)

    def _nodal(self, t: float) -> np.ndarray:
        return np.asarray(self._force.nodal(t), dtype=float)

    def _factor(self, ab: np.ndarray):
        self.n_factorizations += 1
        return cholesky_banded(ab, lower=True), True

    def _solve(self, chol, rhs):
        self.n_solves += 1
        return cho_solve_banded(chol, rhs, check_finite=False)

    def _cv(self, x):
        return matvec(self.system.damping_band, x)

    def _start_internal(self) -> None:
        F, W = self.system.internal, self.system.attached
        if F is not None:
            F.start(local(self.u, F.top, F.bottom), local(self.v, F.top, F.bottom))
        if W is not None:
            dofs, weights = W.rows(self.t_s)
            W.start(row_values(self.u, dofs, weights), row_values(self.v, dofs, weights), self.t_s)

    def internal_force(self) -> np.ndarray:
        """``B^T F + N^T G`` (N) at the current state (zeros for a linear system)."""
        F, W = self.system.internal, self.system.attached
        out = np.zeros_like(self.u)
        if F is not None:
            out += scatter(self.u.size, F.top, F.bottom, F.current_force())
        if W is not None:
            dofs, weights = W.rows(self.t_s)
            out += row_scatter(self.u.size, dofs, weights, W.current_force())
        return out

    def consistent_acceleration(self, f: np.ndarray) -> np.ndarray:
        """``M^-1 (f - C v - K u - F)`` for the current ``u``, ``v`` and internal state."""
        if self._chol_m is None:
            self._chol_m = cholesky_banded(self.system.mass_band, lower=True), True
            self.n_factorizations += 1
        r = f - self._cv(self.v) - matvec(self.system.stiffness_band, self.u) \
            - self.internal_force()
        return cho_solve_banded(self._chol_m, r, check_finite=False)

    def restart_internal(self) -> None:
        """Set the internal force's state from the current ``u, v`` (its :meth:`start`) and make
        the acceleration consistent; for a state put in by hand."""
        if not self.system.linear:
            self._start_internal()
        self.a = self.consistent_acceleration(self._nodal(self.t_s))

    def moved(self) -> None:
        """The state was moved by hand, the attached bodies' rows with it (a travelling
        window's shift, :mod:`railpad_sim.solve.window`): the iteration matrices, which hold
        the tangents at the old places, are refactored at the next sub-step. The linear parts
        (the system's bands) stay."""
        if not self.system.linear:
            self._chol = [None, None]

    @property
    def t_s(self) -> float:
        """Simulated time (s): exactly ``t0_s + n_steps * dt_s``."""
        return self._t0_s + self.n_steps * self.dt_s

    # -- one sub-step ---------------------------------------------------------------------------
    def _substep(self, rule: SubStep, t_new: float, u0, v0, a0, u1, v1, guess=None):
        bv = rule.beta(u0, v0, u1)               # v_new = alpha u_new + bv
        ba = rule.beta(v0, a0, v1)               # a_new = alpha v_new + ba
        M = self.system.mass_band
        rhs = self._nodal(t_new) - matvec(M, rule.alpha * bv + ba) - self._cv(bv)
        if self.system.linear:
            u = self._solve(self._chol[rule.index], rhs)
        else:
            u = self._newton(rule, t_new, rhs, guess, bv)
        v = rule.alpha * u + bv
        return u, v, rule.alpha * v + ba

    def _newton(self, rule: SubStep, t_new: float, rhs, guess, bv):
        pads = _PadTerm(self.system.internal, rule, bv)
        bodies = _BodyTerm(self.system.attached, rule, t_new)
        i, n = rule.index, rhs.shape[0]
        u = guess
        pads.trial(u)
        bodies.trial(u)
        if self._chol[i] is None:
            self._refactor(i, pads, bodies)
        residual, previous = np.inf, np.inf
        for it in range(1, self.max_iterations + 1):
            d, rows = self._d[i], self._rows[i]
            u_new = self._solve(self._chol[i], rhs + pads.iterate_rhs(n, d)
                                + bodies.iterate_rhs(n, rows, u))
            r = pads.residual(n, d, u_new) + bodies.residual(n, rows, u_new - u, u_new)
            residual = float(np.max(np.abs(r), initial=0.0))
            u = u_new
            if residual <= self.residual_tolerance_N + self.relative_tolerance * pads.change():
                self.n_iterations += it
                self.max_substep_iterations = max(self.max_substep_iterations, it)
                self.last_residual_N = residual
                pads.commit()
                bodies.commit()
                return u
            if it == 1 or residual > REFACTOR_RATIO * previous:
                self._refactor(i, pads, bodies)
            previous = residual
        raise StepConvergenceError(self.n_steps + 1, t_new, i, residual, self.max_iterations,
                                   self.residual_tolerance_N, self.relative_tolerance)

    def _refactor(self, i: int, pads: _PadTerm, bodies: _BodyTerm) -> None:
        ab = self._linear[i].copy()
        self._d[i] = pads.add_tangent(ab)
        self._rows[i] = bodies.add_tangent(ab)
        self._chol[i] = self._factor(ab)

    # -- stepping ---------------------------------------------------------------------------------
    def step(self) -> None:
        """Advance one step of ``dt_s``."""
        t, dt, g = self.t_s, self.dt_s, self.gamma
        u0, v0, a0 = self.u, self.v, self.a
        r1, r2 = self.rules
        h1, h2 = g * dt, (1 - g) * dt
        u1, v1, a1 = self._substep(r1, t + h1, u0, v0, a0, None, None,
                                   _predict(u0, v0, a0, h1))
        self.u, self.v, self.a = self._substep(r2, t + dt, u0, v0, a0, u1, v1,
                                               _predict(u1, v1, a1, h2))
        self.n_steps += 1

    def advance(self, n: int, record_dofs=None) -> np.ndarray | None:
        """Take ``n`` steps; with ``record_dofs`` return ``u[record_dofs]`` after every step.

        The returned array has shape ``(n,) + u[record_dofs].shape``; sample k belongs to time
        ``t_s_before + (k + 1) dt_s``.
        """
        out = None
        if record_dofs is not None:
            out = np.empty((n,) + self.u[record_dofs].shape)
        for k in range(n):
            self.step()
            if out is not None:
                out[k] = self.u[record_dofs]
        return out

    def advance_with_rates(self, n: int, record_dofs) -> tuple[np.ndarray, np.ndarray]:
        """Take ``n`` steps; return ``(u[record_dofs], v[record_dofs])`` after every step, each
        shaped as :meth:`advance` returns it."""
        out, outv, _, _ = self.advance_recording(n, record_dofs)
        return out, outv

    def advance_with_bodies(self, n: int, record_dofs
                            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Take ``n`` steps; return ``u[record_dofs]``, ``v[record_dofs]`` (as
        :meth:`advance_with_rates`) and the attached bodies'
        :meth:`~railpad_sim.solve.system.AttachedBodies.recorded` outputs, ``(n, q, k)``, after
        every step."""
        if self.system.attached is None:
            raise ValueError("advance_with_bodies: the system has no attached bodies")
        out, outv, bodies, _ = self.advance_recording(n, record_dofs, bodies=True)
        assert bodies is not None
        return out, outv, bodies

    def advance_recording(self, n: int, record_dofs, *, bodies: bool = False,
                          internal: bool = False, steps=None):
        """Take ``n`` steps; after every step (or only after the steps ``steps``: increasing
        indices in ``0 .. n-1``, 0 the first of the n) record ``u[record_dofs]``,
        ``v[record_dofs]``, with ``bodies`` the attached bodies'
        :meth:`~railpad_sim.solve.system.AttachedBodies.recorded` (``(r, q, k)``) and with
        ``internal`` the internal force's :meth:`~railpad_sim.solve.system.InternalForce.recorded`
        (``(r, k)``); ``(u, v, bodies or None, internal or None)``, r rows (n, or the steps')."""
        rows = recorded_rows(n, steps)
        W, F = self.system.attached, self.system.internal
        if bodies and W is None:
            raise ValueError("advance_recording: bodies=True but the system has no attached "
                             "bodies")
        if internal and F is None:
            raise ValueError("advance_recording: internal=True but the system has no internal "
                             "force")
        r = int(np.count_nonzero(rows >= 0))
        out = np.empty((r,) + self.u[record_dofs].shape)
        outv = np.empty_like(out)
        wout = np.empty((r,) + W.recorded().shape) if bodies and W is not None else None
        fout = np.empty((r,) + F.recorded().shape) if internal and F is not None else None
        for k in range(n):
            self.step()
            j = rows[k]
            if j < 0:
                continue
            out[j], outv[j] = self.u[record_dofs], self.v[record_dofs]
            if wout is not None and W is not None:
                wout[j] = W.recorded()
            if fout is not None and F is not None:
                fout[j] = F.recorded()
        return out, outv, wout, fout

    def reset(self, u0=None, v0=None, t0_s: float = 0.0) -> None:
        """Restart from ``(u0, v0)`` at ``t0_s`` (zeros by default); the step count restarts."""
        self._t0_s = float(t0_s)
        self.n_steps = 0
        shape = self.u.shape
        self.u = np.zeros(shape) if u0 is None else np.array(u0, dtype=float).reshape(shape)
        self.v = np.zeros(shape) if v0 is None else np.array(v0, dtype=float).reshape(shape)
        self.restart_internal()


def recorded_rows(n: int, steps=None) -> np.ndarray:
    """``(n,)`` int64: the output row of each of n steps, -1 where not recorded; ``steps``:
    the recorded steps (increasing, in ``0 .. n-1``), None for every step."""
    if steps is None:
        return np.arange(n, dtype=np.int64)
    a = np.asarray(steps).ravel()
    s = a.astype(np.int64)
    if a.size and (not np.array_equal(s, a) or s[0] < 0 or s[-1] >= n
                   or np.any(np.diff(s) <= 0)):
        raise ValueError(f"steps = {s.tolist()!r} is not allowed: increasing, in 0 .. {n - 1}")
    rows = np.full(n, -1, dtype=np.int64)
    rows[s] = np.arange(s.size)
    return rows


# -- the two kinds of local force in the Newton iteration (see the module docstring) -----------
class _PadTerm:
    """The internal force on fixed pairs: ``B^T F(x)``, ``x = B u``, tangent ``D``."""

    def __init__(self, F, rule: SubStep, bv):
        self.F, self.rule = F, rule
        if F is not None:
            self.bvx = local(bv, F.top, F.bottom)   # x' = alpha x + bvx
            self.f_start = F.current_force()         # at the step's start (committed)

    def change(self) -> float:
        """Largest change (N) of a local force over the step so far: the trial's from the
        step's start."""
        if self.F is None:
            return 0.0
        return float(np.max(np.abs(self.f - self.f_start), initial=0.0))

    def trial(self, u) -> None:
        if self.F is None:
            return
        a = self.rule.alpha
        self.x = local(u, self.F.top, self.F.bottom)
        self.f, kt, ct = self.F.evaluate(self.x, a * self.x + self.bvx, self.rule)
        self.d = kt + a * ct

    def add_tangent(self, ab):
        if self.F is None:
            return None
        add_pair_tangent(ab, self.F.top, self.F.bottom, self.d)
        return self.d.copy()

    def iterate_rhs(self, n, d):
        """``B^T (D x_k - F_k)``."""
        if self.F is None:
            return 0.0
        return scatter(n, self.F.top, self.F.bottom, d * self.x - self.f)

    def residual(self, n, d, u_new):
        """``B^T (D dx - dF)`` for the new iterate, which becomes the trial."""
        if self.F is None:
            return 0.0
        x, f = self.x, self.f
        self.trial(u_new)
        return scatter(n, self.F.top, self.F.bottom, d * (self.x - x) - (self.f - f))

    def commit(self) -> None:
        if self.F is not None:
            self.F.commit(self.rule)


class _BodyTerm:
    """Attached bodies: ``N^T G(w)``, ``w = N(t) u``; tangent rows ``(N', k)`` of the factor."""

    def __init__(self, W, rule: SubStep, t: float):
        self.W, self.rule, self.t = W, rule, t
        if W is not None:
            self.dofs, self.weights = W.rows(t)

    def trial(self, u) -> None:
        if self.W is None:
            return
        self.w = row_values(u, self.dofs, self.weights)
        self.g, self.k = self.W.evaluate(self.w, self.t, self.rule)

    def add_tangent(self, ab):
        if self.W is None:
            return None
        add_row_tangent(ab, self.dofs, self.weights, self.k)
        return self.dofs.copy(), self.weights.copy(), self.k.copy()

    def _factored(self, n, rows, du):
        """``sum_j N'_j^T k_j N'_j du`` with the rows and tangents in the factor."""
        dofs, weights, k = rows
        return row_scatter(n, dofs, weights, k * row_values(du, dofs, weights))

    def iterate_rhs(self, n, rows, u):
        """``sum_j N'_j^T k_j N'_j u_k - N^T G_k``."""
        if self.W is None:
            return 0.0
        return self._factored(n, rows, u) - row_scatter(n, self.dofs, self.weights, self.g)

    def residual(self, n, rows, du, u_new):
        """``sum_j N'_j^T k_j N'_j du - N^T dG`` for the new iterate, which becomes the trial."""
        if self.W is None:
            return 0.0
        g = self.g
        self.trial(u_new)
        return self._factored(n, rows, du) - row_scatter(n, self.dofs, self.weights, self.g - g)

    def commit(self) -> None:
        if self.W is not None:
            self.W.commit(self.rule)
