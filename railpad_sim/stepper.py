"""Bathe & Irfan-Baig (2005) composite implicit time integration of ``M w'' + C w' + K w = f(t)``.

Each step of length ``dt`` is a trapezoidal-rule sub-step to ``t + gamma dt`` followed by a
three-point Euler-backward sub-step to ``t + dt``. Both effective matrices are constant for a
constant step and are Cholesky-factored once, in band form. With ``gamma = 0.5`` the scheme is
second-order accurate and unconditionally stable, with numerical damping of unresolved
high-frequency modes.

The state may be one case, shape ``(n,)``, or many cases advanced together, shape ``(n, m)``.
"""
from __future__ import annotations

from typing import Callable

import numpy as np
from scipy.linalg import cho_solve_banded, cholesky_banded

from .banded import matvec
from .linear import LinearSystem

Force = Callable[[float], np.ndarray]


class PointLoad:
    """A force ``g(t)`` (N) on one dof: ``g`` returns a scalar, or an (m,) array for m cases."""

    def __init__(self, n_dofs: int, dof: int, g: Callable[[float], float | np.ndarray]):
        self.n_dofs, self.dof, self.g = n_dofs, dof, g

    def __call__(self, t: float) -> np.ndarray:
        value = np.asarray(self.g(t), dtype=float)
        f = np.zeros((self.n_dofs,) + value.shape)
        f[self.dof] = value
        return f


class Harmonic:
    """``amplitude_N sin(2 pi frequency_Hz t)``; arrays of equal shape give one value per case."""

    def __init__(self, amplitude_N, frequency_Hz):
        self.amplitude_N = np.asarray(amplitude_N, dtype=float)
        self.omega_rad_s = 2 * np.pi * np.asarray(frequency_Hz, dtype=float)

    def __call__(self, t: float):
        return self.amplitude_N * np.sin(self.omega_rad_s * t)


class HarmonicPointLoad:
    """``amplitude_N sin(2 pi frequency_Hz (t - t_start_s))`` (N) on one dof.

    Scalars give one case; equal-shape (m,) arrays of amplitude and frequency give m cases.
    Compiled steppers recognise this load and evaluate it inside their kernel.
    """

    def __init__(self, n_dofs: int, dof: int, amplitude_N, frequency_Hz, t_start_s: float = 0.0):
        self.n_dofs, self.dof, self.t_start_s = n_dofs, dof, float(t_start_s)
        self.amplitude_N = np.asarray(amplitude_N, dtype=float)
        self.frequency_Hz = np.asarray(frequency_Hz, dtype=float)
        self.omega_rad_s = 2 * np.pi * self.frequency_Hz

    def __call__(self, t: float) -> np.ndarray:
        value = self.amplitude_N * np.sin(self.omega_rad_s * (t - self.t_start_s))
        f = np.zeros((self.n_dofs,) + value.shape)
        f[self.dof] = value
        return f


class BatheStepper:
    """Stepper object: state ``(t_s, u, v, a)``, :meth:`step`, :meth:`advance`, counters.

    ``u`` (m, rad), ``v`` and ``a`` are the dynamic displacement, velocity and acceleration on the
    free dofs. The initial acceleration is made consistent with the equation of motion at ``t0``.
    Counters: ``n_steps`` (steps taken), ``n_solves`` (triangular solve pairs),
    ``n_factorizations``.
    """

    def __init__(self, system: LinearSystem, dt_s: float, force: Force, *, u0=None, v0=None,
                 t0_s: float = 0.0, gamma: float = 0.5):
        if not (np.isfinite(dt_s) and dt_s > 0):
            raise ValueError(f"dt_s = {dt_s!r} is not allowed: a finite number > 0")
        if not 0.0 < gamma < 1.0:
            raise ValueError(f"gamma = {gamma!r} is not allowed: 0 < gamma < 1")
        self.system, self.dt_s, self.force, self.gamma = system, float(dt_s), force, float(gamma)
        self.n_steps = 0
        self.n_solves = 0
        self.n_factorizations = 0
        self._t0_s = float(t0_s)
        h = gamma * dt_s
        self._a1, self._b1 = 4.0 / h ** 2, 2.0 / h
        self._c1 = (1 - gamma) / (gamma * dt_s)
        self._c2 = -1.0 / ((1 - gamma) * gamma * dt_s)
        self._c3 = (2 - gamma) / ((1 - gamma) * dt_s)
        self._chol1 = self._factor(self._a1, self._b1)
        self._chol2 = self._factor(self._c3 ** 2, self._c3)
        self._chol_m = None
        f0 = np.asarray(force(t0_s), dtype=float)
        shape = f0.shape
        self.u = np.zeros(shape) if u0 is None else np.array(u0, dtype=float).reshape(shape)
        self.v = np.zeros(shape) if v0 is None else np.array(v0, dtype=float).reshape(shape)
        self.a = self.consistent_acceleration(f0)

    def _factor(self, m_coef: float, c_coef: float):
        s = self.system
        ab = m_coef * s.mass_band + s.stiffness_band
        ab[0] += c_coef * s.c_diag
        self.n_factorizations += 1
        return cholesky_banded(ab, lower=True), True

    def _solve(self, chol, rhs):
        return cho_solve_banded(chol, rhs, check_finite=False)

    def _c(self, x):
        c = self.system.c_diag
        return (c if x.ndim == 1 else c[:, None]) * x

    def consistent_acceleration(self, f: np.ndarray) -> np.ndarray:
        """``M^-1 (f - C v - K u)`` for the current ``u`` and ``v``."""
        if self._chol_m is None:
            self._chol_m = (cholesky_banded(self.system.mass_band, lower=True), True)
            self.n_factorizations += 1
        r = f - self._c(self.v) - matvec(self.system.stiffness_band, self.u)
        return self._solve(self._chol_m, r)

    @property
    def t_s(self) -> float:
        """Simulated time (s): exactly ``t0_s + n_steps * dt_s``."""
        return self._t0_s + self.n_steps * self.dt_s

    def step(self) -> None:
        """Advance one step of ``dt_s``."""
        M = self.system.mass_band
        t, dt, g = self.t_s, self.dt_s, self.gamma
        u, v, a = self.u, self.v, self.a
        a1, b1, c1, c2, c3 = self._a1, self._b1, self._c1, self._c2, self._c3
        # trapezoidal rule to t + gamma dt
        rhs = self.force(t + g * dt) + matvec(M, a1 * u + b1 * 2.0 * v + a) + self._c(b1 * u + v)
        u1 = self._solve(self._chol1, rhs)
        v1 = b1 * (u1 - u) - v
        # three-point Euler backward to t + dt
        p = c1 * u + c2 * u1
        rhs = self.force(t + dt) - matvec(M, c1 * v + c2 * v1 + c3 * p) - self._c(p)
        u2 = self._solve(self._chol2, rhs)
        v2 = p + c3 * u2
        self.a = c1 * v + c2 * v1 + c3 * v2
        self.u, self.v = u2, v2
        self.n_steps += 1
        self.n_solves += 2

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

    def reset(self, u0=None, v0=None, t0_s: float = 0.0) -> None:
        """Restart from ``(u0, v0)`` at ``t0_s`` (zeros by default); counters of steps restart."""
        self._t0_s = float(t0_s)
        self.n_steps = 0
        shape = self.u.shape
        self.u = np.zeros(shape) if u0 is None else np.array(u0, dtype=float).reshape(shape)
        self.v = np.zeros(shape) if v0 is None else np.array(v0, dtype=float).reshape(shape)
        self.a = self.consistent_acceleration(np.asarray(self.force(self._t0_s), dtype=float))


def make_stepper(system: LinearSystem, dt_s: float, force: Force, **kw) -> BatheStepper:
    """The fastest stepper for this case: the compiled one (:mod:`railpad_sim.fast`) for a
    :class:`HarmonicPointLoad` when numba is there, else :class:`BatheStepper`. Keyword arguments
    (``u0, v0, t0_s, gamma``) go to the stepper. When the compiled stepper is unavailable it
    says so once per process (a RuntimeWarning), and the plain stepper is used."""
    from . import fast  # lazily: fast imports this module

    if isinstance(force, HarmonicPointLoad):
        reason = fast.unsupported_reason(system, force)
        if reason is None:
            return fast.CompiledBatheStepper(system, dt_s, force, **kw)
        fast.warn_once(reason)
    return BatheStepper(system, dt_s, force, **kw)
