"""track_node's pacing, ROS-free: the clock and port a :class:`~.track_runner.TrackRunner` is
given, the steps of a paced chunk, the size of a chunk's pieces and when to warn that the
wanted real-time factor is out of reach."""
from __future__ import annotations

import time
from typing import Protocol

import numpy as np

from railpad_sim.io.wire.samples import SampleBatch
from railpad_sim.io.wire.transfer import TransferBatch
from railpad_sim.io.wire.view import RailView
from railpad_sim.io.wire.wheels import WheelSamples
from railpad_sim.sweep.simulation import LoadCommand
from railpad_sim.sweep.track_status import RTF_WARN_FRACTION, Status

DEBUG, INFO, WARN, ERROR = 10, 20, 30, 40          # the severities of rcutils

#: steps of one piece of a chunk while the settle watch runs (``publish.end_batch_when_settled``
#: or ``command.hold_when_settled_s``): a batch ends, a hold starts, a waiting load command takes
#: effect within this many steps of the deciding step or of the command's arrival (a sample batch
#: under the old load is cut short there)
WATCH_PIECE_STEPS = 100
#: steps of one piece otherwise (10 ms of simulated time at dt 25 us, /clock's default period): a
#: waiting load command takes effect within this many steps. Each piece is one stepper call, whose
#: fixed cost (~0.1 ms: its Python set-up, the kernel's argument checks) these spread thinner
PIECE_STEPS = 400
#: a paced chunk further behind than this many chunks' steps runs flat out from now on (the
#: time behind is not caught up)
BEHIND_CHUNKS = 50
#: the "cannot reach real_time_factor" warning comes again only when the achieved factor has
#: moved by this factor from the one last warned about ...
RATE_WARN_CHANGE = 2.0
#: ... and at most this often (wall s); a new real_time_factor is warned about at once
RATE_WARN_EVERY_S = 300.0


def piece_steps(watching: bool, samples_per_message: int) -> int:
    """Most steps of one stepper call inside a chunk (the node looks for waiting commands, the
    deadline and the publishing rates between two): :data:`WATCH_PIECE_STEPS` while the settle
    watch runs, else :data:`PIECE_STEPS`; never more than a sample batch."""
    return min(samples_per_message, WATCH_PIECE_STEPS if watching else PIECE_STEPS)


def paced_steps(elapsed_s: float, real_time_factor: float, dt_s: float, anchor_step: int,
                step: int, steps_per_s: float, chunk_s: float) -> tuple[int, bool]:
    """Steps one chunk takes at ``real_time_factor`` (> 0), ``elapsed_s`` wall s after the
    anchor (where simulated time stood at ``anchor_step``), now at ``step``; at most what
    ``steps_per_s`` (the measured speed) does in ``chunk_s``. Returns (steps, re-anchor): far
    behind (more than :data:`BEHIND_CHUNKS` chunks) the pacing counts from now on."""
    n = anchor_step + int(elapsed_s * real_time_factor / dt_s) - step
    most = max(1, int(steps_per_s * chunk_s))
    if n > BEHIND_CHUNKS * most:        # hopelessly behind: run flat out, never skip physics
        return most, True
    return min(n, most), False


class Clock(Protocol):
    """Wall time (s): ``monotonic`` for pacing, holds and rates, ``perf_counter`` for the
    deadlines and speed of a chunk."""

    def monotonic(self) -> float: ...

    def perf_counter(self) -> float: ...


class SystemClock:
    """The real clock."""

    @staticmethod
    def monotonic() -> float:
        return time.monotonic()

    @staticmethod
    def perf_counter() -> float:
        return time.perf_counter()


class Port(Protocol):
    """What the runner does to the world: the node publishes and logs; the tests record."""

    def samples(self, batch: SampleBatch) -> None: ...

    def transfer(self, batch: TransferBatch) -> None: ...

    def wheel_samples(self, batch: WheelSamples) -> None: ...

    def clock(self, step: int, dt_s: float) -> None:
        """Simulated time is ``step * dt_s`` (s)."""
        ...

    def arrays(self, node_displacement_m: np.ndarray, pad_force_N: np.ndarray) -> None: ...

    def view(self, view: RailView) -> None:
        """The rail as shown to a user (``publish.visualization`` only)."""

    def health(self, status: Status) -> None: ...

    def real_time_factor(self, achieved: float) -> None: ...

    def log(self, severity: int, text: str) -> None: ...

    def load_in_force(self, command: LoadCommand) -> None:
        """A topic command took effect (the node mirrors it into its load.* parameters)."""
        ...


class RateWarning:
    """When to warn that real_time_factor cannot be reached: the first time, then only when
    the wanted factor changes or the achieved one moves by :data:`RATE_WARN_CHANGE` from the
    last warned about (and :data:`RATE_WARN_EVERY_S` have passed)."""

    def __init__(self):
        self._last: tuple | None = None      # (wanted, achieved, wall s) last warned about

    def check(self, wanted: float, achieved: float, now: float) -> str:
        """The warning line for a measured window, or ''."""
        if not (wanted > 0 and achieved < RTF_WARN_FRACTION * wanted):
            return ""
        last = self._last
        if last is not None and last[0] == wanted:
            w, a, t = last
            moved = achieved <= 0 or a <= 0 or not \
                (1 / RATE_WARN_CHANGE < achieved / a < RATE_WARN_CHANGE)
            if not moved or now - t < RATE_WARN_EVERY_S:
                return ""
        self._last = (wanted, achieved, now)
        return (f"cannot reach real_time_factor {wanted:g}: achieved {achieved:.3g}; running as "
                "fast as possible, no physics skipped (warned again only if this changes "
                "materially)")
