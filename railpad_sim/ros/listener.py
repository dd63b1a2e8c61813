"""A subscription served by a worker thread: its own node and executor, so that its messages
are taken while the owner's executor is busy in a long callback (track_node stepping a chunk).

The listener node is ``<owner>_listener`` in the owner's namespace, without parameter services
or rosout, subscribed to the topic as the owner resolves it (its remappings included). Its
callback runs on the worker thread: it must only hand the message over (thread-safe) and wake
the owner (a guard condition's ``trigger``).
"""
from __future__ import annotations

import threading

import rclpy
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor


class Listener:
    def __init__(self, owner, msg_type, topic: str, profile, callback, message_lost=None):
        self.node = rclpy.create_node(
            owner.get_name() + "_listener", namespace=owner.get_namespace(),
            context=owner.context, use_global_arguments=False,
            start_parameter_services=False, enable_rosout=False)
        events = SubscriptionEventCallbacks(message_lost=message_lost) if message_lost else None
        self.subscription = self.node.create_subscription(
            msg_type, owner.resolve_topic_name(topic), callback, profile, event_callbacks=events)
        self.executor = SingleThreadedExecutor(context=owner.context)
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._spin, name=f"{topic} listener", daemon=True)
        self.thread.start()

    def _spin(self):
        while not self._stop.is_set() and self.node.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.1)
            except (ExternalShutdownException, KeyboardInterrupt):
                return
            except Exception:
                if self.node.context.ok() and not self._stop.is_set():
                    raise
                return

    def close(self):
        self._stop.set()
        self.thread.join(timeout=2.0)
        try:
            self.executor.shutdown(timeout_sec=0.5)
            self.node.destroy_node()
        except Exception:          # the context is already down
            pass
