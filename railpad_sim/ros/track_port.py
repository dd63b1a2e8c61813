"""track_node's side of :class:`railpad_sim.sweep.track_runner.Port`: the runner's plain data
(sample batches, statuses, log lines) as the node's messages and log."""
from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.logging import LoggingSeverity
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

from railpad_sim.io.wire import arrays as wire_arrays
from railpad_sim.io.wire import samples as wire_samples
from railpad_sim.io.wire import transfer as wire_transfer
from railpad_sim.io.wire import wheels as wire_wheels

from . import logs, markers


class NodePort:
    """The runner's :class:`~railpad_sim.sweep.track_runner.Port`: messages of the node."""

    def __init__(self, node):
        self.node = node

    def samples(self, batch) -> None:
        self.node.pub_samples.publish(wire_samples.to_msg(batch))

    def transfer(self, batch) -> None:
        if self.node.pub_transfer is not None:
            self.node.pub_transfer.publish(wire_transfer.to_msg(batch))

    def wheel_samples(self, batch) -> None:
        self.node.pub_wheel.publish(wire_wheels.samples_to_msg(batch))

    def clock(self, step: int, dt_s: float) -> None:
        self.node.pub_clock.publish(clock_msg(step, dt_s))

    def arrays(self, node_displacement_m, pad_force_N) -> None:
        self.node.pub_disp.publish(wire_arrays.to_msg("node_displacement_m", node_displacement_m))
        self.node.pub_force.publish(wire_arrays.to_msg("pad_force_N", pad_force_N))

    def view(self, view) -> None:
        node, p = self.node, self.node.runner.publishing
        if node.pub_view is not None:
            markers.publish(node.pub_view, view, p.frame_id, p.marker_displacement_scale,
                            p.marker_force_max_N)

    def health(self, st) -> None:
        """``~/status`` and ``/diagnostics``: one DiagnosticStatus."""
        node = self.node
        msg = DiagnosticStatus(level=bytes([st.level]), name=node.get_fully_qualified_name(),
                               message=st.message, hardware_id="railpad_sim",
                               values=[KeyValue(key=k, value=v) for k, v in st.values])
        node.pub_status.publish(msg)
        array = DiagnosticArray(status=[msg])
        array.header.stamp = node.get_clock().now().to_msg()
        node.pub_diagnostics.publish(array)

    def real_time_factor(self, achieved: float) -> None:
        self.node.pub_rtf.publish(Float64(data=achieved))

    def log(self, severity: int, text: str) -> None:
        logs.log(self.node.get_logger(), LoggingSeverity(severity), text)

    def load_in_force(self, command) -> None:
        self.mirror_load()

    def mirror_load(self) -> None:
        """``load.*`` parameters := the load in force (after a topic command), so that
        ``ros2 param get`` tells the truth and one ``load.*`` set changes that part only."""
        node = self.node
        c = node.sim.command
        values = {"load.static_N": float(c.static_load_N),
                  "load.amplitude_N": float(c.amplitude_N),
                  "load.frequency_Hz": float(c.frequency_Hz)}
        if all(node.get_parameter(n).value == v for n, v in values.items()):
            return
        node._mirroring = True
        try:
            node.set_parameters([Parameter(n, Parameter.Type.DOUBLE, v)
                                 for n, v in values.items()])
        finally:
            node._mirroring = False


def clock_msg(step: int, dt_s: float) -> Clock:
    """/clock at simulated time ``step * dt_s``, split exactly into sec and nanosec."""
    ns = round(step * dt_s * 1e9)
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = divmod(int(ns), 1_000_000_000)
    return msg
