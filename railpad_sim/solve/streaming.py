"""Steady state of one harmonic point from a stream of load-point samples (ROS-free).

:class:`PointEstimator` is the sweep_node's estimator (and ``analyze``'s): it takes the samples
of one point in batches of any size, as they arrive, and decides the point by the one settling
engine (:mod:`railpad_sim.solve.settling`: schedule, window fits, decision), so that fed the same
samples it gives the numbers of the batched run. The checks a gap-free stretch of samples
covers run in one :func:`~railpad_sim.solve.settling.scan` (compiled, :data:`COMPILED`, about ten
times fewer cycles per batch than numpy's per-call overhead allows, which matters where the
estimator shares the cores with the stepping processes; or vectorised numpy); where a sample
is missing they go check by check. All agree to rounding (1e-12 relative in the receptance).
:class:`SettleWatch` is the track node's cheap view of the same decision.
"""
from __future__ import annotations

import math

import numpy as np

from railpad_sim.solve import settling
from railpad_sim.solve.settling import (  # noqa: F401  (the nodes' API)
    COMPILED,
    REASON,
    CheckSchedule,
    warmup,
)
from railpad_sim.solve.steady import SettlingCriteria, SteadyState, fit_harmonic


class PointEstimator:
    """Steady state of one point from the load-point samples taken under its command.

    Steps are counted from ``load_start_step`` (where the harmonic starts at phase zero); the
    checks, windows, fits and decision are the settling engine's
    (:class:`railpad_sim.solve.settling.CheckSchedule`, ``schedule``), with the track's reflection
    wait ``wait_periods`` (``math.inf`` allowed). Fed the same samples, it gives the numbers
    of the batched run.
    """

    def __init__(self, frequency_Hz: float, amplitude_N: float, dt_s: float,
                 load_start_step: int, criteria: SettlingCriteria, wait_periods: float = 0,
                 compiled: bool | None = None):
        self.compiled = COMPILED if compiled is None else bool(compiled) and COMPILED
        self.frequency_Hz, self.amplitude_N, self.dt_s = frequency_Hz, amplitude_N, dt_s
        self.load_start_step = int(load_start_step)
        self.schedule = sch = CheckSchedule.of(frequency_Hz, dt_s, criteria, wait_periods)
        self.spp, self.window, self.shift = sch.spp, sch.window, sch.shift
        self.tolerance, self.beyond = sch.tolerance, sch.beyond
        self.first, self.max_periods = sch.first, sch.max_periods
        self.next = self.first
        self.r = np.empty(0, dtype=np.int64)
        self.y = np.empty(0)
        self.result: SteadyState | None = None
        self.samples = 0

    def check_step(self, n: int) -> int:
        """Relative step of check ``n``."""
        return self.schedule.check_step(n)

    def add(self, steps, y) -> SteadyState | None:
        """Add samples (absolute step numbers, displacement); the result once decided."""
        if self.result is not None:
            return self.result
        r = np.asarray(steps, dtype=np.int64) - self.load_start_step
        keep = r >= 1
        r, y = r[keep], np.asarray(y, dtype=float)[keep]
        if r.size == 0:
            return None
        self.samples += r.size
        self.r = np.concatenate([self.r, r])
        self.y = np.concatenate([self.y, y])
        if self.r[-1] < self.check_step(self.next):        # no check due yet
            return None
        if self.r[-1] - self.r[0] + 1 == self.r.size:      # no sample missing: all at once
            self._scan()
        while self.result is None and self.r[-1] >= self.check_step(self.next):
            n = self.next
            e = self.check_step(n)
            z1 = self._fit(e - self.window, e)
            z0 = self._fit(e - self.shift - self.window, e - self.shift)
            if z1 is not None and z0 is not None:
                change = abs(z1 - z0) / max(abs(z1), 1e-300)
                if change <= self.tolerance or n >= self.max_periods:
                    self.result = SteadyState(self.frequency_Hz, z1 / self.amplitude_N,
                                              float(change), n, self.schedule.settled(change))
            elif n >= self.max_periods:        # samples missing even at the end
                self.result = SteadyState(self.frequency_Hz, complex("nan"), math.inf, n, False)
            self.next += 1
        drop = np.searchsorted(self.r, self.check_step(self.next) - self.shift - self.window + 1)
        if drop:
            self.r, self.y = self.r[drop:], self.y[drop:]
        return self.result

    def _scan(self):
        """Every check whose windows the (gap-free) samples now cover, in one
        :func:`~railpad_sim.solve.settling.scan`: the numbers of the check-by-check loop, which then
        only handles what is left."""
        n, nxt, z, change = settling.scan(self.y, int(self.r[0]), self.schedule, self.next,
                                          self.compiled)
        if n == -2:          # the first check's earlier window starts before the samples
            return
        self.next = nxt
        if n >= 0:
            self.result = SteadyState(self.frequency_Hz, z / self.amplitude_N, change, n,
                                      self.schedule.settled(change))

    def _window_projection(self) -> np.ndarray:
        """The schedule's cached window projection."""
        return self.schedule.projection()

    def _fit(self, a: int, b: int):
        """Harmonic fit over relative steps ``(a, b]`` (:func:`window_fit`)."""
        z = window_fit(self.r, self.y, a, b, self.schedule)
        return None if z is None else complex(z)


def window_fit(r: np.ndarray, y: np.ndarray, a: int, b: int, schedule: CheckSchedule):
    """``z = A + i B`` of the samples ``y`` (at relative steps ``r``; rows of a 2-D ``y``
    fitted each, samples along its last axis) over relative steps ``(a, b]``; None if too few
    samples there. A complete window is fitted by the schedule's cached projection, one with
    missing samples by :func:`railpad_sim.solve.steady.fit_harmonic`."""
    i, j = np.searchsorted(r, [a + 1, b + 1])
    if j - i < max(3, 0.5 * (b - a)):
        return None
    rows = np.atleast_2d(y)
    if j - i != b - a or b - a != schedule.window:
        t = r[i:j] * schedule.dt_s
        z = np.array([fit_harmonic(t, row[i:j], schedule.frequency_Hz)[0] for row in rows])
    else:
        z = np.array([settling.project(row, [i], [a], schedule)[0] for row in rows])
    return z if np.ndim(y) > 1 else z[0]


class TransferFollower:
    """The transfer responses of one harmonic point, fitted where its load point is decided.

    Takes the point's transfer samples (rows: positions) as they arrive and keeps those the
    windows of a check not yet run can still need (:meth:`trim`, told the next check of the
    point's :class:`PointEstimator`); :meth:`at` gives, for the deciding check ``n``, each
    position's ``H = z / P1`` over the very window of the load point's fit (the same
    projection: at the load point itself it is the load point's number to rounding) and its
    change ``|z1 - z0| / |z1|`` from the window one period earlier. Whether the point is
    settled is the load point's decision: a far position's response can be many decades
    smaller and its relative change is reported, not judged.
    """

    def __init__(self, schedule: CheckSchedule, load_start_step: int, amplitude_N: float):
        self.schedule, self.amplitude_N = schedule, float(amplitude_N)
        self.load_start_step = int(load_start_step)
        self.r = np.empty(0, dtype=np.int64)
        self.y: np.ndarray | None = None          # (positions, samples)
        self.x_m: np.ndarray | None = None

    def add(self, steps, displacement_m, x_m) -> None:
        """Samples of absolute steps ``steps``, ``displacement_m[step, position]`` at ``x_m``
        (m from the load point); steps at or before the last one taken are dropped."""
        r = np.asarray(steps, dtype=np.int64) - self.load_start_step
        keep = r >= (1 if self.r.size == 0 else self.r[-1] + 1)
        if not keep.any():
            return
        y = np.asarray(displacement_m, dtype=float)[keep].T
        if self.y is None or self.x_m is None or self.x_m.size != y.shape[0]:
            self.x_m, self.y, self.r = np.array(x_m, dtype=float), y, r[keep]
            return
        self.r = np.concatenate([self.r, r[keep]])
        self.y = np.concatenate([self.y, y], axis=1)

    def trim(self, next_check: int) -> None:
        """Drop the samples no window of checks ``next_check`` on needs."""
        s = self.schedule
        drop = np.searchsorted(self.r, s.check_step(next_check) - s.shift - s.window + 1)
        if drop and self.y is not None:
            self.r, self.y = self.r[drop:], self.y[:, drop:]

    def covers(self, n: int) -> bool:
        """Whether the samples reach check ``n``'s step."""
        return self.r.size > 0 and int(self.r[-1]) >= self.schedule.check_step(n)

    def at(self, n: int):
        """``(x_m, H, change)`` per position at check ``n`` (H complex m/N, NaN where a window
        lacks samples), or None before any sample."""
        if self.y is None or self.x_m is None:
            return None
        s = self.schedule
        e = s.check_step(n)
        nan = np.full(self.x_m.size, complex("nan"))
        z1 = window_fit(self.r, self.y, e - s.window, e, s)
        z0 = window_fit(self.r, self.y, e - s.shift - s.window, e - s.shift, s)
        z1 = nan if z1 is None else z1
        change = np.full(self.x_m.size, np.inf) if z0 is None else \
            np.abs(z1 - z0) / np.maximum(np.abs(z1), 1e-300)
        return self.x_m, z1 / self.amplitude_N, change


class SettleWatch:
    """Whether a track's own load-point samples have reached the step where
    :class:`PointEstimator` (same arguments) decides the point, for the process that steps the
    track: a few microseconds per run of samples where ``PointEstimator.add`` takes tens.

    Runs must follow each other from the first step after ``load_start_step``, as a stepper
    produces them; they go into a growing buffer and only a run that reaches the next check
    calls the compiled scan. Without numba it is the estimator's own path. A run that does
    not follow on ends the watch (never decided): the caller learns nothing, nothing is wrong.
    """

    def __init__(self, frequency_Hz: float, dt_s: float, load_start_step: int,
                 criteria: SettlingCriteria, wait_periods: float = 0,
                 compiled: bool | None = None):
        self.est = est = PointEstimator(frequency_Hz, 1.0, dt_s, load_start_step, criteria,
                                        wait_periods, compiled)
        self.decided = False
        self.ended = False
        self._buf = np.empty(max(1024, 4 * (est.window + est.shift)))
        self._count = 0
        self._r_first = 1                           # relative step of _buf[0]
        self._due = est.check_step(est.next)        # relative step of the next check

    def add_run(self, first_step: int, y: np.ndarray) -> bool:
        """The samples of steps ``first_step, first_step + 1, ...``; True from the run that
        reaches the deciding check on."""
        if self.decided or self.ended:
            return self.decided
        est = self.est
        if not est.compiled:
            self.decided = est.add(np.arange(first_step, first_step + y.size), y) is not None
            return self.decided
        r0 = first_step - est.load_start_step
        if r0 < 1:                                  # steps up to the load start: not used
            y, r0 = y[1 - r0:], 1
        if y.size == 0:
            return False
        if r0 != self._r_first + self._count:
            self.ended = True
            return False
        end = self._count + y.size
        if end > self._buf.size:
            grown = np.empty(max(2 * self._buf.size, end))
            grown[:self._count] = self._buf[:self._count]
            self._buf = grown
        self._buf[self._count:end] = y
        self._count = end
        if self._r_first + end - 1 < self._due:
            return False
        n, nxt, _, _ = settling.scan(self._buf[:end], self._r_first, est.schedule, est.next,
                                     compiled=True)
        if n >= 0:
            self.decided = True
            return True
        if n == -2:                                 # cannot happen from the first step on
            self.ended = True
            return False
        est.next = int(nxt)
        self._due = est.check_step(est.next)
        drop = self._due - est.shift - est.window + 1 - self._r_first
        if drop > self._buf.size // 2:              # the samples no window needs any more
            self._buf[:end - drop] = self._buf[drop:end]
            self._count -= drop
            self._r_first += drop
        return False


def prepare(frequencies_Hz, dt_s: float, criteria: SettlingCriteria) -> None:
    """Compute the window projections that estimators of these frequencies at step ``dt_s``
    (s) will use, ahead of their samples (a sweep, before its first command)."""
    for f in frequencies_Hz:
        PointEstimator(float(f), 1.0, float(dt_s), 0, criteria)._window_projection()
