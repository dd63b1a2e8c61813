"""Steady-state amplitude and phase of a sampled response to a harmonic load.

A response ``y(t) ~ y0 + Re(Z exp(i w t))``-type fit: over a window of whole load periods the
samples are fitted by least squares to ``y0 + A sin(w t) + B cos(w t)``; for a load
``P1 sin(w t)`` the receptance is ``H = (A + i B) / P1``, so ``|H|`` is the amplitude (m/N) and
``arg H`` the phase of the displacement relative to the load (negative = lagging).
Settledness is the relative change of ``H`` between two windows one period apart; no point is
decided before the reflections from the track's ends that can still matter have come back
(:func:`reflection_wait_periods`).
"""
from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from railpad_sim.model.params import ParamGroup, param
from railpad_sim.solve.frequency import bending_wave
from railpad_sim.solve.linear import LinearTrack
from railpad_sim.solve.loads import HarmonicPointLoad
from railpad_sim.solve.settling import CheckSchedule, scan
from railpad_sim.solve.stepper import make_stepper


def fit_harmonic(t_s: np.ndarray, y: np.ndarray, frequency_Hz: float):
    """Least-squares ``(A + i B, y0)`` of ``y0 + A sin(w t) + B cos(w t)`` over the samples."""
    coef, y0 = fit_harmonics(t_s, y, frequency_Hz, 1)
    return complex(coef[0]), y0


def fit_harmonics(t_s: np.ndarray, y: np.ndarray, frequency_Hz: float, orders: int):
    """Least-squares ``([A_k + i B_k for k = 1..orders], y0)`` of
    ``y0 + sum_k A_k sin(k w t) + B_k cos(k w t)`` over the samples (whole periods make the
    orders orthogonal)."""
    w = 2 * np.pi * frequency_Hz
    # the fit with the static offset taken off first: a dynamic part a millionth of the
    # static displacement then keeps its digits
    y = np.asarray(y, dtype=float)
    ref = float(y[0]) if y.size else 0.0
    cols = [np.ones_like(t_s)]
    for k in range(1, orders + 1):
        cols += [np.sin(k * w * t_s), np.cos(k * w * t_s)]
    coef, *_ = np.linalg.lstsq(np.column_stack(cols), y - ref, rcond=None)
    return coef[1::2] + 1j * coef[2::2], float(coef[0]) + ref


class ReceptanceView:
    """Amplitude (m/N) and phase (deg, in (-180, 180]) of a ``receptance_m_per_N`` attribute
    (complex, m/N): one value, or an array of them."""

    receptance_m_per_N: Any     # declared by each subclass

    @property
    def amplitude_m_per_N(self):
        """|H| (m/N)."""
        return np.abs(self.receptance_m_per_N)

    @property
    def phase_deg(self):
        """arg H (deg), in (-180, 180]."""
        return np.degrees(np.angle(self.receptance_m_per_N))


@dataclasses.dataclass(frozen=True)
class SteadyState(ReceptanceView):
    """Steady-state estimate at one frequency.

    ``receptance_m_per_N`` complex; ``change`` the relative change between the last two window
    estimates (how settled it is); ``periods`` simulated before the estimate.
    """

    frequency_Hz: float
    receptance_m_per_N: complex
    change: float
    periods: int
    settled: bool


def estimate(t_s, y, frequency_Hz: float, amplitude_N: float, samples_per_period: int,
             window_periods: int = 2) -> tuple[complex, float]:
    """Receptance from the last ``window_periods`` whole periods and its change (relative) from
    the window one period earlier. Needs ``(window_periods + 1) * samples_per_period`` samples
    equally spaced at ``1 / (frequency_Hz samples_per_period)``."""
    n = window_periods * samples_per_period
    t_s, y = np.asarray(t_s), np.asarray(y)
    if y.size < n + samples_per_period:
        raise ValueError(f"need at least {n + samples_per_period} samples, got {y.size}")
    return _estimate(t_s, y, frequency_Hz, amplitude_N, n, samples_per_period)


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
    until the load-point receptance estimate settles; ``steps_per_period`` steps per period."""
    if not (np.isfinite(frequency_Hz) and frequency_Hz > 0):
        raise ValueError(f"frequency_Hz = {frequency_Hz!r} is not allowed: a finite number > 0")
    dt = 1.0 / (frequency_Hz * criteria.steps_per_period)
    return batched_steady_state(linear, [frequency_Hz], dt, criteria, amplitude_N, gamma)[0]


def batched_steady_state(linear: LinearTrack, frequencies_Hz, dt_s: float,
                         criteria: SettlingCriteria = SettlingCriteria(),
                         amplitude_N: float = 1.0, gamma: float = 0.5,
                         reflection_wait: bool = True) -> list[SteadyState]:
    """Many frequencies advanced together at one step ``dt_s`` (one column each), from rest.

    Column j is estimated after every whole period of its own (``1 / (f_j dt_s)`` steps, rounded
    to the nearest step), from the first ``max(min_periods, window_periods + 1)`` on, and not
    before the track's end reflections are back (:func:`reflection_wait_periods`); its result
    is the first estimate that has settled (or the one at ``max_periods``). The batch advances in
    chunks of the longest active period; columns that settled in a chunk leave the batch after
    it, the others go on with their state (u, v, a) unchanged. Each column's result is that of
    running it alone at the same ``dt_s`` (one frequency alone runs as a one-case stepper).
    ``steps_per_period`` of the criteria is not used here: the step is given.
    ``reflection_wait=False`` decides by the successive fits alone (what the wait prevents:
    the verification report shows it).

    With absorbing ends (``track.ends: absorbing``) every frequency runs alone, its ends tuned
    to it (:meth:`~railpad_sim.solve.linear.LinearTrack.system_at`), and there is no reflection
    wait.
    """
    f = np.atleast_1d(np.asarray(frequencies_Hz, dtype=float))
    if f.size == 0 or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise ValueError(f"frequencies_Hz = {f.tolist()!r} is not allowed: finite numbers > 0")
    absorbing = getattr(linear.model, "absorbing", False)
    if absorbing and f.size > 1:
        return [batched_steady_state(linear, [fj], dt_s, criteria, amplitude_N, gamma,
                                     reflection_wait)[0] for fj in f]
    system = linear.system_at(float(f[0])) if absorbing else linear.system
    spp = 1.0 / (f * dt_s)
    if np.any(spp < 8):
        raise ValueError(f"frequencies_Hz up to {f.max():g} are not allowed with dt_s = "
                         f"{dt_s:g}: at most {1 / (8 * dt_s):g} Hz (>= 8 steps per period)")
    n_dofs, dof = linear.system.n_dofs, linear.load_dof
    # one schedule per column: the settling engine's checks, from rest (load start: step 0)
    checks = [CheckSchedule.of(float(fj), dt_s, criteria,
                               reflection_wait_periods(linear.model, fj, criteria)
                               if reflection_wait else 0) for fj in f]
    span = np.array([c.window + c.shift for c in checks])
    shift = np.array([c.shift for c in checks])
    next_n = [c.first for c in checks]
    results: list[SteadyState | None] = [None] * f.size
    active = np.arange(f.size)
    # one frequency runs as a one-case stepper (scalar load; the compiled one-case kernel)
    one = f.size == 1
    stepper = make_stepper(system, dt_s, HarmonicPointLoad(
        n_dofs, dof, amplitude_N if one else np.full(f.size, amplitude_N),
        float(f[0]) if one else f), gamma=gamma)
    step, buf = 0, np.empty((0, f.size))
    while active.size:
        # one chunk of the longest active period, then every check that fell inside it, in order
        chunk = int(shift[active].max())
        y = stepper.advance(chunk, record_dofs=dof)
        assert y is not None        # record_dofs given
        buf = np.concatenate([buf, y[:, None] if one else y])
        step += chunk
        r_first = step - buf.shape[0] + 1
        keep = []
        for col, j in enumerate(active):
            n, nxt, z, change = scan(np.ascontiguousarray(buf[:, col]), r_first, checks[j],
                                     next_n[j])
            if n >= 0:
                results[j] = SteadyState(float(f[j]), z / amplitude_N, change, n,
                                         checks[j].settled(change))
                continue
            if n == -1:
                next_n[j] = nxt
            keep.append(col)
        if len(keep) < active.size and keep:
            stepper = _subset(stepper, linear, dt_s, keep, f[active[keep]], amplitude_N, step,
                              gamma)
        active, buf = active[keep], buf[:, keep]
        if active.size:
            buf = buf[-int(span[active].max()):]
    done = [r for r in results if r is not None]
    assert len(done) == f.size      # a column leaves ``active`` only with its result
    return done


#: the estimated arrival time of an end reflection is stretched by this before it is waited for
REFLECTION_TIME_MARGIN = 1.1
#: a reflection's size at the load point over its decay ``exp(-attenuation x path)`` alone: a
#: centred load's two ends answer together, and the FE track's first reflection measured 1.5-1.7
#: times the decay at 0 kN (400-1200 Hz)
REFLECTION_SIZE_FACTOR = 2.0


def reflection_wait_periods(model, frequency_Hz: float, criteria: SettlingCriteria) -> float:
    """Periods before which a point must not be decided: until every reflection from the
    track's ends that is still larger than ``criteria.tolerance`` (relative to the response) has
    come back and filled the fit windows; 0 where none is, and always 0 with absorbing ends.

    A successive-fit test cannot see a reflection that has not arrived yet: on a short or
    lightly damped track the response looks settled before the waves sent out by the load come
    back from the ends (at 100 bays, 100 kN and 950 Hz: settled after 15 periods, 0.9 % off the
    steady state in amplitude, against a round trip of 21 periods). A wave that has travelled a
    path x (to the ends and back, any number of times, either end) comes back with the size
    ``REFLECTION_SIZE_FACTOR exp(-attenuation x)``
    (:func:`railpad_sim.solve.frequency.bending_wave`); every path shorter than the one where that
    falls to the tolerance must have come back, at the group velocity, the time stretched by
    :data:`REFLECTION_TIME_MARGIN`, plus the ``window_periods + 1`` periods the two fits span.
    No wait where the shortest path, twice the distance to the nearer end, is already longer,
    or below the cut-on. The wait (an integer) may exceed ``criteria.max_periods``, and is
    ``math.inf`` without damping: such a point cannot settle within ``max_periods``, and the
    estimators report it at ``max_periods`` as not settled.
    """
    if getattr(model, "absorbing", False):
        return 0          # absorbing ends: nothing comes back
    wave = bending_wave(model, frequency_Hz)
    if wave is None:
        return 0
    group_velocity, attenuation = wave
    nearer = min(model.load_x_m, model.node_x_m[-1] - model.load_x_m)
    path = math.log(REFLECTION_SIZE_FACTOR / criteria.tolerance) / attenuation \
        if attenuation > 0 else math.inf
    if 2 * nearer >= path:
        return 0
    if not math.isfinite(path):
        return math.inf
    wait = path / group_velocity * REFLECTION_TIME_MARGIN * frequency_Hz
    return math.ceil(wait) + criteria.window_periods + 1


class ReflectionWaits:
    """:func:`reflection_wait_periods` of one track and one set of criteria, kept per frequency
    (a sweep meets each frequency once per static load)."""

    def __init__(self, model, criteria: SettlingCriteria):
        self.model, self.criteria = model, criteria
        self._waits: dict[float, float] = {}

    def __call__(self, frequency_Hz: float) -> float:
        wait = self._waits.get(frequency_Hz)
        if wait is None:
            wait = self._waits[frequency_Hz] = reflection_wait_periods(
                self.model, frequency_Hz, self.criteria)
        return wait


def _estimate(t, y, frequency_Hz, amplitude_N, n_window: int, shift: int):
    """Receptance over the last ``n_window`` samples and its relative change from the window
    ``shift`` samples earlier."""
    z1, _ = fit_harmonic(t[-n_window:], y[-n_window:], frequency_Hz)
    sl = slice(-n_window - shift, -shift)
    z0, _ = fit_harmonic(t[sl], y[sl], frequency_Hz)
    return z1 / amplitude_N, abs(z1 - z0) / max(abs(z1), 1e-300)


def _subset(stepper, linear, dt_s, keep, freqs, amplitude_N, step, gamma):
    """A stepper for the kept columns, continuing their exact state (u, v, a) at ``step``."""
    load = HarmonicPointLoad(linear.system.n_dofs, linear.load_dof,
                             np.full(len(keep), amplitude_N), freqs)
    new = make_stepper(linear.system, dt_s, load, u0=stepper.u[:, keep], v0=stepper.v[:, keep],
                       t0_s=step * dt_s, gamma=gamma)
    new.a = stepper.a[:, keep].copy()
    return new
