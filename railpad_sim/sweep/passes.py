"""The speed sweep's points: one wheel pass per (static wheel load, speed), ROS-free.

A :class:`PassPoint` sends a :class:`~railpad_sim.io.wire.wheels.WheelCommand` (``<ns>/
wheel_command``) and is measured on ``<ns>/wheel_pass/samples``: a :class:`PassCollector` takes
the batches of the pass the command started (the first one of this command, ``pass_id`` above
any seen before it was sent, from step 1), checks their step numbers with the one
:class:`~railpad_sim.io.wire.samples.GapCheck`, and at the final batch gives the pass's result
(:func:`railpad_sim.analysis.passes.pass_statistics`, the numbers ``analyze`` gives for the
same samples) - or the reason to run the point again: a batch lost (a gap in the steps, the
first batch missing), a pass that ended short of its planned steps (aborted, replaced, a
step that did not converge: the track_node logs which).
"""
from __future__ import annotations

import dataclasses

from railpad_sim.analysis.passes import assemble_passes, pass_statistics
from railpad_sim.io.wire import results as wire_results
from railpad_sim.io.wire.samples import GapCheck
from railpad_sim.io.wire.wheels import WheelCommand, WheelSamples

from .points import WHEEL_PASS, Point


@dataclasses.dataclass(frozen=True)
class PassPoint(Point):
    """A wheel pass: ``static_load_N`` per wheel at ``speed_m_s`` from ``start_m`` (0: the
    track_node's default start); everything else of the pass is the track_node's ``wheel.*``."""

    speed_m_s: float = 0.0
    start_m: float = 0.0

    stream = WHEEL_PASS
    results = wire_results.PASS
    static_settle = False            # a pass starts in its own static equilibrium

    def label(self) -> str:
        return f"P {self.static_load_N / 1e3:g} kN, {self.speed_m_s:g} m/s"

    def command(self) -> WheelCommand:
        return WheelCommand(self.static_load_N, self.speed_m_s, self.start_m)

    def collector(self, min_pass_id: int, planned_steps: int | None) -> PassCollector:
        return PassCollector(self.command(), min_pass_id, planned_steps)

    def describe(self, result: dict) -> str:
        return (f"peak {result['peak_contact_force_N'] / 1e3:.4g} kN (x "
                f"{result['dynamic_amplification']:.4f}), RMS "
                f"{result['rms_contact_force_N'] / 1e3:.4g} kN, "
                f"{int(result['losses_of_contact'])} loss(es) of contact over "
                f"{int(result['steps'])} steps")


@dataclasses.dataclass(frozen=True)
class Collected:
    """What a batch did to a pass being collected: ``matched`` (it belongs to the pass);
    at the end either ``result`` (the pass's result) or ``retry`` (why to run it again)."""

    matched: bool
    result: dict | None = None
    retry: str = ""
    lost: int = 0       # samples of the pass that never arrived (with a retry)


IGNORED = Collected(False)


class PassCollector:
    """The batches of one pass of ``command`` (see the module docstring). ``min_pass_id``:
    the first pass id the track_node can give it (those below ran before it was sent);
    ``planned_steps``: the pass's steps on the node's model (None: not known, not checked)."""

    def __init__(self, command: WheelCommand, min_pass_id: int, planned_steps: int | None):
        self.command, self.min_pass_id, self.planned_steps = command, min_pass_id, planned_steps
        self.pass_id: int | None = None
        self.batches: list = []
        self.gaps = GapCheck()
        self.resends = 0             # sends after the first, each of which replaces a pass

    def resent(self) -> None:
        """The command went out again (the scheduler's resend): the node, if it had taken the
        first, aborts that pass and starts another (its short end is then no reason to retry)."""
        self.resends += 1

    def _ours(self, b: WheelSamples) -> bool:
        c = self.command
        return (b.pass_id >= self.min_pass_id and b.static_load_N == c.static_load_N
                and b.speed_m_s == c.speed_m_s and (c.start_m == 0 or b.start_m == c.start_m))

    def add(self, b: WheelSamples) -> Collected:
        if not self._ours(b):
            return IGNORED
        if self.pass_id is None or (b.pass_id > self.pass_id and b.first_step == 1):
            # the pass of this command (a later one of it: the command went out again and
            # replaced the first)
            if b.first_step != 1:
                return Collected(True, retry=f"wheel pass {b.pass_id}: its first "
                                             f"{b.first_step - 1} step(s) never arrived",
                                 lost=b.first_step - 1)
            self.pass_id, self.batches, self.gaps = b.pass_id, [], GapCheck()
        elif b.pass_id != self.pass_id:
            return IGNORED
        gap = self.gaps.add(b.pass_id, b)
        if gap is not None:
            return Collected(True, retry=f"wheel pass {gap.describe()}",
                             lost=max(gap.missing, 0))
        self.batches.append(b)
        if not b.final:
            return Collected(True)
        (p,) = assemble_passes([("", x) for x in self.batches])
        steps = int(p.steps.size)
        if self.planned_steps is not None and steps != self.planned_steps and self.resends:
            # replaced by the pass of a resend: that one follows
            self.resends -= 1
            self.min_pass_id, self.pass_id, self.batches = b.pass_id + 1, None, []
            return Collected(True)
        if self.planned_steps is not None and steps != self.planned_steps:
            return Collected(True, retry=f"wheel pass {self.pass_id} ended after {steps} of "
                                         f"{self.planned_steps} steps (aborted, replaced or "
                                         "failed: see the track_node's log)")
        st = pass_statistics(p)
        result = {k: getattr(st, k) for k in wire_results.PASS_FIELDS if hasattr(st, k)}
        result.update(start_m=p.start_m, complete=st.complete and st.missing_steps == 0)
        return Collected(True, result=result)
