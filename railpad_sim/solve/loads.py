"""External loads for the time steppers: each has ``nodal(t)``, the force vector (N) at time t (s).

A load returns an ``(n,)`` vector for one case, or ``(n, m)`` for m cases advanced together.
Loads add: ``a + b`` is a :class:`SumLoad`. Loads are also callable (``load(t)`` is
``load.nodal(t)``), so a plain function of t serves as a load too.
"""
from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np


class Load:
    """Base of the loads: ``nodal(t)`` (N), callable, and ``+``."""

    n_dofs: int

    def nodal(self, t: float) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def __call__(self, t: float) -> np.ndarray:
        return self.nodal(t)

    def __add__(self, other: Load) -> SumLoad:
        return SumLoad(self, other)


class FunctionLoad(Load):
    """A plain function ``f(t) -> (n,)`` or ``(n, m)`` array as a load."""

    def __init__(self, f: Callable[[float], np.ndarray]):
        self.f = f

    def nodal(self, t: float) -> np.ndarray:
        return np.asarray(self.f(t), dtype=float)


def as_load(force) -> Load:
    """A :class:`Load` as it is; a callable wrapped in a :class:`FunctionLoad`."""
    return force if isinstance(force, Load) else FunctionLoad(force)


class ConstantLoad(Load):
    """A constant force vector ``f`` (N, N m): ``(n,)``, or ``(n, m)`` for m cases."""

    def __init__(self, f):
        self.f = np.asarray(f, dtype=float)
        self.n_dofs = self.f.shape[0]

    def nodal(self, t: float) -> np.ndarray:
        return self.f


class PointLoad(Load):
    """A force ``g(t)`` (N) on one dof: ``g`` returns a scalar, or an (m,) array for m cases."""

    def __init__(self, n_dofs: int, dof: int, g: Callable[[float], float | np.ndarray]):
        self.n_dofs, self.dof, self.g = n_dofs, dof, g

    def nodal(self, t: float) -> np.ndarray:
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


class Step:
    """``value_N`` from ``t_start_s`` on (0 before); the step itself at ``t == t_start_s``."""

    def __init__(self, value_N: float, t_start_s: float = 0.0):
        self.value_N, self.t_start_s = float(value_N), float(t_start_s)

    def __call__(self, t: float) -> float:
        return self.value_N if t >= self.t_start_s else 0.0


class Ramp:
    """0 until ``t_start_s``, rising linearly to ``value_N`` over ``duration_s``, then held."""

    def __init__(self, value_N: float, duration_s: float, t_start_s: float = 0.0):
        if not (math.isfinite(duration_s) and duration_s > 0):
            raise ValueError(f"duration_s = {duration_s!r} is not allowed: a finite number > 0")
        self.value_N, self.duration_s = float(value_N), float(duration_s)
        self.t_start_s = float(t_start_s)

    def __call__(self, t: float) -> float:
        s = (t - self.t_start_s) / self.duration_s
        return self.value_N * min(max(s, 0.0), 1.0)


class HarmonicPointLoad(Load):
    """``static_N + amplitude_N sin(2 pi frequency_Hz (t - t_start_s))`` (N) on one dof.

    Scalars give one case; equal-shape (m,) arrays of amplitude and frequency give m cases.
    ``static_N`` (default 0) is a constant part, used where the system carries the static load
    itself (nonlinear pads); the linearised track's static load lives in its static state.
    Compiled steppers recognise this load and evaluate it inside their kernel.
    """

    def __init__(self, n_dofs: int, dof: int, amplitude_N, frequency_Hz, t_start_s: float = 0.0,
                 static_N: float = 0.0):
        self.n_dofs, self.dof, self.t_start_s = n_dofs, dof, float(t_start_s)
        self.amplitude_N = np.asarray(amplitude_N, dtype=float)
        self.frequency_Hz = np.asarray(frequency_Hz, dtype=float)
        self.omega_rad_s = 2 * np.pi * self.frequency_Hz
        self.static_N = float(static_N)

    def nodal(self, t: float) -> np.ndarray:
        value = self.static_N + self.amplitude_N * np.sin(self.omega_rad_s * (t - self.t_start_s))
        f = np.zeros((self.n_dofs,) + value.shape)
        f[self.dof] = value
        return f


class SumLoad(Load):
    """The sum of loads."""

    def __init__(self, *parts: Load):
        self.parts = [as_load(p) for p in parts]

    def nodal(self, t: float) -> np.ndarray:
        out = self.parts[0].nodal(t)
        for p in self.parts[1:]:
            out = out + p.nodal(t)
        return out
