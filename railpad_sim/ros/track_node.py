"""``track_node``: the FE track stepped in real or accelerated time, driven over ROS 2.

Thin by design: parameters in, messages out; the stepping (pacing, holds, settle watch, wheel
passes, the command inbox) is :class:`railpad_sim.sweep.track_runner.TrackRunner`'s. Topics,
services, parameters and QoS are listed in the README and docs/nodes.md.
"""
from __future__ import annotations

import signal
import sys

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Vector3
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock as SteadyClock
from rclpy.clock import ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64, Float64MultiArray
from std_srvs.srv import Trigger

from railpad_sim.io.config import check_known
from railpad_sim.io.wire import arrays as wire_arrays
from railpad_sim.io.wire import command as wire_command
from railpad_sim.io.wire import transfer as wire_transfer
from railpad_sim.io.wire import wheels as wire_wheels
from railpad_sim.solve.backends import jit
from railpad_sim.sweep.simulation import TrackSimulation
from railpad_sim.sweep.track_settings import ALL_GROUPS, READY_MARK, Publishing

from ..errors import RailpadSimError
from ..sweep import track_changes
from ..sweep.track_runner import (  # noqa: F401 - PIECE_STEPS ... importable as before
    PIECE_STEPS,
    WATCH_PIECE_STEPS,
    TrackRunner,
    piece_steps,
    warm_up_pass,
)
from . import qos
from .domain import init_rclpy, signalled
from .params import declare_groups, flat_values
from .stepping import Stepping, exclusive
from .track_port import NodePort, clock_msg  # noqa: F401 - clock_msg importable as before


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
        sim = track_changes.build(flat)
        publishing = Publishing.from_flat(flat)
        self.pub_samples = self.create_publisher(Float64MultiArray, "load_point/samples",
                                                 qos.samples(publishing.qos_depth))
        self.pub_transfer = None       # advertised only with publish.decay_positions
        self._advertise_transfer(publishing)
        self.pub_disp = self.create_publisher(Float64MultiArray, "rail/displacement",
                                              qos.SNAPSHOT)
        self.pub_force = self.create_publisher(Float64MultiArray, "pads/force", qos.SNAPSHOT)
        self.pub_nodes = self.create_publisher(Float64MultiArray, "rail/node_positions",
                                               qos.LATCHED)
        self.pub_pads = self.create_publisher(Float64MultiArray, "pads/positions", qos.LATCHED)
        self.pub_clock = self.create_publisher(Clock, "/clock", qos.clock())
        self.pub_rtf = self.create_publisher(Float64, "status/real_time_factor", qos.STATUS)
        # health and state (railpad_sim.sweep.track_status): ~/status and, the ROS
        # convention, /diagnostics
        self.pub_status = self.create_publisher(DiagnosticStatus, "~/status", qos.STATUS)
        self.pub_diagnostics = self.create_publisher(DiagnosticArray, "/diagnostics", qos.STATUS)
        self.pub_wheel = self.create_publisher(Float64MultiArray, wire_wheels.SAMPLES_TOPIC,
                                               qos.samples(publishing.qos_depth))
        self._publish_positions(sim)      # latched: there while the stepper is being built
        track_changes.warm_up(sim, self.get_logger().info)
        # waiting commands are applied between two pieces of a chunk, or at once (this guard
        # condition) when the node is not stepping
        self._apply_waiting = self.create_guard_condition(self._on_apply_waiting)
        self.runner = TrackRunner(sim, flat, NodePort(self), wake=self._apply_waiting.trigger,
                                  warm_pass=warm_up_pass if jit.AVAILABLE else None)
        self.create_subscription(Vector3, wire_wheels.COMMAND_TOPIC, self._on_wheel_command,
                                 qos.COMMAND)
        # load commands go into the runner's inbox at once, also while a chunk steps (the
        # chunks run on a thread of their own: railpad_sim.ros.stepping)
        self.create_subscription(
            Vector3, "load_command", self._on_command_msg, qos.COMMAND,
            event_callbacks=SubscriptionEventCallbacks(message_lost=self._on_commands_lost))
        # private names (<ns>/track_node/pause ...): two track nodes never share a service
        for name in ("reset", "pause", "resume", "step"):
            self.create_service(Trigger, "~/" + name, getattr(self, "_srv_" + name))
        self._clock_publishers = 1      # on our /clock topic, as last counted
        # chunks on a thread of their own; services, parameters, wheel commands and status
        # take turns with them (railpad_sim.ros.stepping)
        self.stepping = Stepping(self._chunk, wake=self._apply_waiting.trigger)
        self._pending = None      # a validated parameter change, done once rclpy commits it
        self._mirroring = False   # setting load.* to the load in force (no command of its own)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)
        # this node owns simulated time (it publishes /clock): its timers run on the wall clock,
        # never on the ROS clock, which with use_sim_time would follow the node's own /clock
        # and so never start
        self._wall_clock = SteadyClock(clock_type=ClockType.STEADY_TIME)
        self.timer = self._wall_timer(self.runner.pacing.chunk_period_s, self.stepping.due)
        self.stepping.start()
        self.status_timer = self._wall_timer(1.0 / publishing.status_rate_Hz,
                                             self._publish_status)
        if self.get_parameter("use_sim_time").value:
            self.get_logger().info(
                "use_sim_time is true: this node's ROS clock follows /clock, the simulated "
                "time this node itself publishes; its stepping is paced on the wall clock")
        self.get_logger().info(
            f"{READY_MARK} {sim.model.n_dofs} dofs, dt {sim.dt_s:g} s, real_time_factor "
            f"{self.runner.pacing.real_time_factor:g}, pads "
            f"{sim.config.pad_dynamics.dynamic_model}")

    @property
    def sim(self) -> TrackSimulation:
        return self.runner.sim

    # -- set-up ------------------------------------------------------------------------------
    def _advertise_transfer(self, publishing: Publishing) -> None:
        """transfer/samples exists exactly while publish.decay_positions is true."""
        if publishing.decay_positions and self.pub_transfer is None:
            self.pub_transfer = self.create_publisher(
                Float64MultiArray, wire_transfer.TOPIC,
                qos.samples(min(publishing.qos_depth, wire_transfer.QOS_DEPTH)))
        elif not publishing.decay_positions and self.pub_transfer is not None:
            self.destroy_publisher(self.pub_transfer)
            self.pub_transfer = None

    def _wall_timer(self, period_s: float, callback):
        """A timer on the steady (wall) clock, whatever ``use_sim_time`` says."""
        return self.create_timer(period_s, callback, clock=self._wall_clock)

    def _chunk(self) -> None:
        """One chunk (on the stepping thread, with the lock), then the commands that arrived
        during its last piece."""
        self.runner.tick()
        if self.runner.inbox:
            self.runner.apply_waiting()

    def _publish_positions(self, sim: TrackSimulation) -> None:
        self.pub_nodes.publish(wire_arrays.to_msg("node_x_m", sim.model.node_x_m))
        self.pub_pads.publish(wire_arrays.to_msg("pad_x_m", sim.model.pad_x_m))

    @exclusive
    def _publish_status(self) -> None:
        self._check_clock_owner()
        self.runner.status_window()

    def _check_clock_owner(self) -> None:
        """Warn (once per change) when other nodes publish on our /clock topic too: simulated
        times of several nodes would interleave there."""
        if self.runner.publishing.clock_rate_Hz <= 0:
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
    def _on_command_msg(self, msg: Vector3) -> None:
        """On the commands' own executor thread: into the inbox (the runner wakes the node)."""
        self.runner.command_arrived(wire_command.from_msg(msg))

    def _on_commands_lost(self, info) -> None:
        self.runner.commands_lost(int(info.total_count_change))

    def _on_apply_waiting(self) -> None:
        """Commands waiting in the inbox, applied now when no chunk steps (a chunk in progress
        applies them between its pieces, or after it)."""
        self.stepping.check()
        self.stepping.try_locked(self.runner.apply_waiting)

    @exclusive
    def _on_wheel_command(self, msg: Vector3) -> None:
        self.runner.wheel_command(wire_wheels.command_from_msg(msg))

    def _answer(self, response, ok: bool, text: str, log=None):
        response.success, response.message = ok, text
        (log or self.get_logger().info)(text)
        return response

    @exclusive
    def _srv_reset(self, request, response):
        return self._answer(response, True, self.runner.reset(),
                            lambda t: self.get_logger().info(f"reset: {t}"))

    @exclusive
    def _srv_pause(self, request, response):
        return self._answer(response, True, self.runner.pause())

    @exclusive
    def _srv_resume(self, request, response):
        return self._answer(response, True, self.runner.resume())

    @exclusive
    def _srv_step(self, request, response):
        ok, text = self.runner.step()
        return self._answer(response, ok, text, None if ok else
                            lambda t: self.get_logger().warning(f"step refused: {t}"))

    # -- parameters --------------------------------------------------------------------------
    @exclusive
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
                changes["publish.qos_depth"] != self.runner.publishing.qos_depth:
            return SetParametersResult(successful=False, reason=(
                "publish.qos_depth is fixed once the sample publisher exists: set it at start-up"))
        if not changes:
            return SetParametersResult(successful=True)
        flat = flat_values(self, ALL_GROUPS, changes)
        try:
            pending = track_changes.plan_change(self.sim, flat, changes)
        except Exception as exc:     # refused, nothing lost (a numerical failure too)
            return SetParametersResult(successful=False,
                                       reason=track_changes.refusal(exc, changes))
        self._pending = (set(changes),) + pending
        return SetParametersResult(successful=True)

    @exclusive
    def _after_set_parameters(self, params) -> None:
        """The change validated by :meth:`_on_set_parameters`, now committed by rclpy."""
        pending, self._pending = self._pending, None
        if pending is None or self._mirroring:
            return
        names, kind, flat, what = pending
        runner = self.runner
        runner.read_settings(flat)
        self._advertise_transfer(runner.publishing)
        if kind == "rebuild":
            runner.rebuilt(what)
            self._publish_positions(what)
            self.get_logger().info(
                "model rebuilt from new parameters (" + ", ".join(sorted(
                    n for n in names if not n.startswith("load."))) + "); time restarts at 0")
        elif kind == "load":
            if not runner.set_load(what):
                self._mirror_load()
                return
        runner.settings_changed(names if kind != "rebuild" else names - {
            "publish.decay_positions"})
        if "chunk_period_s" in names:
            self.timer.cancel()
            self.timer = self._wall_timer(runner.pacing.chunk_period_s, self.stepping.due)
        if "publish.status_rate_Hz" in names:
            self.status_timer.cancel()
            self.status_timer = self._wall_timer(1.0 / runner.publishing.status_rate_Hz,
                                                 self._publish_status)

    def _mirror_load(self) -> None:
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
    """Spin until SIGINT / SIGTERM; a clean exit (0) even when a signal lands mid-callback.
    One executor thread (callbacks) beside the node's stepping thread (chunks)."""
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
        node.stepping.stop()
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
    return 0


if __name__ == "__main__":
    sys.exit(main())
