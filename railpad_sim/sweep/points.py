"""The points of a sweep and the state of one point being measured on one track_node.

A :class:`Point` is what the scheduler needs of any kind of sweep point: its place in the
sweep (``index``), its static load (points of one P0 stay on one node while they last: no
re-linearising), a label, its command, the sample stream that measures it (``stream``), the
layout its result is published in (``results``) and whether a new static load is waited out
before it (``static_settle``). :class:`HarmonicPoint` is the receptance sweep's point (P0, f0
under P1, measured on the load-point samples); :class:`railpad_sim.sweep.passes.PassPoint` the
speed sweep's (a wheel pass, measured on the wheel-pass samples).

:class:`PointRun` is one attempt of a point on one track_node: its :class:`Phase`, the command
expected in the samples, when it was sent, and the measurement in progress.
"""
from __future__ import annotations

import dataclasses
import enum
from typing import Any

import numpy as np

from railpad_sim.io.wire import results as wire_results
from railpad_sim.solve.settling import CheckSchedule
from railpad_sim.solve.steady import SettlingCriteria, SteadyState
from railpad_sim.solve.streaming import PointEstimator, TransferFollower
from railpad_sim.sweep.simulation import LoadCommand

from .static_settle import StaticSettler

#: the sample streams a point is measured on (the node feeds both to the scheduler)
LOAD_POINT, WHEEL_PASS = "load_point", "wheel_pass"


@dataclasses.dataclass(frozen=True)
class Point:
    """One measurement of a sweep (any kind)."""

    index: int
    static_load_N: float

    #: the stream of samples that measures the point, the layout of its result, and whether
    #: the ringing of a new static load is waited out before its command
    stream = LOAD_POINT
    results = wire_results.RECEPTANCE
    static_settle = True

    def label(self) -> str:
        return f"P0 {self.static_load_N / 1e3:g} kN"

    # what each kind of point defines: its command, its measurement and its result
    def command(self):
        raise NotImplementedError

    def describe(self, result: dict) -> str:
        """The result in a few words (the progress line)."""
        raise NotImplementedError

    def collector(self, min_pass_id: int, planned_steps: int | None):
        """A point measured on a wheel pass (``stream`` WHEEL_PASS): what takes its pass's
        batches (:class:`railpad_sim.sweep.passes.PassCollector`)."""
        raise NotImplementedError

    def settled(self, result: dict) -> bool:
        """Whether the result is a settled one (else it is listed at the end)."""
        return True

    def estimator(self, dt_s: float, load_start_step: int, settling: SettlingCriteria,
                  wait_periods: float) -> PointEstimator:
        raise NotImplementedError

    def result(self, ss: SteadyState) -> dict:
        raise NotImplementedError

    def follower(self, dt_s: float, load_start_step: int, settling: SettlingCriteria,
                 wait_periods: float) -> TransferFollower:
        """What fits the point's transfer samples where its load point is decided."""
        raise NotImplementedError

    def transfer_rows(self, ss: SteadyState, x_m, receptance, change) -> list:
        raise NotImplementedError

    def reflection_wait(self, waits) -> float:
        """Periods the track's end reflections take (``waits``: ReflectionWaits); 0 here."""
        return 0.0


@dataclasses.dataclass(frozen=True)
class HarmonicPoint(Point):
    """A receptance point: the load ``P0 + P1 sin(2 pi f0 t)`` at the load point, amplitude and
    phase of the load-point displacement once steady."""

    frequency_Hz: float = 0.0
    amplitude_N: float = 1.0

    def label(self) -> str:
        return f"P0 {self.static_load_N / 1e3:g} kN, {self.frequency_Hz:g} Hz"

    def command(self) -> LoadCommand:
        return LoadCommand(self.static_load_N, self.amplitude_N, self.frequency_Hz)

    def estimator(self, dt_s: float, load_start_step: int, settling: SettlingCriteria,
                  wait_periods: float) -> PointEstimator:
        """The steady-state estimator of this point's samples from ``load_start_step`` on."""
        return PointEstimator(self.frequency_Hz, self.amplitude_N, dt_s, load_start_step,
                              settling, wait_periods)

    def reflection_wait(self, waits) -> float:
        return waits(self.frequency_Hz)

    def follower(self, dt_s: float, load_start_step: int, settling: SettlingCriteria,
                 wait_periods: float) -> TransferFollower:
        """The transfer samples' fits on the schedule of :meth:`estimator` (same arguments)."""
        return TransferFollower(CheckSchedule.of(self.frequency_Hz, dt_s, settling,
                                                 wait_periods), load_start_step,
                                self.amplitude_N)

    def result(self, ss: SteadyState) -> dict:
        """The point's result (the fields of ``sweep/results``)."""
        return {"static_load_N": self.static_load_N, "frequency_Hz": self.frequency_Hz,
                "amplitude_N": self.amplitude_N,
                "amplitude_m_per_N": ss.amplitude_m_per_N, "phase_deg": ss.phase_deg,
                "periods": ss.periods, "change": ss.change, "settled": ss.settled}

    def transfer_rows(self, ss: SteadyState, x_m, receptance, change) -> list:
        """The point's transfer responses (the fields of ``sweep/transfer_results``, one row
        per position ``x_m``, receptance complex m/N) at its deciding check ``ss``."""
        return [{"static_load_N": self.static_load_N, "frequency_Hz": self.frequency_Hz,
                 "amplitude_N": self.amplitude_N, "x_m": float(x),
                 "amplitude_m_per_N": float(abs(h)), "phase_deg": float(np.degrees(np.angle(h))),
                 "change": float(c), "settled": ss.settled}
                for x, h, c in zip(x_m, receptance, change)]

    def describe(self, result: dict) -> str:
        return (f"{result['amplitude_m_per_N']:.5e} m/N, {result['phase_deg']:.2f} deg after "
                f"{result['periods']} periods" + ("" if result["settled"] else
                                                  f" (NOT settled: change {result['change']:.2g})"))

    def settled(self, result: dict) -> bool:
        return bool(result["settled"])


class Phase(enum.Enum):
    """Where a point's attempt is."""

    #: ``(P0, 0, 0)`` in force: the ringing of a new static load is waited out first
    SETTLE = "settle"
    #: the point's own command in force: its samples go to the estimator
    MEASURE = "measure"


@dataclasses.dataclass
class PointRun:
    """One attempt of ``point`` on one track_node."""

    point: Point
    own: LoadCommand                 # the point's own command
    command: LoadCommand             # the command expected in the samples now
    phase: Phase
    sent_at: float = 0.0             # clock s of the last send of ``command``
    sends: int = 0                   # sends of ``command``
    last_match: float | None = None  # clock s of the last batch under ``command``
    matched_start: int | None = None  # its load_start_step in those batches
    settle_from: tuple = (0.0, 0.0)  # (P0, displacement) before a static step
    settler: StaticSettler | None = None     # of the SETTLE phase
    estimator: PointEstimator | None = None  # the point's, in the MEASURE phase
    collector: Any = None            # a wheel pass's (railpad_sim.sweep.passes.PassCollector)
    transfer: TransferFollower | None = None  # its transfer samples (a node that sends them)
    decided: SteadyState | None = None  # the load point decided, its transfer samples awaited
    decided_at: float = 0.0          # clock s of that decision

    def expect(self, command: LoadCommand, phase: Phase) -> None:
        """From now on ``command`` is expected (not yet sent)."""
        self.command, self.phase = command, phase
        self.last_match = self.matched_start = None
        self.sends = 0
