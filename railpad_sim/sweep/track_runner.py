"""track_node's stepping, ROS-free: pacing, holds, the settle watch, wheel passes, the command
inbox and what is due for publishing.

:class:`TrackRunner` steps a :class:`~railpad_sim.sweep.simulation.TrackSimulation` (or a wheel pass
instead of it) and acts through a :class:`Port` (the node publishes, the tests record). Time is
the :class:`Clock` it is given (``monotonic`` and ``perf_counter`` seconds; the real one by
default), so that the tests drive pacing, holds and rate warnings with a fake clock and no DDS,
as :mod:`railpad_sim.sweep.scheduler` is driven.

Threads: :meth:`TrackRunner.command_arrived` and :meth:`TrackRunner.commands_lost` may be called
from any thread (they only fill the inbox and call ``wake``); everything else runs on the
node's executor thread, one call at a time. The wheel-pass kernels compile on a background
thread at the first wheel command (:meth:`TrackRunner.wheel_command`).
"""
from __future__ import annotations

import threading
import time
from collections.abc import Callable

import numpy as np

from railpad_sim.io.wire.samples import SampleBatch
from railpad_sim.io.wire.transfer import TransferBatch
from railpad_sim.io.wire.view import RailView
from railpad_sim.io.wire.wheels import WheelCommand
from railpad_sim.solve import streaming
from railpad_sim.solve.bathe import StepConvergenceError
from railpad_sim.solve.steady import ReflectionWaits, SettlingCriteria
from railpad_sim.sweep.commands import CommandInbox
from railpad_sim.sweep.pass_session import PassSession, WheelParams
from railpad_sim.sweep.simulation import LoadCommand, TrackSimulation
from railpad_sim.sweep.track_settings import (
    Commands,
    Pacing,
    Publishing,
    Stepping,
    transfer_positions_m,
)
from railpad_sim.sweep.track_status import StatusTracker

from ..errors import LoadRejected, RailpadSimError
from .track_pacing import (  # noqa: F401 - the runner's interface, importable from here
    DEBUG,
    ERROR,
    INFO,
    PIECE_STEPS,
    WARN,
    WATCH_PIECE_STEPS,
    Clock,
    Port,
    RateWarning,
    SystemClock,
    paced_steps,
    piece_steps,
)


def warm_up_pass(sim: TrackSimulation, params: WheelParams) -> None:
    """Compile (or load from numba's disk cache) the kernels of a wheel pass on ``sim``'s
    model: a throwaway pass of two steps (a model it cannot take is the command's to report)."""
    try:
        PassSession(sim.config, sim.dt_s, params, WheelCommand(1e3, 10.0, 0.0), 0).advance(2)
    except Exception:       # noqa: BLE001 - a warm-up only: the real pass reports errors
        return


def in_thread(work: Callable[[], None]) -> None:
    """Run ``work`` on a daemon thread (the default background of :class:`TrackRunner`)."""
    threading.Thread(target=work, name="wheel-pass compile", daemon=True).start()


class TrackRunner:
    """The stepping of one track_node. ``flat``: its parameters (``{"section.name": value}``);
    ``wake``: called (from any thread) when work waits for :meth:`apply_waiting`; ``warm_pass``
    (sim, wheel params): compiles the wheel-pass kernels, run by ``background`` at the first
    wheel command (None: nothing to compile, passes start at once)."""

    def __init__(self, sim: TrackSimulation, flat: dict, port: Port,
                 clock: Clock | None = None, wake: Callable[[], None] = lambda: None,
                 warm_pass: Callable[[TrackSimulation, WheelParams], None] | None = None,
                 background: Callable[[Callable[[], None]], None] = in_thread):
        self.port, self.clock, self.wake = port, clock or SystemClock(), wake
        self.sim = sim
        self._watch: tuple | None = None     # (key, SettleWatch) of the command in force
        self._held_at: float | None = None   # monotonic s: stepping stopped, the point settled
        self._stepping = False    # inside advance (a command taken there steps on by itself)
        self._held_in_window = False   # a hold since the last status: its rate is no measure
        self._waits: ReflectionWaits | None = None   # of the sim and criteria in force
        self._pad_report: dict = {}   # id(pads) -> (separations reported, extrapolation warned)
        self.read_settings(flat)
        self.paused = False
        self.inactive = False     # a lifecycle node's inactive state: no stepping, state kept
        self.steps_requested = 0
        self.status = StatusTracker()
        self.failure: str | None = None    # the last step that did not converge, if any
        self.failed = False                # paused because of it (until reset or resume)
        # moving wheels (railpad_sim.sweep.pass_session): a pass runs instead of the fixed load
        self.wheel_pass: PassSession | None = None      # the pass running or the last one
        self.passes = 0                                 # wheel commands accepted
        self._warm_pass, self._background = warm_pass, background
        self._compiling = False             # the wheel-pass kernels compile in the background
        self._compiled = threading.Event()  # ... and are ready (or nothing to compile)
        if warm_pass is None:
            self._compiled.set()
        self._pass_waits = False            # the pass accepted waits for that compile
        self.compile_seconds = 0.0          # the wheel-pass kernels' compile took (wall s)
        self.inbox = CommandInbox()
        self.rate_warning = RateWarning()
        self._last_array = self._last_clock = -float("inf")
        self._steps_per_s = 2000.0      # running estimate of the stepping speed
        now = self.clock.monotonic()
        self._status_wall, self._status_step = now, sim.step
        self._status_of: int | None = None     # id of what was stepped in the last window
        self._status_windows = 0        # status windows measured
        self._reanchor()

    # -- settings ----------------------------------------------------------------------------
    def read_settings(self, flat: dict) -> None:
        """The node's settings from its parameters (validated before)."""
        self.pacing = Pacing.from_flat(flat)
        self.publishing = Publishing.from_flat(flat)
        self.settling = SettlingCriteria.from_flat(flat)
        self.stepping = Stepping.from_flat(flat)
        self.commands = Commands.from_flat(flat)
        self.wheel_params = WheelParams.from_flat(flat)
        if self.watching:
            streaming.warmup()
        self.sim.restart_from_rest = self.commands.restart_from_rest

    @property
    def watching(self) -> bool:
        """Whether the settle watch runs (for ending batches or holding where points settle)."""
        return self.publishing.end_batch_when_settled or self.commands.hold_when_settled_s > 0

    @property
    def stepped(self):
        """What is stepped now: the running wheel pass, else the fixed-load track."""
        p = self.wheel_pass
        return p if p is not None and p.running and not self._pass_waits else self.sim

    @property
    def holding(self) -> bool:
        """Stepping stands still: a settled point's hold, or a pass waiting on its compile."""
        return self._held_at is not None or self._pass_waits

    def _reanchor(self) -> None:
        self._anchor_wall, self._anchor_step = self.clock.monotonic(), self.stepped.step

    # -- stepping ----------------------------------------------------------------------------
    def _held(self) -> bool:
        """Whether stepping stands still after a settled point (``command.hold_when_settled_s``,
        not yet over, no command since)."""
        if self._held_at is None:
            return False
        if self.clock.monotonic() - self._held_at < self.commands.hold_when_settled_s:
            return True
        self._end_hold()
        return False

    def _end_hold(self) -> None:
        """Stepping may go on; real-time pacing counts from now (held time is not caught up)."""
        self._held_at = None
        self._reanchor()

    def tick(self) -> None:
        """One chunk (the node's chunk timer): the steps due by the pacing, then what is due
        for publishing."""
        clock = self.clock
        budget = self.pacing.chunk_period_s
        if self._pass_waits:
            self._start_compiled_pass()
        if (self._held() or self._pass_waits) and not self.paused:
            self._reanchor()
            self.publish_due()
            return
        n = 0
        if self.paused:
            # the step service's steps, a chunk's worth at a time: the node answers between
            if self.steps_requested > 0:
                self.steps_requested -= self.advance(
                    self.steps_requested, deadline=clock.perf_counter() + budget)
                if self.steps_requested == 0:
                    self.publish_due(force=True)
        elif self.pacing.real_time_factor > 0:
            stepped = self.stepped
            n, behind = paced_steps(clock.monotonic() - self._anchor_wall,
                                    self.pacing.real_time_factor, stepped.dt_s,
                                    self._anchor_step, stepped.step, self._steps_per_s, budget)
            if behind:
                self._reanchor()
        else:
            # as fast as possible: step for the whole chunk period. (A step count from the
            # measured speed would leave the core idle whenever the estimate runs low, as it
            # does when other processes share the cores.)
            self.advance(None, deadline=clock.perf_counter() + budget)
        if n > 0:
            self.advance(n)
        self.publish_due()

    def advance(self, n: int | None, deadline: float | None = None) -> int:
        """``n`` steps, or pieces of steps until ``deadline`` (perf_counter s), whichever ends
        first; samples published in batches, waiting load commands applied between pieces.
        Returns the steps taken. A step that does not converge pauses stepping."""
        self._stepping = True
        try:
            if self.stepped is not self.sim:
                return self._advance_pass(n, deadline)
            return self._advance_pieces(n, deadline)
        except StepConvergenceError as exc:
            # the state is that after the last completed step; nothing is stepped past it
            self.paused = True
            self.steps_requested = 0
            self.failure, self.failed = f"{exc} (at step {self.sim.step})", True
            self.port.log(ERROR, f"{exc}; stepping paused at step {self.sim.step} "
                                 "(reset, a new load command then resume, to go on)")
            return 0
        finally:
            self._stepping = False

    def _measured(self, done: int, spent: float) -> None:
        if spent > 0 and done:
            self._steps_per_s = max(1000.0, 0.7 * self._steps_per_s + 0.3 * (done / spent))

    def _advance_pieces(self, n: int | None, deadline: float | None) -> int:
        clock, sim = self.clock, self.sim
        chunk = self.publishing.samples_per_message
        poll = piece_steps(self.watching, chunk)
        start = clock.perf_counter()
        done = 0
        batch: list = []          # the samples of the batch being filled, in pieces
        far: list = []            # and those at the transfer positions, if any
        filled = 0                # samples in it
        first = sim.step + 1
        while (n is None or done < n) and (deadline is None or clock.perf_counter() < deadline):
            if self.inbox:
                # the samples so far were taken under the old load: they go out first
                self._publish_batch(first, batch, far)
                batch, far, filled, first = [], [], 0, sim.step + 1
                self.apply_waiting()
            k = min(poll, poll if n is None else n - done, chunk - filled)
            batch.append(sim.advance(k))
            if sim.transfer_x_m.size:
                far.append(sim.transfer_m)
            done += k
            filled += k
            settled = self._settled_in(batch[-1])       # sees every run, so never short-cut
            if filled >= chunk or settled:
                self._publish_batch(first, batch, far)
                batch, far, filled, first = [], [], 0, sim.step + 1
            if settled and self.commands.hold_when_settled_s > 0 and not self.paused:
                self._held_at = clock.monotonic()
                self._held_in_window = True      # no "cannot reach" warning for this window
                break
            self.publish_due()          # the configured rates, however long the chunk
        self._publish_batch(first, batch, far)
        self._measured(done, clock.perf_counter() - start)
        return done

    def _advance_pass(self, n: int | None, deadline: float | None) -> int:
        """The wheel pass's share of :meth:`advance`: its samples in batches of
        ``publish.samples_per_message`` (the rest at the chunk's end); at the pass's end (or a
        step that does not converge: the pass fails, the fixed load goes on) the final batch
        and the report."""
        clock, wp = self.clock, self.wheel_pass
        assert wp is not None       # called while the pass runs (see stepped)
        chunk = self.publishing.samples_per_message
        poll = piece_steps(False, chunk)        # a pass has no settle watch
        start, done = clock.perf_counter(), 0
        if deadline is None:        # paced: a chunk period at most, whatever the estimate says
            deadline = start + self.pacing.chunk_period_s
        try:
            while wp.running and (n is None or done < n) and clock.perf_counter() < deadline:
                done += wp.advance(min(poll, poll if n is None else n - done,
                                       chunk - wp.pending))
                if wp.pending >= chunk:
                    self._publish_wheel_batch()
                self.publish_due()
        except StepConvergenceError as exc:
            self.failure = f"{exc} (at wheel pass {wp.pass_id} step {wp.step})"
            wp.fail(self.failure)
        self._publish_wheel_batch()
        if not wp.running:
            self._end_pass()
        self._measured(done, clock.perf_counter() - start)
        return done

    def _settled_in(self, y: np.ndarray) -> bool:
        """Whether the steps just taken (``y``, the last ``y.size`` of them) bring the harmonic
        command in force to its steady state by the ``settling.*`` checks (once per command;
        False unless ``publish.end_batch_when_settled`` or ``command.hold_when_settled_s``)."""
        if not self.watching:
            return False
        sim = self.sim
        c = sim.command
        key = (id(sim), sim.load_start_step, c, self.settling)
        if self._watch is None or self._watch[0] != key:
            watch = None
            if c.amplitude_N != 0.0 and c.frequency_Hz > 0.0:
                waits = self._waits
                if waits is None or waits.model is not sim.model or \
                        waits.criteria != self.settling:
                    waits = self._waits = ReflectionWaits(sim.model, self.settling)
                watch = streaming.SettleWatch(c.frequency_Hz, sim.dt_s, sim.load_start_step,
                                              self.settling, waits(c.frequency_Hz))
            self._watch = (key, watch)
        watch = self._watch[1]
        if watch is None or watch.decided:
            return False         # a batch ends once per command
        return watch.add_run(sim.step - y.size + 1, y)

    # -- publishing --------------------------------------------------------------------------
    def _publish_batch(self, first: int, pieces: list, far: list | None = None) -> None:
        """One sample batch of the steps ``first, first + 1, ...`` (all under the load in
        force now), and one of the same steps at the transfer positions (``far``, if any)."""
        if not pieces:
            return
        sim = self.sim
        y = pieces[0] if len(pieces) == 1 else np.concatenate(pieces)
        self.port.samples(SampleBatch(first_step=first, dt_s=sim.dt_s,
                                      load_start_step=sim.load_start_step, command=sim.command,
                                      displacement_m=y))
        if far:
            self.port.transfer(TransferBatch(
                first_step=first, dt_s=sim.dt_s, load_start_step=sim.load_start_step,
                command=sim.command, x_m=sim.transfer_x_m, displacement_m=np.concatenate(far)))

    def _publish_wheel_batch(self) -> None:
        batch = self.wheel_pass.take_batch() if self.wheel_pass is not None else None
        if batch is not None:
            self.port.wheel_samples(batch)

    def publish_due(self, force: bool = False) -> None:
        """/clock and the displacement and pad-force arrays, where their wall rates make them
        due (``force``: both now)."""
        now = self.clock.monotonic()
        rate = self.publishing.clock_rate_Hz
        if rate > 0 and (force or now - self._last_clock >= 1.0 / rate):
            self._last_clock = now
            self.port.clock(self.sim.step, self.sim.dt_s)
        rate = self.publishing.array_rate_Hz
        if force or (rate > 0 and now - self._last_array >= 1.0 / rate):
            self._last_array = now
            stepped = self.stepped
            w, pads_N = stepped.node_displacement_m(), stepped.pad_force_N()
            self.port.arrays(w, pads_N)
            if self.publishing.visualization:
                self.port.view(self.rail_view(w, pads_N))

    def rail_view(self, w: np.ndarray, force: np.ndarray) -> RailView:
        """What is stepped now, as shown to a user: the rail's displacement ``w`` and pad forces
        ``force``, and the wheels of a running pass."""
        stepped = self.stepped
        if stepped is self.sim:
            return RailView(step=self.sim.step, dt_s=self.sim.dt_s,
                            node_x_m=self.sim.model.node_x_m, node_displacement_m=w,
                            pad_x_m=self.sim.model.pad_x_m, pad_force_N=force,
                            load_x_m=self.sim.model.load_x_m)
        engine = stepped.engine
        wheels = engine.wheel_state()
        return RailView(step=stepped.step, dt_s=stepped.dt_s, node_x_m=engine.model.node_x_m,
                        node_displacement_m=w, pad_x_m=engine.model.pad_x_m, pad_force_N=force,
                        load_x_m=engine.model.load_x_m, wheel_x_m=wheels["x_m"],
                        wheel_displacement_m=wheels["wheel_displacement_m"],
                        wheel_contact_force_N=wheels["contact_force_N"],
                        wheel_radius_m=stepped.params.radius_m)

    def status_window(self) -> None:
        """The status timer: the real-time factor achieved since the last call, the health,
        the pads' news, a flood and a rate warning where due."""
        now = self.clock.monotonic()
        dt_wall = now - self._status_wall
        stepped = self.stepped
        # a window in which a pass started or ended measures neither of the two
        switched = self._status_of not in (None, id(stepped))
        self._status_of = id(stepped)
        # a reset or rebuild in the window restarted time at step 0: count from there (a lower
        # bound, the rebuild's wall time included) and do not judge the window
        restarted = not switched and stepped.step < self._status_step
        steps = stepped.step - (0 if restarted else self._status_step)
        achieved = steps * stepped.dt_s / dt_wall if dt_wall and not switched else 0.0
        self._status_wall, self._status_step = now, stepped.step
        held, self._held_in_window = self._held_in_window or switched, self.holding
        self._report_pads()
        flood = self.inbox.flood_report(now)
        if flood:
            self.port.log(WARN, flood)
        first = self._status_windows == 0 or restarted
        self._status_windows += 1
        self.publish_health(achieved, measured=not (held or first))
        if self.paused:
            return
        self.port.real_time_factor(achieved)
        # the first window holds the start (discovery, the first chunks): no measure
        if not held and not first:
            warning = self.rate_warning.check(self.pacing.real_time_factor, achieved, now)
            if warning:
                self.port.log(WARN, warning)

    def publish_health(self, achieved: float = 0.0, measured: bool = False) -> None:
        """The status (:mod:`railpad_sim.sweep.track_status`) to the port."""
        self.port.health(self.status.update(
            self.sim, paused=self.paused, holding=self.holding or self.inactive,
            inactive=self.inactive, real_time_factor=achieved,
            wanted_real_time_factor=self.pacing.real_time_factor, rtf_measured=measured,
            failure=self.failure, failed=self.failed,
            commands=self.inbox.counts(self.clock.monotonic()), wheel_pass=self.wheel_pass))

    def _report_pads(self) -> None:
        """Nonlinear pads: new separations (INFO) and, once per model, the law's extrapolation
        beyond its fitted preloads (WARN)."""
        pads = self.sim.pads
        if pads is None:
            return
        count, warned = self._pad_report.get(id(pads), (0, False))
        if pads.separations > count:
            self.port.log(INFO, f"pads: {pads.separations} separation(s) since the model was "
                                f"built, {pads.separated} pad(s) separated now")
        extra = pads.extrapolation()
        if extra and not warned:
            self.port.log(WARN, f"pad law used beyond its fitted range: {extra}")
            warned = True
        self._pad_report = {id(pads): (pads.separations, warned)}

    # -- load commands -----------------------------------------------------------------------
    def command_arrived(self, cmd: LoadCommand) -> None:
        """A load command received (any thread): into the inbox, the node woken."""
        self.inbox.put(cmd, self.clock.monotonic())
        self.wake()

    def commands_lost(self, n: int) -> None:
        """The middleware lost ``n`` commands (a flood overran the subscription's queue)."""
        self.inbox.lost(n, self.clock.monotonic())

    def apply_waiting(self) -> bool:
        """Apply the waiting commands (the last one accepted wins: those before it would be in
        force for zero steps) and start a pass whose kernels are now compiled; True if any
        command was waiting. A flood is logged here (at most every few seconds)."""
        if self._pass_waits:
            self._start_compiled_pass()
        waiting = self.inbox.take()
        flood = self.inbox.flood_report(self.clock.monotonic())
        if flood:
            self.port.log(WARN, flood)
        if not waiting:
            return False
        for k in range(len(waiting) - 1, -1, -1):
            if self._on_command(waiting[k]):
                self.inbox.superseded(k)
                break
        return True

    def _on_command(self, cmd: LoadCommand) -> bool:
        """Apply one load command; False if it is rejected (the previous load stays)."""
        try:
            refactored = self.sim.apply(cmd)
        except LoadRejected as exc:     # a peer's bad input: a warning, the node goes on
            self.port.log(WARN, f"load command rejected, previous load stays: {exc}")
            return False
        except Exception as exc:    # no command may end the node (apply changes nothing then)
            self.port.log(WARN, f"load command rejected, previous load stays: {cmd}: the "
                                f"solve failed ({type(exc).__name__}: {exc})")
            return False
        self._log_load(cmd, refactored, "load_command")
        if self.failed and self.commands.restart_from_rest:
            # a fresh experiment from rest: nothing of the failed step carries over
            self.failed = self.paused = False
            self.port.log(INFO, "stepping resumed after the failed step: the new command "
                                "starts from rest (command.restart_from_rest)")
        self.port.load_in_force(self.sim.command)
        self._release_hold()
        return True

    def _log_load(self, cmd: LoadCommand, refactored: bool, source: str) -> None:
        """A new load in force: at INFO when it re-linearises (a new P0: a few per sweep), at
        DEBUG otherwise (a sweep sends hundreds of commands)."""
        self.port.log(INFO if refactored else DEBUG,
                      f"load P0 {cmd.static_load_N:g} N, P1 {cmd.amplitude_N:g} N, f0 "
                      f"{cmd.frequency_Hz:g} Hz from step {self.sim.step} ({source})"
                      + (" (re-linearised)" if refactored else ""))

    def _release_hold(self) -> None:
        """A new load in force ends a hold; at real_time_factor 0 stepping starts at once, not
        at the next tick up to a chunk period away."""
        if self._held_at is None:
            return
        self._end_hold()
        if self.pacing.real_time_factor == 0 and not self.paused and not self._stepping:
            self.tick()

    def set_load(self, cmd: LoadCommand) -> bool:
        """The load.* parameters' command (validated by :func:`check_load`); False if the
        simulation rejects it after all (the node then mirrors the load in force back)."""
        try:
            refactored = self.sim.apply(cmd)
        except LoadRejected as exc:        # (validated just before: not expected)
            self.port.log(WARN, f"load.* rejected, previous load stays: {exc}")
            return False
        self._log_load(cmd, refactored, "load.* parameters")
        self._release_hold()
        return True

    # -- wheel passes ------------------------------------------------------------------------
    def wheel_command(self, cmd: WheelCommand) -> None:
        """A wheel command: its pass replaces the fixed load (and a pass running) at once, or,
        the first time, once the wheel-pass kernels have compiled in the background (stepping
        stands still meanwhile, the status says ``holding``)."""
        try:
            session = PassSession(self.sim.config, self.sim.dt_s, self.wheel_params, cmd,
                                  self.passes + 1)
        except RailpadSimError as exc:
            self.port.log(WARN, f"wheel command rejected: {exc}")
            return
        except Exception as exc:    # no command may end the node
            self.port.log(WARN, f"wheel command rejected: {cmd}: the pass cannot be built "
                                f"({type(exc).__name__}: {exc})")
            return
        old = self.wheel_pass
        if old is not None and old.running:
            old.abort(f"replaced by wheel pass {session.pass_id}")
            self._end_pass()
        self.passes += 1
        self.wheel_pass = session
        self._held_at = None
        w = session.spec.wheels
        self.port.log(INFO,
                      f"wheel pass {session.pass_id}: {w.n_wheels} wheel(s) x "
                      f"{cmd.static_load_N:g} N at {cmd.speed_m_s:g} m/s from {w.start_m:g} m "
                      f"to {session.engine.end_m:g} m, {session.n_steps} steps "
                      f"({self.wheel_params.model} wheels, {session.spec.pad_model} pads, "
                      f"roughness {self.wheel_params.roughness})")
        self._pass_waits = True
        if not self._compiled.is_set() and not self._compiling:
            self._compile_passes()
        self._start_compiled_pass()

    def _compile_passes(self) -> None:
        """Start the wheel-pass kernels' compile (once per process) in the background."""
        assert self._warm_pass is not None
        warm, sim, params = self._warm_pass, self.sim, self.wheel_params
        self._compiling = True
        self.port.log(INFO, "wheel pass waits for the wheel-pass kernels (compiled on the "
                            "first wheel command only, in the background, or loaded from "
                            "numba's disk cache); the node answers meanwhile")

        def work() -> None:
            start = time.perf_counter()
            try:
                warm(sim, params)
            finally:
                self.compile_seconds = time.perf_counter() - start
                self._compiled.set()
                self.wake()
        self.publish_health()
        self._background(work)

    def _start_compiled_pass(self) -> None:
        """The accepted pass starts once its kernels are ready."""
        if not self._pass_waits or not self._compiled.is_set():
            return
        if self._compiling:
            self._compiling = False
            self.port.log(INFO, f"wheel-pass kernels ready after {self.compile_seconds:.1f} s")
        self._pass_waits = False
        self._steps_per_s = 1000.0      # the pass steps at its own speed: measured afresh
        self._reanchor()

    def _end_pass(self) -> None:
        """The pass is over (finished, aborted, failed): its final batch out, reported; the
        fixed-load track steps on from where it stood."""
        self._pass_waits = False
        self._publish_wheel_batch()
        wp = self.wheel_pass
        assert wp is not None       # called once a pass has ended
        self.port.log(ERROR if wp.state == "failed" else INFO, wp.describe_end())
        self._steps_per_s = 1000.0
        self._reanchor()
        self.publish_health()

    def abort_pass(self, reason: str) -> None:
        """End a pass that runs (or waits on its compile)."""
        if self.wheel_pass is not None and self.wheel_pass.running:
            self.wheel_pass.abort(reason)
            self._end_pass()

    # -- lifecycle ---------------------------------------------------------------------------
    def hold(self) -> None:
        """A lifecycle node deactivated (its chunks no longer call :meth:`tick`): simulated
        time stands still where it is, the state kept; /clock, the arrays and a status
        (``holding``, message ``inactive``) go out at the step held."""
        self.inactive = True
        self.publish_due(force=True)
        self.publish_health()

    def activated(self) -> None:
        """Stepping goes on from the step held; the pacing and the status window count from
        now (the time inactive is neither caught up nor judged)."""
        self.inactive = False
        self._reanchor()
        self._status_wall, self._status_step = self.clock.monotonic(), self.stepped.step
        self._held_in_window = True

    # -- services ----------------------------------------------------------------------------
    def reset(self) -> str:
        """Back to the static equilibrium at t = 0 (a pass running is aborted)."""
        self.abort_pass("reset")
        self.sim.reset()
        self.failed = False
        self._watch = None        # the same command from step 0 again: a new watch
        self._held_at = None
        self._reanchor()
        self.publish_due(force=True)
        return "reset to static equilibrium, t = 0"

    def pause(self) -> str:
        self.paused = True
        self.publish_due(force=True)
        return f"paused at step {self.sim.step}"

    def resume(self) -> str:
        self.paused = False
        self.failed = False
        self.steps_requested = 0
        self._reanchor()
        return f"resumed at step {self.sim.step}"

    def step(self) -> tuple[bool, str]:
        """``step.count`` more steps while paused (taken by :meth:`tick`, a chunk at a time)."""
        if not self.paused:
            return False, "step is only allowed while paused"
        n = self.stepping.count
        self.steps_requested += n
        return True, f"stepping {n} from step {self.sim.step} ({self.steps_requested} to go)"

    # -- parameters --------------------------------------------------------------------------
    def rebuilt(self, sim: TrackSimulation) -> None:
        """The model was rebuilt from new parameters: ``sim`` steps from now on (t = 0)."""
        self.abort_pass("the model was rebuilt from new parameters")
        self.sim = sim
        sim.restart_from_rest = self.commands.restart_from_rest
        self._watch = self._held_at = None
        self._reanchor()

    def settings_changed(self, names: set) -> None:
        """Node settings ``names`` changed (read by :meth:`read_settings` before)."""
        if "publish.decay_positions" in names:
            self.sim.record_at(transfer_positions_m(self.sim.config, self.publishing))
        if "real_time_factor" in names:
            self._reanchor()
