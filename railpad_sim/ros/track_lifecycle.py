"""``track_lifecycle_node``: track_node as a managed (lifecycle) node, so that a system launcher
brings the simulator up in order (docs/nodes.md, "The lifecycle node").

The same parameters, model, stepping and topics as the plain ``track_node``
(:class:`~railpad_sim.ros.track_node.TrackNode`, whose phases these transitions call):

- *unconfigured*: parameters declared (and checked, as the plain node's at its start), no model;
- **configure**: the model built from the parameters, its stepper compiled (or loaded from
  numba's cache), publishers, subscriptions, services and timers made; a model that cannot
  be built fails the transition (back to unconfigured, the reason logged);
- *inactive*: nothing steps and the stepping outputs (samples, arrays, ``/clock``, the
  visualisation) are lifecycle publishers, disabled; the latched positions, ``~/status`` and
  ``/diagnostics`` (message ``inactive``) go on; load commands wait, the services refuse;
- **activate**: stepping from where the model stands (the waiting commands take effect);
- **deactivate**: hold: once the answer is sent no step is taken; time, step and state kept;
- **cleanup**: the model and everything configure made are dropped (back to unconfigured);
- **shutdown** (from any of them): cleanup, then the process ends with exit code 0.
"""
from __future__ import annotations

import sys

from lifecycle_msgs.msg import State
from rclpy.guard_condition import GuardCondition
from rclpy.lifecycle import (
    LifecycleNodeMixin,
    LifecyclePublisher,
    LifecycleState,
    TransitionCallbackReturn,
)
from rclpy.publisher import Publisher
from rclpy.service import Service
from rclpy.subscription import Subscription
from rclpy.task import Future
from rclpy.timer import Timer

from ..errors import RailpadSimError
from .entry import run_until_shutdown
from .track_node import TrackNode


def _entities(node) -> list:
    """Everything the node has made that a cleanup may drop (public rclpy accessors)."""
    return [*node.publishers, *node.subscriptions, *node.services, *node.timers, *node.guards]


class TrackLifecycleNode(LifecycleNodeMixin, TrackNode):
    def __init__(self, **kwargs):
        TrackNode.__init__(self, managed=True, **kwargs)
        LifecycleNodeMixin.__init__(self)
        self.finished: Future[bool] = Future()   # done at shutdown: the process ends (0)
        self._before: set = set()   # ids of the entities there before configure

    def _output(self, msg_type, topic: str, profile):
        """A lifecycle publisher: enabled while active (one made then, by a parameter change
        such as publish.visualization, at once)."""
        publisher = self.create_lifecycle_publisher(msg_type, topic, profile)
        if self.active:
            publisher.on_activate(LifecycleState("active", State.PRIMARY_STATE_ACTIVE))
        return publisher

    def _drop_output(self, publisher) -> None:
        self.destroy_lifecycle_publisher(publisher)

    def _drop_configured(self) -> None:
        """Destroy what :meth:`configure` (and the model since) made; the model goes."""
        def drop():
            self.active = False
            if self.runner is not None:
                self.runner.abort_pass("cleanup")
            self.runner = None  # type: ignore[assignment]
            for entity in _entities(self):
                if id(entity) in self._before:
                    continue
                if isinstance(entity, LifecyclePublisher):
                    self.destroy_lifecycle_publisher(entity)
                elif isinstance(entity, Publisher):
                    self.destroy_publisher(entity)
                elif isinstance(entity, Subscription):
                    self.destroy_subscription(entity)
                elif isinstance(entity, Service):
                    self.destroy_service(entity)
                elif isinstance(entity, Timer):
                    self.destroy_timer(entity)
                elif isinstance(entity, GuardCondition):
                    self.destroy_guard_condition(entity)
        self.stepping.run_exclusive(drop)

    # -- transitions (rclpy.lifecycle calls them on the executor's thread) -----------------
    def on_configure(self, state) -> TransitionCallbackReturn:
        self._before = {id(e) for e in _entities(self)}
        try:
            self.configure()
        except Exception as exc:      # noqa: BLE001 - the transition fails, the node lives on
            why = str(exc) if isinstance(exc, RailpadSimError) else f"{type(exc).__name__}: {exc}"
            self.get_logger().error(f"configure failed, still unconfigured: {why}")
            self._drop_configured()
            return TransitionCallbackReturn.FAILURE
        self.get_logger().info(f"configured: {self.sim.model.n_dofs} dofs, inactive (not "
                               "stepping) until activated")
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state) -> TransitionCallbackReturn:
        result = super().on_activate(state)         # the lifecycle publishers enabled
        self.activate()
        return result

    def on_deactivate(self, state) -> TransitionCallbackReturn:
        self.deactivate()        # the last /clock, arrays and status at the held step
        return super().on_deactivate(state)

    def on_cleanup(self, state) -> TransitionCallbackReturn:
        self._drop_configured()
        self.get_logger().info("cleaned up: the model dropped, unconfigured")
        return super().on_cleanup(state)

    def on_shutdown(self, state) -> TransitionCallbackReturn:
        if self.runner is not None:
            if self.active:
                self.deactivate()
            self._drop_configured()
        self.get_logger().info("shut down")
        self.finished.set_result(True)
        return super().on_shutdown(state)

    def on_error(self, state) -> TransitionCallbackReturn:
        self._drop_configured()
        return super().on_error(state)


def main(args=None) -> int:
    return run_until_shutdown("track_lifecycle_node", TrackLifecycleNode, args)


if __name__ == "__main__":
    sys.exit(main())
