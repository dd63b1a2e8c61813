"""Steady-state amplitude and phase of a sampled response to a harmonic load.

A response ``y(t) ~ y0 + Re(Z exp(i w t))``-type fit: over a window of whole load periods the
samples are fitted by least squares to ``y0 + A sin(w t) + B cos(w t)``; for a load
``P1 sin(w t)`` the receptance is ``H = (A + i B) / P1``, so ``|H|`` is the amplitude (m/N) and
``arg H`` the phase of the displacement relative to the load (negative = lagging).
Settledness is the relative change of ``H`` between two windows one period apart.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from .linear import LinearTrack
from .params import ParamGroup, param
from .stepper import HarmonicPointLoad, make_stepper


def fit_harmonic(t_s: np.ndarray, y: np.ndarray, frequency_Hz: float):
    """Least-squares ``(A + i B, y0)`` of ``y0 + A sin(w t) + B cos(w t)`` over the samples."""
    w = 2 * np.pi * frequency_Hz
    X = np.column_stack([np.ones_like(t_s), np.sin(w * t_s), np.cos(w * t_s)])
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    return complex(coef[1], coef[2]), float(coef[0])


@dataclasses.dataclass(frozen=True)
class SteadyState:
    """Steady-state estimate at one frequency.

    ``receptance_m_per_N`` complex; ``change`` the relative change between the last two window
    estimates (how settled it is); ``periods`` simulated before the estimate.
    """

    frequency_Hz: float
    receptance_m_per_N: complex
    change: float
    periods: int
    settled: bool

    @property
    def amplitude_m_per_N(self) -> float:
        return abs(self.receptance_m_per_N)

    @property
    def phase_deg(self) -> float:
        return float(np.degrees(np.angle(self.receptance_m_per_N)))


def estimate(t_s, y, frequency_Hz: float, amplitude_N: float, samples_per_period: int,
             window_periods: int = 2) -> tuple[complex, float]:
    """Receptance from the last ``window_periods`` whole periods and its change (relative) from
    the window one period earlier. Needs ``(window_periods + 1) * samples_per_period`` samples
    equally spaced at ``1 / (frequency_Hz samples_per_period)``."""
    n = window_periods * samples_per_period
    t_s, y = np.asarray(t_s), np.asarray(y)
    if y.size < n + samples_per_period:
        raise ValueError(f"need at least {n + samples_per_period} samples, got {y.size}")
    z1, _ = fit_harmonic(t_s[-n:], y[-n:], frequency_Hz)
    sl = slice(-n - samples_per_period, -samples_per_period)
    z0, _ = fit_harmonic(t_s[sl], y[sl], frequency_Hz)
    h = z1 / amplitude_N
    return h, abs(z1 - z0) / max(abs(z1), 1e-300)


@dataclasses.dataclass(frozen=True)
class SettlingCriteria(ParamGroup):
    """When a time-stepped harmonic response counts as steady."""

    section = "settling"

    steps_per_period: int = param(40, "integration steps per load period (-)", low=8, high=100000)
    window_periods: int = param(2, "whole periods in each amplitude fit (-)", low=1, high=1000)
    min_periods: int = param(4, "periods simulated before the first estimate (-)",
                             low=1, high=100000)
    max_periods: int = param(400, "periods after which an unsettled point is reported (-)",
                             low=2, high=10000000)
    tolerance: float = param(1e-4, "largest relative change between successive estimates (-)",
                             low=0.0, low_open=True, high=1.0)


def time_domain_steady_state(linear: LinearTrack, frequency_Hz: float,
                             criteria: SettlingCriteria = SettlingCriteria(),
                             amplitude_N: float = 1.0, gamma: float = 0.5) -> SteadyState:
    """Integrate the linearised track from rest under ``amplitude_N sin(w t)`` at the load point
    until the load-point receptance estimate settles; one stepper, ``steps_per_period`` steps
    per period."""
    if not (np.isfinite(frequency_Hz) and frequency_Hz > 0):
        raise ValueError(f"frequency_Hz = {frequency_Hz!r} is not allowed: a finite number > 0")
    spp = criteria.steps_per_period
    dt = 1.0 / (frequency_Hz * spp)
    load = HarmonicPointLoad(linear.system.n_dofs, linear.load_dof, amplitude_N, frequency_Hz)
    stepper = make_stepper(linear.system, dt, load, gamma=gamma)
    keep = (criteria.window_periods + 1) * spp
    first = max(criteria.min_periods, criteria.window_periods + 1)
    y = stepper.advance(first * spp, record_dofs=linear.load_dof)[-keep:]
    periods = first
    while True:
        t = (stepper.n_steps - keep + 1 + np.arange(keep)) * dt
        h, change = estimate(t, y, frequency_Hz, amplitude_N, spp, criteria.window_periods)
        settled = change <= criteria.tolerance
        if settled or periods >= criteria.max_periods:
            return SteadyState(frequency_Hz, h, change, periods, settled)
        y = np.concatenate([y[spp:], stepper.advance(spp, record_dofs=linear.load_dof)])
        periods += 1
