"""``track_node``: the FE track stepped in real or accelerated time, driven over ROS 2.

Thin by design: parameters in, :meth:`railpad_sim.Track.simulation` calls, messages
out. Topics, services, parameters and QoS are listed in the README.
"""
from __future__ import annotations

import signal
import sys
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Vector3
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock as SteadyClock
from rclpy.clock import ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64, Float64MultiArray
from std_srvs.srv import Trigger

from railpad_sim.io.config import check_known
from railpad_sim.io.wire import arrays as wire_arrays
from railpad_sim.io.wire import command as wire_command
from railpad_sim.io.wire import samples as wire_samples
from railpad_sim.io.wire import transfer as wire_transfer
from railpad_sim.io.wire import wheels as wire_wheels
from railpad_sim.solve import streaming
from railpad_sim.solve.backends import fast
from railpad_sim.solve.bathe import StepConvergenceError
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.steady import ReflectionWaits, SettlingCriteria
from railpad_sim.solve.track_config import TrackConfig
from railpad_sim.sweep.commands import CommandInbox
from railpad_sim.sweep.pass_session import PassSession, WheelParams
from railpad_sim.sweep.simulation import LoadCommand, TrackSimulation, check_command, position_rows
from railpad_sim.sweep.track_settings import (  # noqa: F401
    ALL_GROUPS,
    LOAD_PARAMS,
    MODEL_GROUPS,
    NODE_GROUPS,
    READY_MARK,
    Commands,
    InitialLoad,
    Integration,
    Pacing,
    Publishing,
    Stepping,
    transfer_positions_m,
)
from railpad_sim.sweep.track_status import StatusTracker

from ..api import Track
from ..errors import LoadRejected, RailpadSimError
from . import logs, qos
from .domain import init_rclpy, signalled
from .listener import Listener
from .params import declare_groups, flat_values

#: steps of one piece of a chunk while the settle watch runs (``publish.end_batch_when_settled``
#: or ``command.hold_when_settled_s``): a batch ends, a hold starts, a waiting load command takes
#: effect within this many steps of the deciding step or of the command's arrival (a sample batch
#: under the old load is cut short there)
WATCH_PIECE_STEPS = 100
#: steps of one piece otherwise (10 ms of simulated time at dt 25 us, /clock's default period): a
#: waiting load command takes effect within this many steps. Each piece is one stepper call, whose
#: fixed cost (~0.1 ms: its Python set-up, the kernel's argument checks) these spread thinner
PIECE_STEPS = 400


def piece_steps(watching: bool, samples_per_message: int) -> int:
    """Most steps of one stepper call inside a chunk (the node looks for waiting commands, the
    deadline and the publishing rates between two): :data:`WATCH_PIECE_STEPS` while the settle
    watch runs, else :data:`PIECE_STEPS`; never more than a sample batch."""
    return min(samples_per_message, WATCH_PIECE_STEPS if watching else PIECE_STEPS)


class TrackNode(Node):
    def __init__(self, **kwargs):
        super().__init__("track_node", **kwargs)
        # the given values first: a wrong type or range is named with its allowed range, before
        # rclpy's descriptor check refuses it with a traceback
        given = {name: p.value for name, p in getattr(self, "_parameter_overrides", {}).items()}
        for group in ALL_GROUPS:
            group.from_flat(given)
        declare_groups(self, ALL_GROUPS)
        check_known({n: v for n, v in given.items() if not self.has_parameter(n)}, None)
        flat = flat_values(self, ALL_GROUPS)
        self._watch = None        # (key, SettleWatch) of the command in force
        self._held_at: float | None = None   # monotonic s: stepping stopped, the point settled
        self._stepping = False    # inside _advance (a command taken there steps on by itself)
        self._held_in_window = False   # a hold since the last status: its rate is no measure
        self._waits: ReflectionWaits | None = None   # of the sim and criteria in force
        self._pad_report: dict = {}   # id(pads) -> (separations reported, extrapolation warned)
        self._read_node_settings(flat)
        self.sim = self._build(flat)
        self.paused = False
        self.steps_requested = 0

        self.pub_samples = self.create_publisher(Float64MultiArray, "load_point/samples",
                                                 qos.samples(self.publishing.qos_depth))
        self.pub_transfer = self.create_publisher(
            Float64MultiArray, wire_transfer.TOPIC,
            qos.samples(min(self.publishing.qos_depth, wire_transfer.QOS_DEPTH)))
        self.pub_disp = self.create_publisher(Float64MultiArray, "rail/displacement",
                                              qos.SNAPSHOT)
        self.pub_force = self.create_publisher(Float64MultiArray, "pads/force", qos.SNAPSHOT)
        self.pub_nodes = self.create_publisher(Float64MultiArray, "rail/node_positions",
                                               qos.LATCHED)
        self.pub_pads = self.create_publisher(Float64MultiArray, "pads/positions", qos.LATCHED)
        self.pub_clock = self.create_publisher(Clock, "/clock", qos.clock())
        self.pub_rtf = self.create_publisher(Float64, "status/real_time_factor", qos.STATUS)
        # health and state (railpad_sim.sweep.track_status): ~/status and, the ROS convention,
        # /diagnostics
        self.pub_status = self.create_publisher(DiagnosticStatus, "~/status", qos.STATUS)
        self.pub_diagnostics = self.create_publisher(DiagnosticArray, "/diagnostics", qos.STATUS)
        self._status = StatusTracker()
        self._failure: str | None = None    # the last step that did not converge, if any
        self._failed = False                # paused because of it (until reset or resume)
        # moving wheels (railpad_sim.sweep.pass_session): a pass runs instead of the fixed load
        self._pass: PassSession | None = None      # the pass running or the last one
        self._passes = 0                           # wheel commands accepted
        self.pub_wheel = self.create_publisher(Float64MultiArray, wire_wheels.SAMPLES_TOPIC,
                                               qos.samples(self.publishing.qos_depth))
        self.create_subscription(Vector3, wire_wheels.COMMAND_TOPIC, self._on_wheel_command,
                                 qos.COMMAND)
        # commands are received by a worker thread (ros.listener) into the inbox, which counts
        # them and tells a flood; they are applied here: between two pieces of a chunk, or at
        # once (guard condition) when the node is not stepping
        self._inbox = CommandInbox()
        self._apply_waiting = self.create_guard_condition(self._on_apply_waiting)
        self._listener = Listener(self, Vector3, "load_command", qos.COMMAND,
                                  self._on_command_msg, message_lost=self._on_commands_lost)
        try:        # a signal during the rest of the start-up must not leave the thread running
            self._start_up()
        except BaseException:
            self._listener.close()
            raise

    def _start_up(self):
        """Services, parameter callbacks, the stepper's warm-up, timers: the start-up after
        the command listener is running (commands sent meanwhile wait in the inbox)."""
        # private names (<ns>/track_node/pause ...): two track nodes never share a service
        self.create_service(Trigger, "~/reset", self._srv_reset)
        self.create_service(Trigger, "~/pause", self._srv_pause)
        self.create_service(Trigger, "~/resume", self._srv_resume)
        self.create_service(Trigger, "~/step", self._srv_step)
        self._clock_publishers = 1      # on our /clock topic, as last counted
        self._pending = None      # a validated parameter change, done once rclpy commits it
        self._mirroring = False   # setting load.* to the load in force (no command of its own)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)

        self._publish_positions()      # latched: there while the stepper is being built
        self._warm_up()
        self._reanchor()
        self._last_array = self._last_clock = 0.0
        self._status_wall, self._status_step = time.monotonic(), self.sim.step
        self._status_of = None          # id of what was stepped in the last status window
        self._steps_per_s = 2000.0      # running estimate of the stepping speed
        self._status_windows = 0        # status windows measured
        # this node owns simulated time (it publishes /clock): its timers run on the wall clock,
        # never on the ROS clock, which with use_sim_time would follow the node's own /clock
        # and so never start
        self._wall_clock = SteadyClock(clock_type=ClockType.STEADY_TIME)
        self.timer = self._wall_timer(self.pacing.chunk_period_s, self._tick)
        self.status_timer = self._wall_timer(1.0 / self.publishing.status_rate_Hz,
                                             self._publish_status)
        if self.get_parameter("use_sim_time").value:
            self.get_logger().info(
                "use_sim_time is true: this node's ROS clock follows /clock, the simulated "
                "time this node itself publishes; its stepping is paced on the wall clock")
        self.get_logger().info(
            f"{READY_MARK} {self.sim.model.n_dofs} dofs, dt {self.sim.dt_s:g} s, "
            f"real_time_factor {self.pacing.real_time_factor:g}, pads "
            f"{self.sim.config.pad_dynamics.dynamic_model}")

    def destroy_node(self):
        self._listener.close()
        super().destroy_node()

    # -- set-up ------------------------------------------------------------------------------
    def _read_node_settings(self, flat):
        self.pacing = Pacing.from_flat(flat)
        self.publishing = Publishing.from_flat(flat)
        self.settling = SettlingCriteria.from_flat(flat)
        self.stepping = Stepping.from_flat(flat)
        self.initial_load = InitialLoad.from_flat(flat)
        self.commands = Commands.from_flat(flat)
        self.wheel_params = WheelParams.from_flat(flat)
        if self._watching:
            streaming.warmup()
        if getattr(self, "sim", None) is not None:
            self.sim.restart_from_rest = self.commands.restart_from_rest

    def _build(self, flat, command: LoadCommand | None = None) -> TrackSimulation:
        """A simulation of the model in ``flat`` under ``command`` (default: the start-up load)."""
        integ = Integration.from_flat(flat)
        if command is None:
            load = InitialLoad.from_flat(flat)
            command = LoadCommand(load.static_N, load.amplitude_N, load.frequency_Hz)
        config = TrackConfig.from_flat(flat)
        sim = Track(config).simulation(
            integ.dt_s, integ.min_steps_per_period, command=command,
            restart_from_rest=Commands.from_flat(flat).restart_from_rest)
        sim.record_at(transfer_positions_m(config, Publishing.from_flat(flat)),
                      "publish.decay_positions")
        return sim

    def _warm_up(self):
        """Compile (or load from numba's disk cache) the stepper's kernels now, before "ready":
        else the first chunk would block the executor for the 3-5 s of a cold compile."""
        if not fast.AVAILABLE:
            return
        try:
            seconds = fast.warmup()
        except RuntimeError:        # unavailable after all: the plain stepper says so itself
            return
        start = time.perf_counter()
        try:        # this model's own kernel (absorbing ends, ballast: a band stepper)
            self.sim.warm_up()
        except Exception:       # noqa: BLE001 - a warm-up only: the real steps report errors
            pass
        self._warm_up_pass()
        seconds += time.perf_counter() - start
        if seconds > 1.0:
            self.get_logger().info(f"compiled stepper built in {seconds:.1f} s (cached on disk "
                                   "from now on)")

    def _warm_up_pass(self):
        """The kernels of a wheel pass on this model (``wheel.model``, the pad model), compiled
        too: else the first wheel command would block the executor for the seconds of a cold
        compile (a throwaway pass of two steps; a model it cannot take is the command's to
        report)."""
        try:
            session = PassSession(self.sim.config, self.sim.dt_s, self.wheel_params,
                                  wire_wheels.WheelCommand(1e3, 10.0, 0.0), 0)
            session.advance(2)
        except Exception:       # noqa: BLE001 - a warm-up only: the real pass reports errors
            return

    def _wall_timer(self, period_s: float, callback):
        """A timer on the steady (wall) clock, whatever ``use_sim_time`` says."""
        return self.create_timer(period_s, callback, clock=self._wall_clock)

    def _publish_positions(self):
        self.pub_nodes.publish(wire_arrays.to_msg("node_x_m", self.sim.model.node_x_m))
        self.pub_pads.publish(wire_arrays.to_msg("pad_x_m", self.sim.model.pad_x_m))

    def _reanchor(self):
        self._anchor_wall, self._anchor_step = time.monotonic(), self._stepped.step

    @property
    def _stepped(self):
        """What the node steps now: the running wheel pass, else the fixed-load track."""
        p = self._pass
        return p if p is not None and p.running else self.sim

    # -- stepping ----------------------------------------------------------------------------
    def _held(self) -> bool:
        """Whether stepping stands still after a settled point (``command.hold_when_settled_s``,
        not yet over, no command since)."""
        if self._held_at is None:
            return False
        if time.monotonic() - self._held_at < self.commands.hold_when_settled_s:
            return True
        self._end_hold()
        return False

    def _end_hold(self):
        """Stepping may go on; real-time pacing counts from now (held time is not caught up)."""
        self._held_at = None
        self._reanchor()

    @property
    def _watching(self) -> bool:
        """Whether the settle watch runs (for ending batches or holding where points settle)."""
        return self.publishing.end_batch_when_settled or self.commands.hold_when_settled_s > 0

    def _tick(self):
        budget = self.pacing.chunk_period_s
        if self._held() and not self.paused:
            self._reanchor()
            self._publish_due()
            return
        if self.paused:
            # the step service's steps, a chunk's worth at a time: the node answers between
            if self.steps_requested > 0:
                self.steps_requested -= self._advance(
                    self.steps_requested, deadline=time.perf_counter() + budget)
                if self.steps_requested == 0:
                    self._publish_due(force=True)
            n = 0
        elif self.pacing.real_time_factor > 0:
            stepped = self._stepped
            elapsed = time.monotonic() - self._anchor_wall
            target = self._anchor_step + int(
                elapsed * self.pacing.real_time_factor / stepped.dt_s)
            n = target - stepped.step
            most = max(1, int(self._steps_per_s * budget))
            if n > 50 * most:      # hopelessly behind: run flat out, never skip physics
                self._reanchor()
                n = most
            n = min(n, most)
        else:
            # as fast as possible: step for the whole chunk period. (A step count from the
            # measured speed would leave the core idle whenever the estimate runs low, as it
            # does when other processes share the cores.)
            self._advance(None, deadline=time.perf_counter() + budget)
            n = 0
        if n > 0:
            self._advance(n)
        self._publish_due()

    def _advance(self, n: int | None, deadline: float | None = None) -> int:
        """``n`` steps, or pieces of steps until ``deadline`` (perf_counter s), whichever ends
        first; samples published in batches, waiting load commands applied between pieces.
        Returns the steps taken."""
        self._stepping = True
        try:
            if self._stepped is not self.sim:
                return self._advance_pass(n, deadline)
            return self._advance_pieces(n, deadline)
        except StepConvergenceError as exc:
            # the state is that after the last completed step; nothing is stepped past it
            self.paused = True
            self.steps_requested = 0
            self._failure, self._failed = f"{exc} (at step {self.sim.step})", True
            self.get_logger().error(f"{exc}; stepping paused at step {self.sim.step} "
                                    "(reset, a new load command then resume, to go on)")
            return 0
        finally:
            self._stepping = False

    def _advance_pieces(self, n: int | None, deadline: float | None) -> int:
        chunk = self.publishing.samples_per_message
        poll = piece_steps(self._watching, chunk)
        start = time.perf_counter()
        done = 0
        batch: list = []          # the samples of the batch being filled, in pieces
        far: list = []            # and those at the transfer positions, if any
        filled = 0                # samples in it
        first = self.sim.step + 1
        while (n is None or done < n) and (deadline is None or time.perf_counter() < deadline):
            if self._inbox:
                # the samples so far were taken under the old load: they go out first
                self._publish_batch(first, batch, far)
                batch, far, filled, first = [], [], 0, self.sim.step + 1
                self._apply_commands()
            k = min(poll, poll if n is None else n - done, chunk - filled)
            batch.append(self.sim.advance(k))
            if self.sim.transfer_x_m.size:
                far.append(self.sim.transfer_m)
            done += k
            filled += k
            settled = self._settled_in(batch[-1])       # sees every run, so never short-cut
            if filled >= chunk or settled:
                self._publish_batch(first, batch, far)
                batch, far, filled, first = [], [], 0, self.sim.step + 1
            if settled and self.commands.hold_when_settled_s > 0 and not self.paused:
                self._held_at = time.monotonic()
                self._held_in_window = True      # no "cannot reach" warning for this window
                break
            self._publish_due()          # the configured rates, however long the chunk
        self._publish_batch(first, batch, far)
        spent = time.perf_counter() - start
        if spent > 0 and done:
            self._steps_per_s = max(1000.0, 0.7 * self._steps_per_s + 0.3 * (done / spent))
        return done

    def _advance_pass(self, n: int | None, deadline: float | None) -> int:
        """The wheel pass's share of :meth:`_advance`: its samples in batches of
        ``publish.samples_per_message`` (the rest at the chunk's end); at the pass's end (or a
        step that does not converge: the pass fails, the fixed load goes on) the final batch
        and the report."""
        wp = self._pass
        assert wp is not None       # called while the pass runs (see _stepped)
        chunk = self.publishing.samples_per_message
        poll = piece_steps(False, chunk)        # a pass has no settle watch
        start, done = time.perf_counter(), 0
        if deadline is None:        # paced: a chunk period at most, whatever the estimate says
            deadline = start + self.pacing.chunk_period_s
        try:
            while wp.running and (n is None or done < n) and \
                    (deadline is None or time.perf_counter() < deadline):
                done += wp.advance(min(poll, poll if n is None else n - done,
                                       chunk - wp.pending))
                if wp.pending >= chunk:
                    self._publish_wheel_batch()
                self._publish_due()
        except StepConvergenceError as exc:
            self._failure = f"{exc} (at wheel pass {wp.pass_id} step {wp.step})"
            wp.fail(self._failure)
        self._publish_wheel_batch()
        if not wp.running:
            self._end_pass()
        spent = time.perf_counter() - start
        if spent > 0 and done:
            self._steps_per_s = max(1000.0, 0.7 * self._steps_per_s + 0.3 * (done / spent))
        return done

    def _publish_wheel_batch(self):
        batch = self._pass.take_batch() if self._pass is not None else None
        if batch is not None:
            self.pub_wheel.publish(wire_wheels.samples_to_msg(batch))

    def _end_pass(self):
        """The pass is over (finished, aborted, failed): its final batch out, reported; the
        fixed-load track steps on from where it stood."""
        self._publish_wheel_batch()
        wp = self._pass
        assert wp is not None       # called once a pass has ended
        logs.log(self.get_logger(), logs.ERROR if wp.state == "failed" else logs.INFO,
                 wp.describe_end())
        self._steps_per_s = 1000.0
        self._reanchor()
        self._publish_health(0.0, measured=False)

    def _on_wheel_command(self, msg: Vector3):
        cmd = wire_wheels.command_from_msg(msg)
        try:
            session = PassSession(self.sim.config, self.sim.dt_s, self.wheel_params, cmd,
                                  self._passes + 1)
        except RailpadSimError as exc:
            self.get_logger().error(f"wheel command rejected: {exc}")
            return
        except Exception as exc:    # no command may end the node
            self.get_logger().error(f"wheel command rejected: {cmd}: the pass cannot be "
                                    f"built ({type(exc).__name__}: {exc})")
            return
        old = self._pass
        if old is not None and old.running:
            old.abort(f"replaced by wheel pass {session.pass_id}")
            self._end_pass()
        self._passes += 1
        self._pass = session
        self._held_at = None
        self._steps_per_s = 1000.0      # the pass steps at its own speed: measured afresh
        self._reanchor()
        w = session.spec.wheels
        self.get_logger().info(
            f"wheel pass {session.pass_id}: {w.n_wheels} wheel(s) x {cmd.static_load_N:g} N "
            f"at {cmd.speed_m_s:g} m/s from {w.start_m:g} m to {session.engine.end_m:g} m, "
            f"{session.n_steps} steps ({self.wheel_params.model} wheels, "
            f"{session.spec.pad_model} pads, roughness {self.wheel_params.roughness})")

    def _settled_in(self, y: np.ndarray) -> bool:
        """Whether the steps just taken (``y``, the last ``y.size`` of them) bring the harmonic
        command in force to its steady state by the ``settling.*`` checks (once per command;
        False unless ``publish.end_batch_when_settled`` or ``command.hold_when_settled_s``)."""
        if not self._watching:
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

    def _publish_batch(self, first: int, pieces: list, far: list | None = None):
        """One sample message of the steps ``first, first + 1, ...`` (all under the load in
        force now), and one of the same steps at the transfer positions (``far``, if any)."""
        if not pieces:
            return
        sim = self.sim
        y = pieces[0] if len(pieces) == 1 else np.concatenate(pieces)
        self.pub_samples.publish(wire_samples.to_msg(wire_samples.SampleBatch(
            first_step=first, dt_s=sim.dt_s, load_start_step=sim.load_start_step,
            command=sim.command, displacement_m=y)))
        if far:
            self.pub_transfer.publish(wire_transfer.to_msg(wire_transfer.TransferBatch(
                first_step=first, dt_s=sim.dt_s, load_start_step=sim.load_start_step,
                command=sim.command, x_m=sim.transfer_x_m, displacement_m=np.concatenate(far))))

    def _publish_due(self, force: bool = False):
        now = time.monotonic()
        rate = self.publishing.clock_rate_Hz
        if rate > 0 and (force or now - self._last_clock >= 1.0 / rate):
            self._last_clock = now
            self.pub_clock.publish(clock_msg(self.sim.step, self.sim.dt_s))
        rate = self.publishing.array_rate_Hz
        if force or (rate > 0 and now - self._last_array >= 1.0 / rate):
            self._last_array = now
            stepped = self._stepped
            self.pub_disp.publish(wire_arrays.to_msg("node_displacement_m",
                                                     stepped.node_displacement_m()))
            self.pub_force.publish(wire_arrays.to_msg("pad_force_N", stepped.pad_force_N()))

    def _publish_status(self):
        now = time.monotonic()
        dt_wall = now - self._status_wall
        stepped = self._stepped
        # a window in which a pass started or ended measures neither of the two
        switched = self._status_of not in (None, id(stepped))
        self._status_of = id(stepped)
        # a reset or rebuild in the window restarted time at step 0: count from there (a lower
        # bound, the rebuild's wall time included) and do not judge the window
        restarted = not switched and stepped.step < self._status_step
        steps = stepped.step - (0 if restarted else self._status_step)
        achieved = steps * stepped.dt_s / dt_wall if dt_wall and not switched else 0.0
        self._status_wall, self._status_step = now, stepped.step
        held, self._held_in_window = self._held_in_window or switched, self._held_at is not None
        self._report_pads()
        self._check_clock_owner()
        flood = self._inbox.flood_report(now)
        if flood:
            self.get_logger().warning(flood)
        wanted = self.pacing.real_time_factor
        first = self._status_windows == 0 or restarted
        self._status_windows += 1
        self._publish_health(achieved, measured=not (held or first))
        if self.paused:
            return
        self.pub_rtf.publish(Float64(data=achieved))
        # the first window holds the start (discovery, the first chunks): no measure
        if wanted > 0 and achieved < 0.95 * wanted and not held and not first:
            self.get_logger().warning(
                f"cannot reach real_time_factor {wanted:g}: achieved {achieved:.3g}; "
                "running as fast as possible, no physics skipped",
                throttle_duration_sec=10.0)

    def _publish_health(self, achieved: float, measured: bool):
        """``~/status`` and ``/diagnostics``: one DiagnosticStatus built by
        railpad_sim.sweep.track_status."""
        st = self._status.update(
            self.sim, paused=self.paused, holding=self._held_at is not None,
            real_time_factor=achieved, wanted_real_time_factor=self.pacing.real_time_factor,
            rtf_measured=measured, failure=self._failure, failed=self._failed,
            commands=self._inbox.counts(time.monotonic()), wheel_pass=self._pass)
        msg = DiagnosticStatus(level=bytes([st.level]), name=self.get_fully_qualified_name(),
                               message=st.message, hardware_id="railpad_sim",
                               values=[KeyValue(key=k, value=v) for k, v in st.values])
        self.pub_status.publish(msg)
        array = DiagnosticArray(status=[msg])
        array.header.stamp = self.get_clock().now().to_msg()
        self.pub_diagnostics.publish(array)

    def _report_pads(self):
        """Nonlinear pads: new separations (INFO) and, once per model, the law's extrapolation
        beyond its fitted preloads (WARNING)."""
        pads = self.sim.pads
        if pads is None:
            return
        seen = self._pad_report.get(id(pads), (0, False))
        count, warned = seen
        if pads.separations > count:
            self.get_logger().info(
                f"pads: {pads.separations} separation(s) since the model was built, "
                f"{pads.separated} pad(s) separated now")
        extra = pads.extrapolation()
        if extra and not warned:
            self.get_logger().warning(f"pad law used beyond its fitted range: {extra}")
            warned = True
        self._pad_report = {id(pads): (pads.separations, warned)}

    def _check_clock_owner(self):
        """Warn (once per change) when other nodes publish on our /clock topic too: simulated
        times of several nodes would interleave there."""
        if self.publishing.clock_rate_Hz <= 0:
            return
        n = self.count_publishers(self.pub_clock.topic_name)
        if n > 1 and n != self._clock_publishers:
            self.get_logger().warning(
                f"{n} publishers on {self.pub_clock.topic_name}: the simulated times of several "
                "nodes interleave there; give each track node its own (-r /clock:=<ns>/clock, "
                "as railpad-sim sweep and the launch files do) or set publish.clock_rate_Hz 0 "
                "on the nodes that do not own the simulated time")
        self._clock_publishers = n

    # -- commands ----------------------------------------------------------------------------
    def _on_command_msg(self, msg: Vector3):
        """The listener's callback (its worker thread): into the inbox, and this node woken."""
        self._inbox.put(wire_command.from_msg(msg), time.monotonic())
        self._apply_waiting.trigger()

    def _on_commands_lost(self, info):
        """The middleware lost commands (a flood overran the subscription's queue)."""
        self._inbox.lost(int(info.total_count_change), time.monotonic())

    def _on_apply_waiting(self) -> None:
        """Guard-condition callback: :meth:`_apply_commands` (its result is not needed)."""
        self._apply_commands()

    def _apply_commands(self) -> bool:
        """Apply the waiting commands (the last one accepted wins: those before it would be in
        force for zero steps); True if any were waiting. A flood is logged here (at most every
        few seconds)."""
        waiting = self._inbox.take()
        flood = self._inbox.flood_report(time.monotonic())
        if flood:
            self.get_logger().warning(flood)
        if not waiting:
            return False
        for k in range(len(waiting) - 1, -1, -1):
            if self._on_command(waiting[k]):
                self._inbox.superseded(k)
                break
        return True

    def _on_command(self, cmd: LoadCommand) -> bool:
        """Apply one load command; False if it is rejected (the previous load stays)."""
        try:
            refactored = self.sim.apply(cmd)
        except LoadRejected as exc:
            self.get_logger().error(f"load command rejected, previous load stays: {exc}")
            return False
        except Exception as exc:    # no command may end the node (apply changes nothing then)
            self.get_logger().error(f"load command rejected, previous load stays: {cmd}: the "
                                    f"solve failed ({type(exc).__name__}: {exc})")
            return False
        self._log_load(cmd, refactored, "load_command")
        if self._failed and self.commands.restart_from_rest:
            # a fresh experiment from rest: nothing of the failed step carries over
            self._failed = self.paused = False
            self.get_logger().info("stepping resumed after the failed step: the new command "
                                   "starts from rest (command.restart_from_rest)")
        self._mirror_load()
        self._release_hold()
        return True

    def _log_load(self, cmd: LoadCommand, refactored: bool, source: str):
        """A new load in force: at INFO when it re-linearises (a new P0: a few per sweep), at
        DEBUG otherwise (a sweep sends hundreds of commands)."""
        logs.log(self.get_logger(), logs.INFO if refactored else logs.DEBUG,
                 f"load P0 {cmd.static_load_N:g} N, P1 {cmd.amplitude_N:g} N, f0 "
                 f"{cmd.frequency_Hz:g} Hz from step {self.sim.step} ({source})"
                 + (" (re-linearised)" if refactored else ""))

    def _release_hold(self):
        """A new load in force ends a hold; at real_time_factor 0 stepping starts at once, not
        at the next tick up to a chunk period away."""
        if self._held_at is None:
            return
        self._end_hold()
        if self.pacing.real_time_factor == 0 and not self.paused and not self._stepping:
            self._tick()

    def _srv_reset(self, request, response):
        if self._pass is not None and self._pass.running:
            self._pass.abort("reset")
            self._end_pass()
        self.sim.reset()
        self._failed = False
        self._watch = None        # the same command from step 0 again: a new watch
        self._held_at = None
        self._reanchor()
        self._publish_due(force=True)
        response.success, response.message = True, "reset to static equilibrium, t = 0"
        self.get_logger().info(f"reset: {response.message}")
        return response

    def _srv_pause(self, request, response):
        self.paused = True
        self._publish_due(force=True)
        response.success, response.message = True, f"paused at step {self.sim.step}"
        self.get_logger().info(response.message)
        return response

    def _srv_resume(self, request, response):
        self.paused = False
        self._failed = False
        self.steps_requested = 0
        self._reanchor()
        response.success, response.message = True, f"resumed at step {self.sim.step}"
        self.get_logger().info(response.message)
        return response

    def _srv_step(self, request, response):
        if not self.paused:
            response.success, response.message = False, "step is only allowed while paused"
            self.get_logger().warning(f"step refused: {response.message}")
            return response
        n = self.stepping.count
        self.steps_requested += n     # taken by the timer a chunk at a time (see _tick)
        response.success, response.message = True, (
            f"stepping {n} from step {self.sim.step} ({self.steps_requested} to go)")
        self.get_logger().info(response.message)
        return response

    # -- parameters --------------------------------------------------------------------------
    def _on_set_parameters(self, params) -> SetParametersResult:
        """Validation only (rclpy has not committed the values yet): what the change would do
        is worked out, and kept for :meth:`_after_set_parameters`, which does it. A value set to
        what it already is changes nothing (``ros2 param load`` of an unchanged dump: no
        rebuild, time runs on)."""
        self._pending = None
        if self._mirroring:       # the load.* parameters following a topic command
            return SetParametersResult(successful=True)
        changes = {p.name: p.value for p in params
                   if not self.has_parameter(p.name) or
                   self.get_parameter(p.name).value != p.value}
        if "publish.qos_depth" in changes and \
                changes["publish.qos_depth"] != self.publishing.qos_depth:
            return SetParametersResult(successful=False, reason=(
                "publish.qos_depth is fixed once the sample publisher exists: set it at start-up"))
        if not changes:
            return SetParametersResult(successful=True)
        flat = flat_values(self, ALL_GROUPS, changes)
        try:
            for group in NODE_GROUPS:           # every value valid, before anything is done
                group.from_flat(flat)
            config, integ = TrackConfig.from_flat(flat), Integration.from_flat(flat)
            il = InitialLoad.from_flat(flat)
            load_changed = any(n.startswith("load.") for n in changes)
            command = LoadCommand(il.static_N, il.amplitude_N, il.frequency_Hz)
            sim = self.sim
            pending: tuple[str, dict, TrackSimulation | LoadCommand | None]
            if (config, integ.dt_s, integ.min_steps_per_period) != \
                    (sim.config, sim.dt_s, sim.min_steps_per_period):
                # the rebuilt model, under the load in force (or the new load.* values)
                pending = ("rebuild", flat, self._build(
                    flat, command if load_changed else sim.command))
            elif load_changed:
                self._check_load(command)
                pending = ("load", flat, command)
            else:
                pending = ("settings", flat, None)
            if pending[0] != "rebuild" and "publish.decay_positions" in changes:
                positions = transfer_positions_m(config, Publishing.from_flat(flat))
                position_rows(sim.model, positions, "publish.decay_positions")
        except RailpadSimError as exc:
            reason = str(exc)
            for field, name in LOAD_PARAMS.items():      # a command's field -> its parameter
                if isinstance(exc, LoadRejected) and reason.startswith(field + " = "):
                    reason = name + reason[len(field):]
            return SetParametersResult(successful=False, reason=reason)
        except Exception as exc:     # a numerical failure of the rebuild: refused, nothing lost
            given = ", ".join(f"{n} = {v!r}" for n, v in changes.items())
            return SetParametersResult(successful=False, reason=(
                f"{given} is not allowed: the model cannot be built with it "
                f"({type(exc).__name__}: {exc})"))
        self._pending = (set(changes),) + pending
        return SetParametersResult(successful=True)

    def _check_load(self, cmd: LoadCommand) -> None:
        """Raise LoadRejected, as :meth:`TrackSimulation.apply` would, for a load the
        simulation in force cannot take; changes nothing."""
        sim = self.sim
        reason = check_command(cmd, sim.dt_s, sim.min_steps_per_period)
        if reason:
            raise LoadRejected(reason)
        if cmd.static_load_N != sim.command.static_load_N:
            try:
                solve_static(sim.model, cmd.static_load_N, sim.config.newton)
            except RailpadSimError as exc:
                raise LoadRejected(f"static_load_N = {cmd.static_load_N!r} is not allowed: "
                                   f"{exc}") from None

    def _after_set_parameters(self, params) -> None:
        """The change validated by :meth:`_on_set_parameters`, now committed by rclpy."""
        pending, self._pending = self._pending, None
        if pending is None or self._mirroring:
            return
        names, kind, flat, what = pending
        self._read_node_settings(flat)
        if kind == "rebuild":
            if self._pass is not None and self._pass.running:    # it ran on the old model
                self._pass.abort("the model was rebuilt from new parameters")
                self._end_pass()
            self.sim = what
            self._watch = self._held_at = None
            self._publish_positions()
            self._reanchor()
            self.get_logger().info(
                "model rebuilt from new parameters (" + ", ".join(sorted(
                    n for n in names if not n.startswith("load."))) + "); time restarts at 0")
        elif kind == "load":
            try:
                refactored = self.sim.apply(what)
            except LoadRejected as exc:        # (validated just before: not expected)
                self.get_logger().error(f"load.* rejected, previous load stays: {exc}")
                self._mirror_load()
                return
            self._log_load(what, refactored, "load.* parameters")
            self._release_hold()
        elif "publish.decay_positions" in names:      # validated with the change
            self.sim.record_at(transfer_positions_m(self.sim.config, self.publishing))
        if "real_time_factor" in names:
            self._reanchor()
        if "chunk_period_s" in names:
            self.timer.cancel()
            self.timer = self._wall_timer(self.pacing.chunk_period_s, self._tick)
        if "publish.status_rate_Hz" in names:
            self.status_timer.cancel()
            self.status_timer = self._wall_timer(1.0 / self.publishing.status_rate_Hz,
                                                 self._publish_status)

    def _mirror_load(self):
        """``load.*`` parameters := the load in force (after a topic command), so that
        ``ros2 param get`` tells the truth and one ``load.*`` set changes that part only."""
        c = self.sim.command
        values = {"load.static_N": float(c.static_load_N),
                  "load.amplitude_N": float(c.amplitude_N),
                  "load.frequency_Hz": float(c.frequency_Hz)}
        if all(self.get_parameter(n).value == v for n, v in values.items()):
            return
        self._mirroring = True
        try:
            self.set_parameters([Parameter(n, Parameter.Type.DOUBLE, v)
                                 for n, v in values.items()])
        finally:
            self._mirroring = False
        self.initial_load = InitialLoad.from_flat(values)


def clock_msg(step: int, dt_s: float) -> Clock:
    """/clock at simulated time ``step * dt_s``, split exactly into sec and nanosec."""
    ns = round(step * dt_s * 1e9)
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = divmod(int(ns), 1_000_000_000)
    return msg


def main(args=None) -> int:
    init = init_rclpy("track_node", args, own_signals=True)
    if init is None:
        return 1
    with init:
        try:
            node = TrackNode()
        except RailpadSimError as exc:
            print(f"track_node: error: {exc}", file=sys.stderr)
            return 1
        except (KeyboardInterrupt, ExternalShutdownException):   # a signal while starting up
            return 0
        except Exception:
            if rclpy.ok() and not signalled():
                raise
            return 0        # a signal while starting up, landed mid-call
        return spin_until_shutdown(node)


def spin_until_shutdown(node) -> int:
    """Spin until SIGINT / SIGTERM; a clean exit (0) even when a signal lands mid-callback."""
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if rclpy.ok() and not signalled():  # a real error, not a call cut short by a signal
            raise
    finally:
        for sig in (signal.SIGINT, signal.SIGTERM):     # a second signal: no cut-short close
            signal.signal(sig, signal.SIG_IGN)
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
    return 0


if __name__ == "__main__":
    sys.exit(main())
