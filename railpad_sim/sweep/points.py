"""The points of a sweep and the state of one point being measured on one track_node.

A :class:`Point` is what the scheduler needs of any kind of sweep point: its place in the
sweep (``index``), its static load (points of one P0 stay on one node while they last: no
re-linearising) and a label. :class:`HarmonicPoint` is the receptance sweep's point (P0, f0
under P1); a sweep of another kind (static loads x speeds of moving wheels) adds its own
subclass with its own command and measurement, and the scheduler is unchanged.

:class:`PointRun` is one attempt of a point on one track_node: its :class:`Phase`, the command
expected in the samples, when it was sent, and the measurement in progress.
"""
from __future__ import annotations

import dataclasses
import enum

from ..simulation import LoadCommand
from ..steady import SettlingCriteria, SteadyState
from ..streaming import PointEstimator
from .static_settle import StaticSettler


@dataclasses.dataclass(frozen=True)
class Point:
    """One measurement of a sweep (any kind)."""

    index: int
    static_load_N: float

    def label(self) -> str:
        return f"P0 {self.static_load_N / 1e3:g} kN"

    # what each kind of point defines: its command, its measurement and its result
    def command(self) -> LoadCommand:
        raise NotImplementedError

    def estimator(self, dt_s: float, load_start_step: int, settling: SettlingCriteria,
                  wait_periods: float) -> PointEstimator:
        raise NotImplementedError

    def result(self, ss: SteadyState) -> dict:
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

    def result(self, ss: SteadyState) -> dict:
        """The point's result (the fields of ``sweep/results``)."""
        return {"static_load_N": self.static_load_N, "frequency_Hz": self.frequency_Hz,
                "amplitude_N": self.amplitude_N,
                "amplitude_m_per_N": ss.amplitude_m_per_N, "phase_deg": ss.phase_deg,
                "periods": ss.periods, "change": ss.change, "settled": ss.settled}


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

    def expect(self, command: LoadCommand, phase: Phase) -> None:
        """From now on ``command`` is expected (not yet sent)."""
        self.command, self.phase = command, phase
        self.last_match = self.matched_start = None
        self.sends = 0
