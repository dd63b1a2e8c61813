"""Waiting out the transient of a static load step before a sweep's first point under it."""
from __future__ import annotations

import math

import numpy as np


class StaticSettler:
    """Waits out the transient of a static load step (see :class:`StaticSettling`)."""

    def __init__(self, dt_s: float, load_start_step: int, step_N: float, y_before_m: float,
                 scale_N: float, window_s: float, max_s: float):
        self.dt_s, self.load_start_step = dt_s, int(load_start_step)
        self.n = max(8, int(round(window_s / dt_s)))
        self.max_steps = int(round(max_s / dt_s))
        self.step_N, self.y_before, self.scale = abs(step_N), y_before_m, scale_N
        self.r = np.empty(0, dtype=np.int64)
        self.y = np.empty(0)
        self.prev_mean: float | None = None
        self.amplitude_m = math.inf
        self.threshold_m = math.nan
        self.t_s = 0.0
        self.done = self.settled = False

    def add(self, steps, y) -> bool:
        """Add samples; True once the transient has decayed (or max_s has passed)."""
        r = np.asarray(steps, dtype=np.int64) - self.load_start_step
        keep = r >= 1
        self.r = np.concatenate([self.r, r[keep]])
        self.y = np.concatenate([self.y, np.asarray(y, dtype=float)[keep]])
        while not self.done and self.y.size >= self.n:
            w, end = self.y[:self.n], int(self.r[self.n - 1])
            self.r, self.y = self.r[self.n:], self.y[self.n:]
            mean = float(w.mean())
            spread = float(np.max(np.abs(w - mean)))
            drift = abs(mean - self.prev_mean) if self.prev_mean is not None else math.inf
            self.prev_mean = mean
            compliance = abs(mean - self.y_before) / self.step_N if self.step_N > 0 else 0.0
            self.threshold_m = self.scale * compliance
            self.amplitude_m = max(spread, drift)
            self.t_s = end * self.dt_s
            self.settled = self.amplitude_m <= self.threshold_m
            self.done = self.settled or end >= self.max_steps
        return self.done
