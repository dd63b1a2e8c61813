"""Steady state of one harmonic point from a stream of load-point samples (ROS-free).

:class:`PointEstimator` is the sweep_node's estimator (and ``analyze``'s): it takes the samples
of one point in batches of any size, as they arrive, and decides the point by the one settling
engine (:mod:`railpad_sim.settling`: schedule, window fits, decision), so that fed the same
samples it gives the numbers of the batched run. The checks a gap-free stretch of samples
covers run in one :func:`~railpad_sim.settling.scan` (compiled, :data:`COMPILED`, about ten
times fewer cycles per batch than numpy's per-call overhead allows, which matters where the
estimator shares the cores with the stepping processes; or vectorised numpy); where a sample
is missing they go check by check. All agree to rounding (1e-12 relative in the receptance).
:class:`SettleWatch` is the track node's cheap view of the same decision.
"""
from __future__ import annotations

import math

import numpy as np

from . import settling
from .settling import COMPILED, REASON, CheckSchedule, warmup  # noqa: F401  (the nodes' API)
from .steady import SettlingCriteria, SteadyState, fit_harmonic


class PointEstimator:
    """Steady state of one point from the load-point samples taken under its command.

    Steps are counted from ``load_start_step`` (where the harmonic starts at phase zero); the
    checks, windows, fits and decision are the settling engine's
    (:class:`railpad_sim.settling.CheckSchedule`, ``schedule``), with the track's reflection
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
        :func:`~railpad_sim.settling.scan`: the numbers of the check-by-check loop, which then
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
        """Harmonic fit over relative steps ``(a, b]``; None if too few samples there. A
        complete window is fitted by the cached projection, one with missing samples directly."""
        i, j = np.searchsorted(self.r, [a + 1, b + 1])
        if j - i < max(3, 0.5 * (b - a)):
            return None
        if j - i != b - a or b - a != self.window:
            z, _ = fit_harmonic(self.r[i:j] * self.dt_s, self.y[i:j], self.frequency_Hz)
            return z
        return complex(settling.project(self.y, [i], [a], self.schedule)[0])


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
