"""``sweep_node``: the paper's receptance experiment (or a speed sweep of moving wheels) over
live ``track_node`` processes.

The ROS side of :mod:`railpad_sim.sweep`: parameters in, the track_nodes discovered (their
``get_parameters`` describe the recorded track), their load-point and wheel-pass batches
decoded and handed to the scheduler, its commands (``load_command`` or ``wheel_command``) and
results (``/sweep/results`` or ``/sweep/pass_results``) published, every topic of the
experiment recorded into one MCAP file, ``/diagnostics`` about once a second.

Exit code: 0 all points done (unsettled ones are listed as warnings), 1 points failed (listed),
2 bad parameters, 130 interrupted (SIGINT / SIGTERM; the MCAP is closed with what it holds).
"""
from __future__ import annotations

import dataclasses
import os
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Vector3
from rcl_interfaces.msg import ParameterEvent, SetParametersResult
from rcl_interfaces.srv import GetParameters
from rclpy.clock import Clock as SteadyClock
from rclpy.clock import ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import parameter_value_to_python
from rclpy.qos import qos_profile_parameter_events
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray

from railpad_sim.io.config import default_config_path
from railpad_sim.io.recording import McapRecorder
from railpad_sim.io.wire import results as wire_results
from railpad_sim.io.wire import transfer as wire_transfer
from railpad_sim.io.wire import wheels as wire_wheels
from railpad_sim.sweep.track_settings import ALL_GROUPS

from ..sweep.report import RecordingState, closing, recording_metadata, write_outputs
from ..sweep.scheduler import INFO, WARN, Sweep
from ..sweep.status import sweep_status
from ..sweep.stream_sources import StreamSources, node_name, owner_name, publisher_id
from . import logs, qos
from .diagnostics import diagnostic_array
from .entry import run_to_the_end
from .params import answers_of
from .sweep_io import (
    ARRAY,
    COMMANDS,
    PARAMETER_EVENTS,
    STATUS_TOPIC,
    TRACK_TOPICS,
    decode_batch,
    decode_transfer_batch,
    decode_wheel_batch,
    deserialize,
    read_parameters,
    result_prefixes,
    step_failure,
)


class SweepNode(Node):
    def __init__(self, **kwargs):
        super().__init__("sweep_node", **kwargs)
        self.cfg = cfg = read_parameters(self)
        self.sweep = Sweep(cfg, self)
        # the sweep's kind of point: its command topic and its result layout
        self.command_name = COMMANDS[type(self.sweep.points[0].command())][0]
        self.layout = self.sweep.points[0].results
        self.add_on_set_parameters_callback(lambda params: SetParametersResult(
            successful=False, reason="sweep_node reads its parameters once, at start-up"))
        self.rec: McapRecorder | None = None     # made by _open_recording
        self.recording = False
        self.published: dict = {}            # topic -> messages published by this node
        self.pubs: dict = {}                 # command topic -> its publisher
        self.recorded: set = set()           # topics recorded through a subscription
        self.publishers_of: dict = {}        # samples topic -> DDS ids of its publishers
        self.exit_code: int | None = None
        self.malformed: dict = {}            # topic -> messages that did not decode
        self.sources = StreamSources(self._graph_publishers, lambda t: self.log(WARN, t))
        self._last_flush = time.monotonic()
        self.results_topic = self.resolve_topic_name(self.layout.topic)
        self.transfer_topic = self.resolve_topic_name(wire_results.TRANSFER.topic)
        self.log(INFO, self.sweep.describe())

    complete = property(lambda self: self.sweep.complete)

    # -- the scheduler's port, and logging that survives the context's shutdown -------------
    def send(self, track, command):
        name, encode = COMMANDS[type(command)]
        topic, raw = track.topic(name), encode(command)
        self.pubs[topic].publish(raw)
        if topic not in self.recorded:     # else its subscription records it
            self._write(topic, raw)
        self.published[topic] += 1

    def result(self, track, point, result):
        raw = point.results.to_cdr(result)
        self.pub_results.publish(raw)
        self._write(self.results_topic, raw)
        self.published[self.results_topic] += 1

    def transfer(self, track, point, rows):
        layout = wire_results.TRANSFER
        self._recorder.add_topic(self.transfer_topic, ARRAY[0], qos.STATUS)   # once: a no-op after
        for row in rows:
            raw = layout.to_cdr(row)
            self.pub_transfer.publish(raw)
            self._write(self.transfer_topic, raw)
        self.published[self.transfer_topic] = self.published.get(self.transfer_topic, 0) \
            + len(rows)

    def subscribed(self, track) -> bool:
        return self.pubs[track.topic(self.command_name)].get_subscription_count() > 0

    def log(self, severity: int, text: str):
        logs.log_or_print(self, severity, text)

    # -- start-up: discover the track_nodes, read their parameters, open the recording --------
    def start(self, executor) -> None:
        self.sweep.warm_up()       # while the track_nodes come up; timeouts count from its end
        tracks, timeout = self.sweep.tracks, self.sweep.timeout
        names = [g.qualified(f.name) for g in ALL_GROUPS for f in dataclasses.fields(g)
                 if "description" in f.metadata]
        clients: dict = {t.ns: self.create_client(GetParameters,
                                                  t.topic("track_node/get_parameters"))
                         for t in tracks}
        deadline = time.monotonic() + timeout
        self.log(INFO, f"waiting up to {timeout:g} s for the track_node(s) "
                       f"{[t.name for t in tracks]}")
        while time.monotonic() < deadline:
            ready = [c.service_is_ready() for c in clients.values()]
            if all(ready):
                break
            if any(ready):     # the others get a few more seconds, not the whole timeout
                deadline = min(deadline, time.monotonic() + 3.0)
            executor.spin_once(timeout_sec=0.05)
        futures = {ns: c.call_async(GetParameters.Request(names=names))
                   for ns, c in clients.items() if c.service_is_ready()}
        answer_deadline = max(deadline, time.monotonic() + min(timeout, 5.0))
        while time.monotonic() < answer_deadline and not all(f.done() for f in futures.values()):
            executor.spin_once(timeout_sec=0.05)
        self.sweep.describe_tracks(answers_of(futures, names),
                                   self.cfg.track_config or default_config_path())
        for client in clients.values():
            self.destroy_client(client)
        self._open_recording()

    def _open_recording(self):
        os.makedirs(os.path.dirname(os.path.abspath(self.cfg.mcap_path)), exist_ok=True)
        self.rec = rec = McapRecorder(self.cfg.mcap_path, recording_metadata(
            self.sweep, list(self.layout.fields)))
        tracks = self.sweep.tracks
        wheels = self.command_name == wire_wheels.COMMAND_TOPIC     # a speed sweep
        vector3 = "geometry_msgs/msg/Vector3"
        for track in tracks:
            depth = int(track.node_params.get("publish.qos_depth", 1000))
            topic = track.topic(self.command_name)
            self.pubs[topic] = self.create_publisher(Vector3, topic, qos.COMMAND)
            self.published[topic] = 0
            if not wheels:
                rec.add_topic(topic, vector3, qos.COMMAND)
            self._record_topic(track.topic("load_point/samples"), *ARRAY, qos.samples(depth),
                               then=lambda raw, t=track: self._on_samples(t, raw),
                               subscribe_qos=qos.samples(max(depth, 1000)), owner=track)
            # transfer samples (a track_node with publish.decay_positions), when there are any
            tdepth = min(depth, wire_transfer.QOS_DEPTH)
            self._record_topic(track.topic(wire_transfer.TOPIC), *ARRAY, qos.samples(tdepth),
                               when_present=True,
                               then=lambda raw, t=track: self._on_transfer_samples(t, raw),
                               subscribe_qos=qos.samples(wire_transfer.QOS_DEPTH), owner=track)
            for name, profile, msg_type, cls in TRACK_TOPICS:
                self._record_topic(track.topic(name), msg_type, cls, profile)
            # moving wheels (railpad_sim.io.wire.wheels): recorded once a pass runs (a speed
            # sweep's own commands too, through this subscription)
            self._record_topic(track.topic(wire_wheels.COMMAND_TOPIC), vector3, Vector3,
                               qos.COMMAND, when_present=not wheels)
            self._record_topic(track.topic(wire_wheels.SAMPLES_TOPIC), *ARRAY,
                               qos.samples(depth), when_present=not wheels,
                               then=lambda raw, t=track: self._on_wheel_samples(t, raw),
                               owner=track)
            self.create_subscription(      # a failed step: its point fails at once
                DiagnosticStatus, track.topic(STATUS_TOPIC), lambda raw, t=track:
                self._on_status(t, raw), qos.STATUS, raw=True)
        # of several track nodes, each one in a namespace publishes its own <ns>/clock and one
        # in the root namespace /clock: only those are recorded (no empty /clock channel)
        clocks = ["/clock" if len(tracks) == 1 or not t.ns else t.topic("clock") for t in tracks]
        for topic in dict.fromkeys(clocks):
            self._record_topic(topic, "rosgraph_msgs/msg/Clock", Clock, qos.clock())
        # a model change on a track_node mid-sweep is recorded and fails the points it touches
        rec.add_topic(PARAMETER_EVENTS, "rcl_interfaces/msg/ParameterEvent",
                      qos_profile_parameter_events)
        self.create_subscription(ParameterEvent, PARAMETER_EVENTS, self._on_parameter_event,
                                 qos_profile_parameter_events, raw=True)
        rec.add_topic(self.results_topic, "std_msgs/msg/Float64MultiArray", qos.STATUS)
        self.pub_results = self.create_publisher(Float64MultiArray, self.layout.topic,
                                                 qos.STATUS)
        self.published[self.results_topic] = 0
        self.pub_transfer = self.create_publisher(Float64MultiArray,
                                                  wire_results.TRANSFER.topic, qos.STATUS)
        self.pub_diagnostics = self.create_publisher(DiagnosticArray, "/diagnostics", qos.STATUS)
        self.recording = True
        # wall time: with use_sim_time the ROS clock follows a track node's /clock, which
        # stands still while it holds a settled point
        steady = SteadyClock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.1, self._tick, clock=steady)
        self.create_timer(1.0, self._publish_diagnostics, clock=steady)

    @property
    def _recorder(self) -> McapRecorder:
        """The recorder, for what :meth:`_open_recording` sets up (after it made the recorder)."""
        assert self.rec is not None
        return self.rec

    def _record_topic(self, topic, msg_type, cls, profile, when_present: bool = False,
                      then=None, subscribe_qos=None, owner=None):
        """Record ``topic`` (``then``: the handler of its messages, which records them itself);
        ``when_present``: its channel is added with its first message (no empty channel in a
        recording without it); ``owner``: a track whose track_node alone may publish on it
        (railpad_sim.sweep.stream_sources: others' messages are neither used nor recorded)."""
        if not when_present:
            self._recorder.add_topic(topic, msg_type, profile)
        self.recorded.add(topic)
        handle = then or (lambda r: self._write(topic, r))
        owner_fqn = None if owner is None else owner_name(owner.ns)

        def write(raw, info):
            if owner_fqn is not None and not self.sources.accept(
                    topic, owner_fqn, publisher_id(info)):
                return
            if when_present and self.recording:
                self._recorder.add_topic(topic, msg_type, profile)     # again: a no-op
            handle(raw)
        self.create_subscription(cls, topic, write, subscribe_qos or profile, raw=True)

    def _graph_publishers(self, topic: str):
        """``(node's fully qualified name, publisher id)`` of ``topic``'s publishers."""
        try:
            infos = self.get_publishers_info_by_topic(topic)
        except Exception:      # graph query refused (shutting down): nothing known
            return []
        return [(node_name(i.node_namespace, i.node_name), bytes(i.endpoint_gid))
                for i in infos]

    def _write(self, topic: str, raw: bytes):
        if self.recording:
            self._recorder.write_raw(topic, raw, time.time_ns())

    # -- events --------------------------------------------------------------------------------
    def _malformed(self, topic: str, exc: Exception) -> None:
        """A message that does not decode: counted, logged (the 1st, 10th, 100th ... of a
        topic), never recorded."""
        n = self.malformed[topic] = self.malformed.get(topic, 0) + 1
        if str(n).rstrip("0") == "1":
            self.log(WARN, f"{topic}: malformed message {n} ignored, not recorded: {exc}")

    def _on_status(self, track, raw: bytes):
        try:
            failure = step_failure(raw)
        except ValueError as exc:
            return self._malformed(track.topic(STATUS_TOPIC), exc)
        self.sweep.on_step_failure(track, failure)

    def _on_parameter_event(self, raw: bytes):
        try:
            event = deserialize(raw, ParameterEvent)
        except ValueError as exc:
            return self._malformed(PARAMETER_EVENTS, exc)
        self._write(PARAMETER_EVENTS, raw)
        for track in self.sweep.tracks:
            if event.node != f"{track.ns}/track_node":
                continue
            changes = track.model_changes(
                {p.name: parameter_value_to_python(p.value) for p in
                 list(event.changed_parameters) + list(event.new_parameters)},
                [p.name for p in event.deleted_parameters],
                result_prefixes(self.command_name == wire_wheels.COMMAND_TOPIC))
            if changes:
                self.sweep.on_model_change(track, changes)

    def _on_wheel_samples(self, track, raw: bytes):
        topic = track.topic(wire_wheels.SAMPLES_TOPIC)
        try:
            batch = decode_wheel_batch(raw)
        except ValueError as exc:
            return self._malformed(topic, exc)
        self._write(topic, raw)
        try:
            self.sweep.on_wheel_batch(track, batch)
        except ValueError as exc:
            self.log(WARN, f"{topic}: {exc}")

    def _on_transfer_samples(self, track, raw: bytes):
        topic = track.topic(wire_transfer.TOPIC)
        try:
            batch = decode_transfer_batch(raw)
        except ValueError as exc:
            return self._malformed(topic, exc)
        self._write(topic, raw)
        try:
            self.sweep.on_transfer_batch(track, batch)
        except ValueError as exc:
            self.log(WARN, f"{topic}: {exc}")

    def _on_samples(self, track, raw: bytes):
        topic = track.topic("load_point/samples")
        try:
            batch = decode_batch(raw)
        except ValueError as exc:
            return self._malformed(topic, exc)
        self._write(topic, raw)
        if track.last_step is None:
            self.publishers_of[topic] = self._publisher_ids(topic)
        self.sweep.on_batch(track, batch, lambda: self._new_publisher(topic))

    def _publisher_ids(self, topic: str) -> frozenset:
        try:
            return frozenset(bytes(i.endpoint_gid) for i in
                             self.get_publishers_info_by_topic(topic))
        except Exception:      # graph query refused (shutting down): treat as unchanged
            return frozenset()

    def _new_publisher(self, topic: str) -> bool:
        old, ids = self.publishers_of.get(topic, frozenset()), self._publisher_ids(topic)
        self.publishers_of[topic] = ids
        return bool(ids - old)

    def _tick(self):
        self.sweep.tick()
        now = time.monotonic()
        if now - self._last_flush > 2.0 and self.recording:
            self._last_flush = now
            self._recorder.flush(timeout=0.0)

    def _publish_diagnostics(self):
        rec = self._recorder
        st = sweep_status(self.sweep, time.monotonic(), rec.dropped, rec.error)
        self.pub_diagnostics.publish(diagnostic_array(
            st, self.get_fully_qualified_name(), self.get_clock().now().to_msg()))

    # -- the end --------------------------------------------------------------------------------
    def finish(self, interrupted: bool = False) -> int:
        """Close the recording, report, write plot/CSV; idempotent; returns the exit code."""
        if self.exit_code is not None:
            return self.exit_code
        self.sweep.complete = True
        self.recording = False
        state = None if self.rec is None else RecordingState.closed(self.rec, self.published)
        lines, self.exit_code = closing(self.sweep, time.monotonic(), interrupted, state)
        if self.rec is not None and self.context.ok():     # the final /diagnostics, delivered
            self._publish_diagnostics()
            self.pub_diagnostics.wait_for_all_acked(Duration(seconds=1.0))
        lines += [(WARN, text) for text in self.sources.report()]
        for severity, text in lines + write_outputs(self.sweep):
            self.log(severity, text)
        return self.exit_code


def main(args=None) -> int:
    return run_to_the_end("sweep_node", SweepNode, args)


if __name__ == "__main__":
    sys.exit(main())
