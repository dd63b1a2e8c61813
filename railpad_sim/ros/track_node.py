"""``track_node``: the FE track stepped in real or accelerated time, driven over ROS 2.

Thin by design: parameters in, messages out; the stepping (pacing, holds, settle watch, wheel
passes, the command inbox) is :class:`railpad_sim.sweep.track_runner.TrackRunner`'s. Topics,
services, parameters and QoS are listed in the README and docs/nodes.md.
"""
from __future__ import annotations

import sys

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Vector3
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock as SteadyClock
from rclpy.clock import ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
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
from . import markers, qos
from .entry import run_until_shutdown
from .params import declare_groups, flat_values
from .stepping import Stepping, exclusive
from .track_port import NodePort, clock_msg  # noqa: F401 - clock_msg importable as before


class TrackNode(Node):
    """The plain node: configured and active from its start. ``managed``: parameters only, the
    rest left to :meth:`configure` and :meth:`activate` (the lifecycle node,
    :mod:`railpad_sim.ros.track_lifecycle`)."""

    def __init__(self, managed: bool = False, **kwargs):
        super().__init__("track_node", **kwargs)
        # the given values first: a wrong type or range is named with its allowed range, before
        # rclpy's descriptor check refuses it with a traceback
        given = {name: p.value for name, p in getattr(self, "_parameter_overrides", {}).items()}
        for group in ALL_GROUPS:
            group.from_flat(given)
        declare_groups(self, ALL_GROUPS)
        check_known({n: v for n, v in given.items() if not self.has_parameter(n)}, None)
        self.runner: TrackRunner = None  # type: ignore[assignment]  # until configured
        self.active = False       # stepping (a lifecycle node's inactive state holds it)
        self._pending: tuple | None = None   # a validated change, done once rclpy commits it
        self._mirroring = False   # setting load.* to the load in force (no command of its own)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)
        # this node owns simulated time (it publishes /clock): its timers run on the wall clock,
        # never on the ROS clock, which with use_sim_time would follow the node's own /clock
        # and so never start
        self._wall_clock = SteadyClock(clock_type=ClockType.STEADY_TIME)
        # waiting commands are applied between two pieces of a chunk, or at once (this guard
        # condition) when the node is not stepping
        self._apply_waiting = self.create_guard_condition(self._on_apply_waiting)
        # chunks on a thread of their own; services, parameters, wheel commands and status
        # take turns with them (railpad_sim.ros.stepping)
        self.stepping = Stepping(self._chunk, wake=self._apply_waiting.trigger)
        self.stepping.start()
        if self.get_parameter("use_sim_time").value:
            self.get_logger().info(
                "use_sim_time is true: this node's ROS clock follows /clock, the simulated "
                "time this node itself publishes; its stepping is paced on the wall clock")
        if not managed:
            self.configure()
            self.activate()

    def configure(self) -> None:
        """Build the model from the parameters and compile its stepper (or load it from numba's
        cache); the publishers, subscriptions, services and timers. Not stepping yet."""
        flat = flat_values(self, ALL_GROUPS)
        sim = track_changes.build(flat)
        publishing = Publishing.from_flat(flat)
        out = self._output       # what the stepping produces (lifecycle publishers, managed)
        self.pub_samples = out(Float64MultiArray, "load_point/samples",
                               qos.samples(publishing.qos_depth))
        self.pub_transfer = None       # advertised only with publish.decay_positions
        self.pub_view: markers.ViewPublishers | None = None     # with publish.visualization
        self._advertise(publishing)
        self.pub_disp = out(Float64MultiArray, "rail/displacement", qos.SNAPSHOT)
        self.pub_force = out(Float64MultiArray, "pads/force", qos.SNAPSHOT)
        self.pub_clock = out(Clock, "/clock", qos.clock())
        self.pub_rtf = out(Float64, "status/real_time_factor", qos.STATUS)
        self.pub_wheel = out(Float64MultiArray, wire_wheels.SAMPLES_TOPIC,
                             qos.samples(publishing.qos_depth))
        # the model's description and health, also while a lifecycle node is inactive
        self.pub_nodes = self.create_publisher(Float64MultiArray, "rail/node_positions",
                                               qos.LATCHED)
        self.pub_pads = self.create_publisher(Float64MultiArray, "pads/positions", qos.LATCHED)
        # (railpad_sim.sweep.track_status): ~/status and, the ROS convention, /diagnostics
        self.pub_status = self.create_publisher(DiagnosticStatus, "~/status", qos.STATUS)
        self.pub_diagnostics = self.create_publisher(DiagnosticArray, "/diagnostics", qos.STATUS)
        self._publish_positions(sim)      # latched: there while the stepper is being built
        track_changes.warm_up(sim, self.get_logger().info)
        self.port = NodePort(self)
        self.runner = TrackRunner(sim, flat, self.port, wake=self._apply_waiting.trigger,
                                  warm_pass=warm_up_pass if jit.AVAILABLE else None)
        self.runner.inactive = True     # until activated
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
        self.timer = self._wall_timer(self.runner.pacing.chunk_period_s, self.stepping.due)
        self.timer.cancel()             # until activated
        self.status_timer = self._wall_timer(1.0 / publishing.status_rate_Hz,
                                             self._publish_status)

    def activate(self) -> None:
        """Step (from where the model stands); the commands that waited take effect."""
        def go():
            self.active = True
            self.runner.activated()
            self.timer.reset()
        self.stepping.run_exclusive(go)
        self._apply_waiting.trigger()
        sim = self.sim
        self.get_logger().info(
            f"{READY_MARK} {sim.model.n_dofs} dofs, dt {sim.dt_s:g} s, real_time_factor "
            f"{self.runner.pacing.real_time_factor:g}, pads "
            f"{sim.config.pad_dynamics.dynamic_model}")

    def deactivate(self) -> None:
        """Hold: no chunk steps once this returns; the state, time and step are kept."""
        def hold():
            self.active = False
            self.timer.cancel()
            self.runner.hold()
        self.stepping.run_exclusive(hold)
        self.get_logger().info(f"inactive: holding at step {self.sim.step}")

    def _output(self, msg_type, topic: str, profile):
        """A publisher of what the stepping produces (a lifecycle node's: managed ones)."""
        return self.create_publisher(msg_type, topic, profile)

    def _drop_output(self, publisher) -> None:
        self.destroy_publisher(publisher)

    @property
    def sim(self) -> TrackSimulation:
        assert self.runner is not None, "not configured"
        return self.runner.sim

    # -- set-up ------------------------------------------------------------------------------
    def _advertise(self, publishing: Publishing) -> None:
        """transfer/samples exists exactly while publish.decay_positions is true, the
        visualisation's topics while publish.visualization is."""
        if publishing.visualization and self.pub_view is None:
            self.pub_view = markers.publishers(self._output)
        elif not publishing.visualization and self.pub_view is not None:
            for pub in self.pub_view:
                self._drop_output(pub)
            self.pub_view = None
        if publishing.decay_positions and self.pub_transfer is None:
            self.pub_transfer = self._output(
                Float64MultiArray, wire_transfer.TOPIC,
                qos.samples(min(publishing.qos_depth, wire_transfer.QOS_DEPTH)))
        elif not publishing.decay_positions and self.pub_transfer is not None:
            self._drop_output(self.pub_transfer)
            self.pub_transfer = None

    def _wall_timer(self, period_s: float, callback):
        """A timer on the steady (wall) clock, whatever ``use_sim_time`` says."""
        return self.create_timer(period_s, callback, clock=self._wall_clock)

    def _chunk(self) -> None:
        """One chunk (on the stepping thread, with the lock), then the commands that arrived
        during its last piece."""
        if not self.active:
            return
        self.runner.tick()
        if self.runner.inbox:
            self.runner.apply_waiting()

    def _publish_positions(self, sim: TrackSimulation) -> None:
        self.pub_nodes.publish(wire_arrays.to_msg("node_x_m", sim.model.node_x_m))
        self.pub_pads.publish(wire_arrays.to_msg("pad_x_m", sim.model.pad_x_m))

    @exclusive
    def _publish_status(self) -> None:
        if not self.active:
            self.runner.publish_health()
            return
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
        if self.active:         # inactive: they wait in the inbox, taken at activation
            self.stepping.try_locked(self.runner.apply_waiting)

    @exclusive
    def _on_wheel_command(self, msg: Vector3) -> None:
        if not self.active:
            self.get_logger().warning("wheel command ignored: the node is inactive")
            return
        self.runner.wheel_command(wire_wheels.command_from_msg(msg))

    def _answer(self, response, act, log=None, refused=None):
        """``act() -> (ok, text)``, answered and logged; refused while inactive."""
        ok, text = act() if self.active else (False, "inactive: activate the node first")
        response.success, response.message = ok, text
        logger = self.get_logger()
        ((log or logger.info) if ok else (refused or logger.warning))(text)
        return response

    @exclusive
    def _srv_reset(self, request, response):
        return self._answer(response, lambda: (True, self.runner.reset()),
                            lambda t: self.get_logger().info(f"reset: {t}"))

    @exclusive
    def _srv_pause(self, request, response):
        return self._answer(response, lambda: (True, self.runner.pause()))

    @exclusive
    def _srv_resume(self, request, response):
        return self._answer(response, lambda: (True, self.runner.resume()))

    @exclusive
    def _srv_step(self, request, response):
        return self._answer(response, self.runner.step, refused=lambda t: self.get_logger()
                            .warning(f"step refused: {t}"))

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
        if self.runner is None:   # not configured: values checked now, used by configure
            try:
                for group in ALL_GROUPS:
                    group.from_flat(flat_values(self, ALL_GROUPS, changes))
            except RailpadSimError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
            return SetParametersResult(successful=True)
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
        if pending is None or self._mirroring or self.runner is None:
            return
        names, kind, flat, what = pending
        runner = self.runner
        runner.read_settings(flat)
        self._advertise(runner.publishing)
        if kind == "rebuild":
            runner.rebuilt(what)
            self._publish_positions(what)
            self.get_logger().info(
                "model rebuilt from new parameters (" + ", ".join(sorted(
                    n for n in names if not n.startswith("load."))) + "); time restarts at 0")
        elif kind == "load":
            if not runner.set_load(what):
                self.port.mirror_load()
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


def main(args=None) -> int:
    return run_until_shutdown("track_node", TrackNode, args)


if __name__ == "__main__":
    sys.exit(main())
