"""The sweep's scheduler: a queue of points shared by track_nodes, driven by events and a clock.

ROS-free. The node feeds it events - :meth:`Sweep.on_batch` (a decoded load-point sample
batch of one track_node), :meth:`Sweep.on_wheel_batch` (a wheel-pass batch),
:meth:`Sweep.on_model_change` and :meth:`Sweep.tick` (supervision, every ~0.1 s) -
and it acts through a :class:`Port`: send a command to a track_node, publish a result, log a
line. Time is the ``clock`` it is given (monotonic seconds), so that the tests drive it with a
fake clock and no DDS.

Each point says which stream measures it (:mod:`.points`): a receptance point the load-point
samples (a steady-state estimator), a speed-sweep point its wheel pass's samples
(:class:`~.passes.PassCollector`: done at the pass's final batch, run again when a batch of it
was lost or the pass ended short). Both streams tell that a track_node is alive.

What it decides:

- **queue**: which point a free track_node takes next (:meth:`Sweep._pick`: its own P0 while
  any remain, else a P0 no other node works on, else the far end of the largest group);
- **refusals**: a point its node would reject (a frequency its step cannot resolve, a static
  load that lifts the rail off its pads) fails at once with the reason, checked on the node's
  own model as the node would (no command sent, no resends, no timeout);
- **retries**: a point whose node stops answering, rejects or loses its command, or whose
  samples were lost, goes back to the queue, up to ``point_attempts`` attempts, then fails
  with the reason; a wheel command is sent again only while the node still steps its fixed
  load (it would replace a pass being built);
- **hand-over**: a silent node's point goes to another one; a node that answers again takes
  points again; a restarted node (its steps start again) gets its point re-sent;
- **interference**: a load command that takes effect on a node without this sweep having sent
  it (another participant on ``load_command``) is seen in the next batch, counted, warned
  about, and the point is tried again at once (one attempt) - never a wait for the timeout;
- **timeouts** count only the time the sweep could observe (its own stalls are discounted);
- **ETA** from the points done so far.
"""
from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from typing import Protocol

from railpad_sim.io.config import load_section
from railpad_sim.io.wire.samples import step_gap
from railpad_sim.solve import streaming
from railpad_sim.sweep.simulation import LoadCommand, frequency_limits_Hz

from .config import STATIC_MARGIN, SweepConfig
from .points import LOAD_POINT, WHEEL_PASS, Phase, Point, PointRun
from .static_settle import StaticSettler
from .tracks import Track

DEBUG, INFO, WARN, ERROR = 10, 20, 30, 40          # the severities of rcutils
#: a finished point's progress line is logged at INFO at most this often (s; each one at
#: DEBUG): a fast sweep finishes hundreds of points a second
PROGRESS_EVERY_S = 0.5
#: the supervision runs every ~0.1 s: a gap between two ticks longer than this is the sweep's
#: own stall, not a track_node's silence
OWN_STALL_S = 1.0
#: sends of a command showing no effect before the point is given up on that node
MAX_SENDS = 3


class Port(Protocol):
    """What the scheduler does to the world (the node implements it; tests fake it)."""

    def send(self, track: Track, command) -> None:
        """Send ``command`` (a LoadCommand or a WheelCommand) to the track_node."""
        ...

    def result(self, track: Track, point: Point, result: dict) -> None: ...

    def transfer(self, track: Track, point: Point, rows: list) -> None:
        """Publish a point's transfer responses (rows of ``wire.results.TRANSFER``); called
        only for a track_node that sends transfer samples."""
        ...

    def log(self, severity: int, text: str) -> None: ...

    def subscribed(self, track: Track) -> bool:
        """Whether a track_node listens on the track's load_command topic."""
        ...


class Sweep:
    """The queue of points, their retries and hand-over, over the tracks of ``cfg``."""

    def __init__(self, cfg: SweepConfig, port: Port, clock: Callable[[], float] = time.monotonic,
                 cpu: Callable[[], float] = time.process_time):
        self.cfg, self.port, self.clock, self.cpu = cfg, port, clock, cpu
        self.settings = cfg.settings
        self.timeout = self.settings.point_timeout_s
        self.resend_s = min(2.0, max(0.3, self.timeout / 6.0))
        self.alive_s = max(1.0, min(self.timeout, 3.0))
        self.points: list = cfg.points()
        self.pending: list = list(self.points)
        self.attempts = {p.index: 0 for p in self.points}
        self.results: dict = {}            # index -> (result dict, track name)
        self.transfer_results: dict = {}   # index -> transfer rows (nodes that send them)
        self.failed: dict = {}             # index -> reason
        self.tracks = [Track(ns) for ns in cfg.namespaces]
        self.lost_samples = 0
        self.retries = 0
        self.foreign_commands = 0
        self.beyond_warned: set = set()
        self.complete = False              # every point done or failed
        now = clock()
        self.t_start = self.t_ready = self.idle_since = now
        self.t_first_command: float | None = None
        self.t_last_result: float | None = None
        self.cpu_first_command = self.cpu_last_result = 0.0
        self._last_tick: float | None = None
        self._progress_at = -math.inf

    def describe(self) -> str:
        cfg = self.cfg
        what = (f"{len(cfg.static_loads_N)} static wheel loads x {len(cfg.speeds_m_s)} speeds "
                "of a moving wheel" if cfg.speeds_m_s else
                f"{len(cfg.static_loads_N)} static loads x {len(cfg.frequencies_Hz)} "
                f"frequencies, P1 {cfg.settings.amplitude_N:g} N")
        return (f"sweep of {len(self.points)} points ({what}) on "
                f"{len(self.tracks)} track_node(s) {[t.name for t in self.tracks]}; recording to "
                f"{cfg.mcap_path}")

    def describe_tracks(self, answers: dict, yaml_path: str) -> None:
        """What each track_node models: ``answers[ns]`` its parameters (get_parameters), or
        why there are none (None: no answer); those without fall back on ``yaml_path``."""
        yaml_values = None
        for track in self.tracks:
            values, source = answers.get(track.ns), "live"
            if not isinstance(values, dict):
                if yaml_values is None:
                    yaml_values = load_section(yaml_path, "track_node")
                self.port.log(WARN, f"track_node {track.name}: get_parameters "
                                    f"{values or 'did not answer'}; the recording's track "
                                    f"description comes from {yaml_path}")
                values, source = yaml_values, "yaml"
            for text in track.describe(values, source, self.cfg.settling):
                self.port.log(WARN, text)
        if len({json.dumps(t.track, sort_keys=True, default=str) for t in self.tracks}) > 1:
            self.port.log(WARN, "the track_nodes do not all model the same track: results from "
                                "different namespaces are not comparable")
        for track in self.tracks:
            if track.dt_s is not None:     # the estimator's projections, before the first point
                # (not of a frequency the node refuses: 1 GB for 0.01 Hz at 25 us)
                low, high = frequency_limits_Hz(track.dt_s, track.min_steps_per_period or 1)
                streaming.prepare([f for f in self.cfg.frequencies_Hz if low <= f <= high],
                                  track.dt_s, self.cfg.settling)

    # -- counts ------------------------------------------------------------------------------
    @property
    def in_progress(self) -> int:
        return sum(t.run is not None for t in self.tracks)

    def eta_s(self, now: float | None = None) -> float:
        """Seconds to the last point at the rate of the points finished so far (nan before
        the first)."""
        now = self.clock() if now is None else now
        done = len(self.results) + len(self.failed)
        return (now - self.t_start) / done * (len(self.points) - done) if done else math.nan

    def ready(self) -> None:
        """Timeouts count from now (after warm-up and discovery)."""
        self.t_ready = self.idle_since = self.clock()

    def warm_up(self) -> None:
        """Compile the settling checks a receptance sweep uses (a speed sweep has none; logged
        when it took a while), then :meth:`ready`."""
        if not self.cfg.speeds_m_s:
            seconds = streaming.warmup()
            if seconds is None:
                self.port.log(INFO, f"settling checks run on numpy ({streaming.REASON})")
            elif seconds > 1.0:
                self.port.log(INFO, f"settling checks compiled in {seconds:.1f} s "
                                    "(cached on disk from now on)")
        self.ready()

    # -- events -------------------------------------------------------------------------------
    def on_batch(self, track: Track, b, publisher_changed: Callable[[], bool] = lambda: False):
        """A sample batch of ``track`` (first_step, dt_s, load_start_step, command,
        displacement_m, steps). ``publisher_changed``: whether a new publisher sends them (a
        restarted node), asked only when the steps do not follow on."""
        if self.complete:
            return
        now = self.clock()
        n = int(b.displacement_m.size)
        restarted = False
        lost = 0
        gap = step_gap(track.last_step, b)
        if gap != 0:
            expected = b.first_step - gap
            # a new publisher (restarted track_node) starts its own step count; its first
            # batches may have gone out before it discovered us: that is no loss
            if b.first_step < expected or publisher_changed():
                track.restarts += 1
                restarted = True
                self.port.log(INFO, f"track_node {track.name}: steps start again at "
                                    f"{b.first_step} (restarted or reset)")
                track.last_pass_id = 0                         # its passes count anew
                if track.run is not None and b.command != track.run.command:
                    track.seen_p0 = b.command.static_load_N    # its start-up load
                    track.last_y = float(b.displacement_m[-1])
                    self._start(track, track.run.point, now)
            else:
                lost = gap
                track.lost_samples += gap
                self.lost_samples += gap
                self.port.log(WARN, f"{track.topic('load_point/samples')}: {gap} sample(s) lost "
                                    f"(steps {expected}..{b.first_step - 1} never arrived); "
                                    f"{self.lost_samples} lost in all")
        new_load = b.load_start_step != track.last_load_start
        track.last_step = b.first_step + n - 1
        track.last_load_start = b.load_start_step
        track.last_load_sample = now
        self._alive(track, now)
        track.seen_p0 = b.command.static_load_N
        track.last_y = float(b.displacement_m[-1])
        run = track.run
        if run is None or run.point.stream != LOAD_POINT:
            return
        if b.command != run.command:
            if not restarted and new_load and self._foreign(track, run, b):
                self._interfered(track, b)
            return
        run.last_match = now
        run.matched_start = b.load_start_step
        est = run.estimator
        if lost and run.phase is Phase.MEASURE and run.decided is None and est is not None \
                and est.load_start_step == b.load_start_step:
            # its samples are no longer one stream (the sweep stalled, the queue overflowed):
            # measured again, never decided over the hole
            self._requeue(track, f"track_node {track.name}: {lost} sample(s) of the point lost "
                                 f"(steps {b.first_step - lost}..{b.first_step - 1})")
            self._assign_free(now)
            return
        if run.phase is Phase.SETTLE:
            self._settle(track, b, now)
            return
        if run.decided is not None:       # its transfer samples awaited
            return
        if est is None or est.load_start_step != b.load_start_step:
            run.estimator = est = run.point.estimator(
                b.dt_s, b.load_start_step, self.cfg.settling,
                self._reflection_wait(track, run.point))
        ss = est.add(b.steps, b.displacement_m)
        if ss is not None and track.transfer:
            run.decided, run.decided_at = ss, now
            self._complete_transfer(track)
        elif ss is not None:
            self._complete(track, run.point.result(ss))
        elif run.transfer is not None:
            run.transfer.trim(est.next)

    def on_transfer_batch(self, track: Track, b) -> None:
        """A transfer sample batch of ``track`` (:class:`~railpad_sim.io.wire.transfer.
        TransferBatch`): taken by the point in progress if under its command; a point whose
        load point is decided completes once these samples reach its deciding check."""
        if self.complete:
            return
        gap = step_gap(track.last_transfer_step, b)
        track.last_transfer_step = b.last_step
        if gap > 0:
            self.lost_samples += gap
            self.port.log(WARN, f"{track.topic('transfer/samples')}: {gap} sample(s) lost "
                                f"(steps {b.first_step - gap}..{b.first_step - 1}); the "
                                "transfer fits use the samples there are")
        run = track.run
        if run is None or run.point.stream != LOAD_POINT or run.phase is not Phase.MEASURE \
                or b.command != run.command:
            return
        f = run.transfer
        if f is None or f.load_start_step != b.load_start_step:
            f = run.transfer = run.point.follower(b.dt_s, b.load_start_step, self.cfg.settling,
                                                  self._reflection_wait(track, run.point))
        f.add(b.steps, b.displacement_m, b.x_m)
        if run.decided is not None:
            self._complete_transfer(track)
        elif run.estimator is not None and run.estimator.load_start_step == b.load_start_step:
            f.trim(run.estimator.next)

    def _complete_transfer(self, track: Track, give_up: bool = False) -> None:
        """Complete the decided point of ``track`` once its transfer samples reach the
        deciding check (``give_up``: now, with what there is, NaN where nothing)."""
        run = track.run
        assert run is not None and run.decided is not None
        ss = run.decided
        f = run.transfer if run.transfer is not None and \
            run.transfer.load_start_step == run.matched_start else None
        if not give_up and not (f is not None and f.covers(ss.periods)):
            return
        fitted = f.at(ss.periods) if f is not None else None
        rows = [] if fitted is None else run.point.transfer_rows(ss, *fitted)
        if give_up:
            self.port.log(WARN, f"{run.point.label()}: the transfer samples of track_node "
                                f"{track.name} did not reach the point's deciding step; "
                                f"{len(rows)} transfer response(s) published")
        self._complete(track, run.point.result(ss), rows)

    def on_wheel_batch(self, track: Track, b) -> None:
        """A wheel-pass batch of ``track`` (:class:`~railpad_sim.io.wire.wheels.WheelSamples`):
        taken by the pass of its point in progress if it is that pass's."""
        if self.complete:
            return
        now = self.clock()
        self._alive(track, now)
        track.last_pass_id = max(track.last_pass_id, b.pass_id)
        run = track.run
        if run is None or run.collector is None:
            return
        got = run.collector.add(b)
        if not got.matched:
            return
        run.last_match = now
        if got.lost:        # counted as the load point's are (diagnostics, report)
            track.lost_samples += got.lost
            self.lost_samples += got.lost
        if got.retry:
            self._requeue(track, f"track_node {track.name}: {got.retry}")
            self._assign_free(now)
        elif got.result is not None:
            self._complete(track, got.result)

    def _alive(self, track: Track, now: float) -> None:
        track.last_sample = now
        if track.silent and now > track.lost_at:
            track.silent = False
            self.port.log(INFO, f"track_node {track.name} is answering again")

    def on_model_change(self, track: Track, changes: str) -> None:
        """A track_node's model changed during the sweep: its point in progress fails, it gets
        no more points (the recorded description is no longer its model)."""
        if self.complete or track.changed is not None:
            return
        track.changed = changes
        why = (f"track_node {track.name} changed its model during the sweep ({changes}; "
               "recorded on /parameter_events): its results would no longer be those of the "
               "recorded track")
        self.port.log(ERROR, why + "; it gets no more points")
        if track.run is not None:
            point, track.run = track.run.point, None
            self._fail(point, why)
        if all(t.changed is not None for t in self.tracks):
            for point in list(self.pending):
                self.pending.remove(point)
                self._fail(point, why)
        self._check_done()

    def on_step_failure(self, track: Track, failure: str) -> None:
        """A track_node's ~/status reports a time step that did not converge (``failure``, ''
        when it is not paused by one): the point in progress fails at once with the node's
        reason (the same command would fail again; the node used to stand paused for
        point_timeout_s per attempt), and the node takes the next point (a new command
        restarts it). The first report is a baseline: a failure from before is no point's."""
        if failure == track.step_failure:
            return
        first, track.step_failure = track.step_failure is None, failure
        if first or not failure or self.complete or track.run is None:
            return
        point, track.run = track.run.point, None
        self._fail(point, f"track_node {track.name}: {failure}")
        if not self._assign(track, self.clock()):
            self._check_done()

    def tick(self) -> None:
        """Supervision: resends, timeouts, hand-over, idle waits."""
        if self.complete:
            return
        now = self.clock()
        self._own_stall(now)
        for track in self.tracks:
            if track.run is not None:
                self._watch(track, now)
            elif (not track.silent and track.last_sample is not None
                  and now - track.last_sample > self.timeout):
                track.silent, track.lost_at = True, now
                self.port.log(WARN, f"track_node {track.name} is not answering: no samples for "
                                    f"{now - track.last_sample:.1f} s")
            elif (not track.silent and track.last_sample is None
                  and now - self.t_ready > self.timeout):
                track.silent = True
                self.port.log(WARN, f"track_node {track.name} has not appeared within "
                                    f"{self.timeout:g} s (no samples on "
                                    f"{track.topic('load_point/samples')}); the others go on")
        self._assign_free(now)
        busy = self.in_progress > 0
        if not self.pending or busy or any(self._ready(t, now) for t in self.tracks):
            self.idle_since = now
        elif now - self.idle_since > self.timeout:
            self._idle_timeout(now)
        self._check_done()

    # -- supervision ---------------------------------------------------------------------------
    def _ready(self, track: Track, now: float) -> bool:
        return (track.changed is None and self.port.subscribed(track)
                and track.last_sample is not None and track.last_sample > track.lost_at
                and now - track.last_sample < self.alive_s)

    def _assign_free(self, now: float) -> None:
        for track in self.tracks:
            if track.run is None and self.pending and self._ready(track, now):
                self._assign(track, now)

    def _own_stall(self, now: float) -> None:
        """Timeouts count only time the sweep could observe: when the sweep itself did not run
        (stopped, starved of CPU) for over :data:`OWN_STALL_S`, every wait is moved on by that
        time rather than charged to the track_nodes."""
        last, self._last_tick = self._last_tick, now
        if last is None or now - last < OWN_STALL_S:
            return
        gap = now - last
        for track in self.tracks:
            if track.last_sample is not None:
                track.last_sample += gap
            run = track.run
            if run is not None:
                run.sent_at += gap
                if run.last_match is not None:
                    run.last_match += gap
        self.idle_since += gap
        self.t_ready += gap
        self.port.log(WARN, f"sweep_node itself did not run for {gap:.1f} s (stopped or starved "
                            "of CPU): its timeouts do not count that time")

    def _watch(self, track: Track, now: float) -> None:
        """Re-send a command that shows no effect; hand a point on when its node goes quiet."""
        run = track.run
        assert run is not None
        if run.decided is not None:
            # transfer samples that do not come (a batch of many positions can take a while
            # on a loaded machine: the node's whole answering time)
            if now - run.decided_at > self.timeout:
                self._complete_transfer(track, give_up=True)
            return
        # the node steps its fixed load (not a pass, not busy building one)
        flowing = track.last_load_sample > run.sent_at + 0.1
        if run.last_match is None:
            since_send = now - run.sent_at
            if run.sends >= MAX_SENDS and flowing and since_send > self.resend_s:
                self._requeue(track, f"track_node {track.name} keeps stepping under another "
                                     "load and ignores the command (rejected? see the "
                                     "track_node's log)")
                return
            if since_send > self.resend_s and run.sends < MAX_SENDS and \
                    self.port.subscribed(track) and (flowing or run.point.stream == LOAD_POINT):
                self._send(track, now)
                return
        elif run.point.stream == WHEEL_PASS and \
                track.last_load_sample > run.last_match + self.resend_s:
            self._requeue(track, f"track_node {track.name} steps its fixed load again and the "
                                 "final batch of the point's wheel pass never arrived")
            return
        last = max(run.sent_at, run.last_match or 0.0)
        if now - last > self.timeout:
            track.silent, track.lost_at = True, now
            what = "no samples under the command" if run.last_match is None else \
                "samples stopped"
            self.port.log(ERROR, f"track_node {track.name} is not answering: {what} for "
                                 f"{now - last:.1f} s (timeout {self.timeout:g} s)")
            self._requeue(track, f"track_node {track.name} not answering")

    def _idle_timeout(self, now: float) -> None:
        """No track_node answered within the timeout: one attempt of every waiting point."""
        names = [t.name for t in self.tracks]
        why = (f"no track_node answered within {self.timeout:g} s (namespaces {names}; "
               "is track_node running, on this ROS_DOMAIN_ID?)")
        self.idle_since = now
        left = 0
        for point in list(self.pending):
            self.attempts[point.index] += 1
            if self.attempts[point.index] >= self.settings.point_attempts:
                self.pending.remove(point)
                self._fail(point, f"{why}; tried {self.attempts[point.index]} time(s)")
            else:
                left += 1
        if left:
            self.port.log(WARN, f"{why}: {left} point(s) wait for another timeout "
                                f"(point_attempts {self.settings.point_attempts})")

    def _foreign(self, track: Track, run: PointRun, b) -> bool:
        """Whether the batch's command took effect without this sweep: one it never sent this
        node, or any other once the point's own command had been in force."""
        if b.command not in track.sent:
            return True
        return run.matched_start is not None and b.load_start_step > run.matched_start

    def _interfered(self, track: Track, b) -> None:
        c = b.command
        track.foreign += 1
        self.foreign_commands += 1
        self.port.log(WARN, f"track_node {track.name}: a load command this sweep did not send "
                            f"took effect at step {b.load_start_step} (P0 {c.static_load_N:g} N, "
                            f"P1 {c.amplitude_N:g} N, f0 {c.frequency_Hz:g} Hz): another "
                            f"participant publishes on {track.topic('load_command')}; "
                            f"{self.foreign_commands} such command(s) seen")
        self._requeue(track, f"track_node {track.name} was commanded by another participant")
        self._assign_free(self.clock())

    # -- points -------------------------------------------------------------------------------
    def _send(self, track: Track, now: float) -> None:
        run = track.run
        assert run is not None
        track.sent.add(run.command)
        if run.collector is not None and run.sends:
            run.collector.resent()
        self.port.send(track, run.command)
        run.sent_at, run.sends = now, run.sends + 1
        if self.t_first_command is None:
            self.t_first_command = now
            self.cpu_first_command = self.cpu()

    def _start(self, track: Track, point: Point, now: float) -> None:
        """Send the point's command, after a static settle if its P0 is a new one (and its
        kind waits for that)."""
        own = point.command()
        run = PointRun(point, own, own, Phase.MEASURE)
        if point.stream == WHEEL_PASS:        # its pass: the first one after those seen
            run.collector = point.collector(track.last_pass_id + 1,
                                            track.planned_pass(own)[1])
        elif (point.static_settle and self.cfg.static_settling.max_s > 0
                and track.seen_p0 is not None
                and point.static_load_N != track.seen_p0 and not track.restart_from_rest):
            run.expect(LoadCommand(point.static_load_N, 0.0, 0.0), Phase.SETTLE)
            run.settle_from = (track.seen_p0, track.last_y)
        track.run = run
        track.p0 = point.static_load_N
        self._send(track, now)

    def _settle(self, track: Track, b, now: float) -> None:
        run = track.run
        assert run is not None
        st = run.settler
        if st is None or st.load_start_step != b.load_start_step:
            p0_before, y_before = run.settle_from
            st = run.settler = StaticSettler(
                b.dt_s, b.load_start_step, run.command.static_load_N - p0_before, y_before,
                self.cfg.settling.tolerance * self.settings.amplitude_N * STATIC_MARGIN,
                self.cfg.static_settling.window_s, self.cfg.static_settling.max_s)
        if not st.add(b.steps, b.displacement_m):
            return
        text = (f"track_node {track.name}: static load {run.command.static_load_N / 1e3:g} kN "
                f"after {st.t_s:.2f} s simulated: transient {st.amplitude_m:.1e} m")
        if st.settled:
            self.port.log(INFO, text + f" (< {st.threshold_m:.1e} m)")
        else:
            self.port.log(WARN, text + f", still above {st.threshold_m:.1e} m at "
                                       "static_settling.max_s; measuring anyway")
        run.settler = None
        run.expect(run.own, Phase.MEASURE)
        self._send(track, now)

    def _assign(self, track: Track, now: float) -> bool:
        while self.pending:
            point = self.pending.pop(self._pick(track))
            reason = track.refusal(point.command())
            if reason:
                self._fail(point, f"track_node {track.name} would reject it: {reason}")
                continue
            self.attempts[point.index] += 1
            self._start(track, point, now)
            return True
        return False

    def _pick(self, track: Track) -> int:
        """Where in ``pending`` the next point for ``track`` is: same P0 as its last while any
        remain (no re-linearising); else a P0 no other track_node works on, the one with most
        points left; else share the largest group, working from its other end."""
        same = [i for i, p in enumerate(self.pending) if p.static_load_N == track.p0]
        if same:
            return same[0] if track.direction > 0 else same[-1]
        groups: dict = {}
        for i, p in enumerate(self.pending):
            groups.setdefault(p.static_load_N, []).append(i)
        taken = {t.p0 for t in self.tracks if t is not track and t.run is not None}
        free = [g for p0, g in groups.items() if p0 not in taken]
        track.direction = 1 if free else -1
        group = max(free or groups.values(), key=len)
        return group[0] if track.direction > 0 else group[-1]

    def _complete(self, track: Track, result: dict, transfer: list | None = None) -> None:
        assert track.run is not None
        point, track.run = track.run.point, None
        track.done += 1
        self.results[point.index] = (result, track.name)
        self.t_last_result = self.clock()
        self.cpu_last_result = self.cpu()
        self.port.result(track, point, result)
        if transfer:
            self.transfer_results[point.index] = transfer
            self.port.transfer(track, point, transfer)
        settled = point.settled(result)
        self.progress(f"{point.label()}: {point.describe(result)} on {track.name}",
                      always=not settled)
        if not self._assign(track, self.clock()):
            self._check_done()

    def _fail(self, point: Point, reason: str) -> None:
        self.failed[point.index] = reason
        self.port.log(ERROR, f"point {point.label()} failed: {reason}")
        self.progress(f"{point.label()}: failed", always=True)

    def _requeue(self, track: Track, why: str) -> None:
        assert track.run is not None
        point, track.run = track.run.point, None
        if self.attempts[point.index] >= self.settings.point_attempts:
            self._fail(point, f"{why}; tried {self.attempts[point.index]} time(s)")
        else:
            self.retries += 1
            self.pending.append(point)
            self.pending.sort(key=lambda p: p.index)
            self.port.log(WARN, f"{why}: point {point.label()} goes back to the queue (attempt "
                                f"{self.attempts[point.index]} of {self.settings.point_attempts})")

    def _reflection_wait(self, track: Track, point: Point) -> float:
        """Periods to wait for the end reflections of the track's model (0 if its track
        parameters are not valid: warned at start-up); a wait beyond ``settling.max_periods`` is
        warned about, its point will be reported unsettled."""
        if track.waits is None:
            return 0
        wait = point.reflection_wait(track.waits)
        if wait > self.cfg.settling.max_periods and point.index not in self.beyond_warned:
            self.beyond_warned.add(point.index)
            self.port.log(WARN, f"{point.label()}: the track's end reflections take {wait:g} "
                                "periods to come back and decay (more than settling.max_periods "
                                f"= {self.cfg.settling.max_periods}; a longer or better damped "
                                "track settles sooner): the point will be reported not settled")
        return wait

    def _check_done(self) -> None:
        if not self.complete and not self.pending and self.in_progress == 0:
            self.complete = True

    # -- progress -----------------------------------------------------------------------------
    def progress(self, text: str, always: bool = False) -> None:
        """The line of a finished point: at INFO for the last point, an unsettled or failed
        one, and otherwise at most every :data:`PROGRESS_EVERY_S`; at DEBUG in between."""
        done = len(self.results) + len(self.failed)
        total = len(self.points)
        now = self.clock()
        severity = DEBUG
        if always or done == total or now - self._progress_at >= PROGRESS_EVERY_S:
            severity, self._progress_at = INFO, now
        self.port.log(severity, f"[{done}/{total}] {text}; {now - self.t_start:.1f} s elapsed, "
                                f"ETA {self.eta_s(now):.1f} s")
