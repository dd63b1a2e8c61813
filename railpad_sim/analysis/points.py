"""One recorded harmonic point's samples and its steady state, as the sweep decided it."""
from __future__ import annotations

import math

import numpy as np

from railpad_sim.analysis.records import DEFAULT_TOLERANCE, DEFAULT_WINDOW_PERIODS, Point
from railpad_sim.solve.steady import SteadyState, fit_harmonic
from railpad_sim.solve.streaming import PointEstimator


class PointSamples:
    """The samples of one point (namespace, command, ``load_start_step``) as they stream in.

    With the sweep's ``criteria`` (SettlingCriteria, from the recording) and the track's end
    reflection wait, the samples go batch by batch into the sweep's own estimator
    (:class:`railpad_sim.solve.streaming.PointEstimator`), so that a point the sweep settled is
    settled here, with the same numbers. Without them, or where the samples end before a
    decision (an interrupted run), :meth:`point` fits over the last ``window_periods`` whole
    periods of load time and over the same window one period earlier, from the tail of
    samples kept for it: the memory is bounded by the windows, not by the point's length.
    Steps at or before the latest one seen are taken as re-sent and dropped; steps missing
    are counted (``gaps``).
    """

    def __init__(self, namespace: str, batch, window_periods: int = DEFAULT_WINDOW_PERIODS,
                 tolerance: float = DEFAULT_TOLERANCE, criteria=None,
                 wait_periods: float = 0.0):
        self.namespace, self.batch0 = namespace, batch
        self.window_periods, self.tolerance = window_periods, tolerance
        f0, p1, dt = batch.frequency_Hz, batch.amplitude_N, batch.dt_s
        harmonic = p1 != 0 and f0 > 0
        self.estimator = None
        if criteria is not None and harmonic:
            self.estimator = PointEstimator(f0, p1, dt, batch.load_start_step, criteria,
                                            wait_periods)
        # relative steps the end-of-samples fit reaches back from the last one
        self.reach = int(math.ceil((window_periods + 1) / (f0 * dt))) + 2 if harmonic else 0
        self.steps = np.empty(0, dtype=np.int64)
        self.y = np.empty(0)
        self.count = 0
        self.first: int | None = None
        self.last: int | None = None
        self.result: SteadyState | None = None

    def add(self, batch) -> None:
        r = batch.steps - self.batch0.load_start_step
        keep = r >= 0 if self.last is None else r > self.last
        if not keep.all():
            r, y = r[keep], batch.displacement_m[keep]
        else:
            y = batch.displacement_m
        if r.size == 0:
            return
        if self.first is None:
            self.first = int(r[0])
        self.last = int(r[-1])
        self.count += int(r.size)
        if self.estimator is not None and self.result is None:
            self.result = self.estimator.add(r + self.batch0.load_start_step, y)
            if self.result is not None:     # decided: the end-of-samples fit is not needed
                self.estimator, self.reach = None, 0
        if self.result is not None:
            self.steps, self.y = self.steps[-8:], self.y[-8:]
            return
        steps, ys = np.concatenate([self.steps, r]), np.concatenate([self.y, y])
        cut = np.searchsorted(steps, self.last - self.reach)
        self.steps, self.y = steps[cut:], ys[cut:]

    @property
    def gaps(self) -> int:
        if self.first is None or self.last is None:     # both set by the first samples
            return 0
        return self.last - self.first + 1 - self.count

    def point(self) -> tuple[Point | None, str | None]:
        """(point, None), or (None, the reason it cannot be fitted)."""
        b0 = self.batch0
        f0, p1, dt = b0.frequency_Hz, b0.amplitude_N, b0.dt_s
        if p1 == 0 or f0 <= 0:
            return None, "not a harmonic point"
        if self.count < 8:
            return None, f"only {self.count} samples"
        ss = self.result
        cut_short = False
        if ss is not None:          # decided where (and as) the sweep decided
            receptance, change, settled = ss.receptance_m_per_N, ss.change, ss.settled
            periods = float(ss.periods)
        else:
            cut_short = self.estimator is not None      # the sweep's criteria, undecided
            fitted = self._fit_end()
            if isinstance(fitted, str):
                return None, fitted
            receptance, change, settled, periods = fitted
        return Point(namespace=self.namespace, static_load_N=b0.static_load_N, amplitude_N=p1,
                     frequency_Hz=f0, load_start_step=b0.load_start_step, dt_s=dt,
                     receptance_m_per_N=receptance, change=change, periods=periods,
                     settled=settled, n_samples=self.count, gaps=self.gaps,
                     cut_short=cut_short), None

    def _fit_end(self):
        """(receptance, change, settled, periods) of the end-of-samples fit, or why not."""
        b0 = self.batch0
        f0, p1, dt = b0.frequency_Hz, b0.amplitude_N, b0.dt_s
        t, y = self.steps * dt, self.y
        period = 1.0 / f0
        eps = 1e-6 * dt
        t_end = t[-1]
        periods = t_end / period
        window_periods = self.window_periods
        win = window_periods * period
        spp = period / dt
        if t_end + eps < win or spp * window_periods < 4:
            return (f"only {periods:.3g} load periods recorded, a fit needs "
                    f"{window_periods}" if spp * window_periods >= 4 else
                    f"only {spp:.3g} samples per period")
        last = t > t_end - win + eps
        z1, _ = fit_harmonic(t[last], y[last], f0)
        if t_end + eps >= win + period:
            prev = (t > t_end - win - period + eps) & (t <= t_end - period + eps)
            z0, _ = fit_harmonic(t[prev], y[prev], f0)
            change = abs(z1 - z0) / max(abs(z1), 1e-300)
        else:
            change = math.nan
        return z1 / p1, change, bool(change <= self.tolerance), periods


def steady_point(namespace: str, batches: list, window_periods: int = DEFAULT_WINDOW_PERIODS,
                 tolerance: float = DEFAULT_TOLERANCE, criteria=None,
                 wait_periods: float = 0.0) -> tuple[Point | None, str | None]:
    """Receptance of one group of sample batches (same namespace, command and
    load_start_step; :class:`railpad_sim.io.wire.samples.SampleBatch`), taken in step order:
    :class:`PointSamples` fed with them."""
    batches = sorted(batches, key=lambda b: b.first_step)
    acc = PointSamples(namespace, batches[0], window_periods, tolerance, criteria,
                       wait_periods)
    for b in batches:
        acc.add(b)
    return acc.point()


# --------------------------------------------------------------------------- analysis


