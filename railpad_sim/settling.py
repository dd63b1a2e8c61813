"""The one settling engine: when the sampled response to a harmonic load counts as steady.

Used by the batched time-domain run (:func:`railpad_sim.steady.batched_steady_state`), the
streaming estimator of the sweep (:class:`railpad_sim.streaming.PointEstimator`), the track
node's batch-end watch (:class:`railpad_sim.streaming.SettleWatch`) and ``analyze`` (which
feeds the recorded samples to the estimator), so that all four decide a point at the same step
with the same numbers.

- The **schedule** (:class:`CheckSchedule`): a period holds ``spp = 1 / (f0 dt)`` samples, not
  necessarily an integer; check ``n`` falls at relative step ``rint(n spp)`` (steps counted from
  the load's start), from ``max(min_periods, window_periods + 1)`` on, not before the track's
  end reflections are back (``wait_periods``, :func:`railpad_sim.steady.reflection_wait_periods`)
  and not before both windows hold samples (:func:`first_check`); the last is ``max_periods``.
- The **fit**: ``y0 + A sin + B cos`` over the ``rint(window_periods spp)`` samples up to the
  check and over as many one period (``rint(spp)`` samples) earlier; ``z = A + i B`` of the later
  one is the answer (``H = z / P1``), ``|z1 - z0| / |z1|`` the change. Each window is fitted in
  its own time with a cached projection (:func:`window_projection`, the pseudo-inverse of the
  window's design matrix) and turned back by ``exp(-i w a dt)``: the least-squares fit of
  :func:`railpad_sim.steady.fit_harmonic` (the specification, tested equal to rounding) without
  a solve per window.
- The **decision**: the first check whose change is within ``tolerance``, or the one at
  ``max_periods`` (not settled); a wait beyond ``max_periods`` makes it the one at
  ``max_periods``, never settled.

:func:`scan` runs the checks a gap-free stretch of samples covers in one pass: compiled (numba,
:data:`COMPILED`) or vectorised numpy; they agree to rounding (1e-12 relative).
"""
from __future__ import annotations

import dataclasses
import functools
import math
import time

import numpy as np

from . import jit as _jit

#: whether the checks run compiled (numba present and enabled, see :mod:`railpad_sim.jit`)
COMPILED = _jit.AVAILABLE
#: why they do not ("" when they do)
REASON = _jit.REASON


def first_check(spp: float, window: int, shift: int, first: float) -> int:
    """The first check, a period count ``n >= first``, at which both windows hold samples: the
    earlier one, ``window`` samples up to step ``rint(n spp) - shift``, must start after step 0
    (the start, where no sample is taken). ``first`` itself unless rounding puts that window's
    first sample at step 0."""
    n = int(first)
    while int(np.rint(n * spp)) - shift - window < 0:
        n += 1
    return n


@dataclasses.dataclass(frozen=True)
class CheckSchedule:
    """The checks of one point: frequency (Hz), step (s), samples per period ``spp``, the
    fit window and the one-period shift (samples), the first and last check (periods), the
    tolerance, and ``beyond`` (the end reflections are not back within ``max_periods``: the
    point is decided there, not settled)."""

    frequency_Hz: float
    dt_s: float
    spp: float
    window: int
    shift: int
    first: int
    max_periods: int
    tolerance: float
    beyond: bool

    @classmethod
    def of(cls, frequency_Hz: float, dt_s: float, criteria, wait_periods: float = 0):
        """The schedule by ``criteria`` (:class:`railpad_sim.steady.SettlingCriteria`) with the
        track's reflection wait (periods; ``math.inf`` allowed)."""
        spp = 1.0 / (frequency_Hz * dt_s)
        window = int(np.rint(criteria.window_periods * spp))
        shift = int(np.rint(spp))
        first = first_check(spp, window, shift,
                            max(criteria.min_periods, criteria.window_periods + 1,
                                min(wait_periods, criteria.max_periods)))
        return cls(float(frequency_Hz), float(dt_s), spp, window, shift, first,
                   max(criteria.max_periods, first), float(criteria.tolerance),
                   wait_periods > criteria.max_periods)

    def check_step(self, n: int) -> int:
        """Relative step of check ``n``."""
        return int(np.rint(n * self.spp))

    def projection(self) -> np.ndarray:
        """The window's cached projection (:func:`window_projection`)."""
        return window_projection(self.frequency_Hz, self.dt_s, self.window)

    @property
    def wdt(self) -> float:
        """Phase advance per step (rad)."""
        return 2 * math.pi * self.frequency_Hz * self.dt_s

    def settled(self, change: float) -> bool:
        """Whether a deciding check with this change is settled."""
        return bool(change <= self.tolerance) and not self.beyond


@functools.lru_cache(maxsize=1024)
def window_projection(frequency_Hz: float, dt_s: float, window: int) -> np.ndarray:
    """Rows 1-2 of ``pinv([1, sin w t, cos w t])``, ``t = dt, 2 dt, ... window dt`` (read-only;
    a sweep meets each frequency once per static load)."""
    w = 2 * math.pi * frequency_Hz
    t = np.arange(1, window + 1) * dt_s
    X = np.column_stack([np.ones_like(t), np.sin(w * t), np.cos(w * t)])
    p = np.ascontiguousarray(np.linalg.pinv(X)[1:])
    p.setflags(write=False)
    return p


def project(y: np.ndarray, starts, a, schedule: CheckSchedule) -> np.ndarray:
    """``z = A + i B`` of whole windows: the ``window`` samples of ``y`` from each index in
    ``starts``, the window ``(a, a + window]`` in relative steps; the static offset (its first
    sample) taken off first for rounding."""
    Y = y[np.asarray(starts)[:, None] + np.arange(schedule.window)]
    sc = (Y - Y[:, :1]) @ schedule.projection().T
    return (sc[:, 0] + 1j * sc[:, 1]) * np.exp(-1j * schedule.wdt * np.asarray(a))


def scan(y: np.ndarray, r_first: int, schedule: CheckSchedule, n: int,
         compiled: bool | None = None) -> tuple:
    """Checks ``n, n + 1, ...`` over gap-free samples (``y[i]`` at relative step ``r_first +
    i``) until one decides or the next is not covered. Returns ``(check, next, z, change)``:
    ``check`` the deciding check, or -1 when none decided (``next`` the first not run), or -2
    when check ``n``'s earlier window starts before the samples (nothing run)."""
    s = schedule
    if COMPILED if compiled is None else compiled and COMPILED:
        k, nxt, zr, zi, change = _scan(y, int(r_first), s.spp, s.window, s.shift, int(n),
                                       s.max_periods, s.tolerance, s.projection(), s.wdt)
        return int(k), int(nxt), complex(zr, zi), float(change)
    last = r_first + y.size - 1
    n_hi = int(np.floor((last + 0.5) / s.spp)) + 1       # a bound; trimmed just below
    ns = np.arange(n, max(n, n_hi + 1))
    ends = np.rint(ns * s.spp).astype(np.int64)
    ns, ends = ns[ends <= last], ends[ends <= last]
    if ns.size == 0:
        return -1, int(n), 0j, 0.0
    if ends[0] - s.shift - s.window < r_first - 1:
        return -2, int(n), 0j, 0.0

    def fits(b):                # windows (b - window, b]: sample index = step - r_first
        a = b - s.window
        return project(y, a + 1 - r_first, a, s)

    z1, z0 = fits(ends), fits(ends - s.shift)
    change = np.abs(z1 - z0) / np.maximum(np.abs(z1), 1e-300)
    decided = (change <= s.tolerance) | (ns >= s.max_periods)
    if not decided.any():
        return -1, int(ns[-1]) + 1, 0j, 0.0
    k = int(np.argmax(decided))
    return int(ns[k]), int(ns[k]) + 1, complex(z1[k]), float(change[k])


if COMPILED:
    @_jit.jit(contract=False, inline="always")
    def _window_fit(y, i, window, proj, theta):
        """``(A + i B) exp(-i theta)`` of the window ``y[i:i + window]`` (offset taken off)."""
        ref = y[i]
        s0 = 0.0
        s1 = 0.0
        for k in range(window):
            d = y[i + k] - ref
            s0 += proj[0, k] * d
            s1 += proj[1, k] * d
        return complex(s0, s1) * complex(math.cos(theta), -math.sin(theta))

    @_jit.jit(contract=False)
    def _scan(y, r_first, spp, window, shift, n, max_periods, tolerance, proj, wdt):
        """:func:`scan`, compiled: returns ``(check, next, A, B, change)``."""
        last = r_first + y.size - 1
        while True:
            e = np.int64(np.rint(n * spp))
            if e > last:
                return -1, n, 0.0, 0.0, 0.0
            a = e - window
            i1 = a + 1 - r_first
            i0 = i1 - shift
            if i0 < 0:
                return -2, n, 0.0, 0.0, 0.0
            z1 = _window_fit(y, i1, window, proj, wdt * a)
            z0 = _window_fit(y, i0, window, proj, wdt * (a - shift))
            change = abs(z1 - z0) / max(abs(z1), 1e-300)
            if change <= tolerance or n >= max_periods:
                return n, n + 1, z1.real, z1.imag, change
            n += 1


_WARMUP_SECONDS: float | None = None


def warmup() -> float | None:
    """Compile (or load from numba's on-disk cache) the compiled checks; the seconds the first
    call took, None without numba. Call it before timing matters (a node at start-up)."""
    global _WARMUP_SECONDS
    if not COMPILED:
        return None
    if _WARMUP_SECONDS is None:
        start = time.perf_counter()
        # the argument types of real use (a read-only cached projection) or it compiles again
        _scan(np.zeros(8), 1, 2.0, 2, 2, 3, 3, 1e-4, window_projection(100.0, 1e-3, 2), 0.1)
        _WARMUP_SECONDS = time.perf_counter() - start
    return _WARMUP_SECONDS
