"""``replay_node``: re-publish a recorded run (MCAP) so that other nodes consume it as if live.

Every recorded topic (``/clock`` included) is published with its recorded message type and QoS
(:attr:`railpad_sim.io.recording_reader.TopicInfo.replay_qos`); the raw CDR bytes go out
unchanged. A message recorded at log time ``t`` is published at wall time
``W0 + (t - t_first) / rate``, with
``W0`` fixed at the start of each pass, so the pacing does not drift however long the run.

Parameters:

- ``bag`` (string, required): the ``.mcap`` file or a rosbag2 directory holding one;
- ``rate`` (double > 0, default 1.0): playback speed, 2.0 = twice as fast;
- ``start_offset_s`` (double >= 0, default 0): skip the first seconds of log time;
- ``end_offset_s`` (double, default 0): stop at this log time from the start; <= 0 = the end;
- ``loop`` (bool, default false): start over after the last message;
- ``topics`` (string array, default all): replay only these topics;
- ``wait_for_subscribers`` (int >= 0, default 1): before starting, wait until every replayed
  topic has at least this many matched subscriptions (or, once some have, until 1 s passes
  without a new one), at most ``wait_timeout_s``: a subscriber started before the replay is
  matched (DDS discovery: 0.1 s to a few s) before the first message goes out, rather than
  missing it; 0 = start at once;
- ``wait_timeout_s`` (double >= 0, default 10): the longest wait (s) for them, then the replay
  starts anyway (logged); 0 = no limit;
- ``delay_s`` (double >= 0, default 0.5): wall time to wait after that, before the first
  message: DDS matches the two ends separately, and a volatile subscription drops what was
  published before its own end matched (measured here: the first /clock of 101 lost without);

Exits 0 by itself after the last message (reliable messages acknowledged, waiting at most 1 s) when
not looping, and 0 on SIGINT / SIGTERM; a missing or unreadable bag or a bad parameter is one
line on stderr and exit code 1.
"""
from __future__ import annotations

import importlib
import itertools
import re
import sys
import threading
import time
from typing import Any

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

from railpad_sim.io.recording_reader import RecordingStream, iter_log_time_order
from railpad_sim.io.ros2_types import INFINITE_DURATION
from railpad_sim.io.wire import samples as wire_samples
from railpad_sim.model.params import check_number
from railpad_sim.sweep import playback

from ..errors import ConfigError, RailpadSimError
from .domain import init_rclpy, signalled

EXIT_ERROR = 1
#: longest wait for the acknowledgement of the last reliable messages before exiting; DDS
#: acknowledges on its heartbeat (Fast DDS: every 3 s), data is normally delivered long before
ACK_TIMEOUT_S = 1.0

_HISTORY = {"keep_last": HistoryPolicy.KEEP_LAST, "keep_all": HistoryPolicy.KEEP_ALL,
            "system_default": HistoryPolicy.SYSTEM_DEFAULT}
_RELIABILITY = {"reliable": ReliabilityPolicy.RELIABLE,
                "best_effort": ReliabilityPolicy.BEST_EFFORT,
                "system_default": ReliabilityPolicy.SYSTEM_DEFAULT,
                "best_available": ReliabilityPolicy.BEST_AVAILABLE}
_DURABILITY = {"volatile": DurabilityPolicy.VOLATILE,
               "transient_local": DurabilityPolicy.TRANSIENT_LOCAL,
               "system_default": DurabilityPolicy.SYSTEM_DEFAULT,
               "best_available": DurabilityPolicy.BEST_AVAILABLE}
_LIVELINESS = {"automatic": LivelinessPolicy.AUTOMATIC,
               "manual_by_topic": LivelinessPolicy.MANUAL_BY_TOPIC,
               "manual_by_node": LivelinessPolicy.MANUAL_BY_TOPIC,  # deprecated in ROS 2
               "system_default": LivelinessPolicy.SYSTEM_DEFAULT,
               "best_available": LivelinessPolicy.BEST_AVAILABLE}


class ReplayError(RailpadSimError):
    """A bad parameter or an unusable bag: reported on one line, exit code 1."""


def qos_profile(qos: dict) -> QoSProfile:
    """rclpy QoSProfile from a canonical recorded QoS dict (see railpad_sim.io.recording)."""
    history = _HISTORY.get(qos.get("history", ""), HistoryPolicy.KEEP_LAST)
    depth = int(qos.get("depth") or 0)
    kwargs: dict[str, Any] = {
        "history": history,
        "depth": depth if depth > 0 else 10,
        "reliability": _RELIABILITY.get(qos.get("reliability", ""), ReliabilityPolicy.RELIABLE),
        "durability": _DURABILITY.get(qos.get("durability", ""), DurabilityPolicy.VOLATILE),
        "liveliness": _LIVELINESS.get(qos.get("liveliness", ""), LivelinessPolicy.AUTOMATIC),
        "avoid_ros_namespace_conventions": bool(qos.get("avoid_ros_namespace_conventions")),
    }
    for key in ("deadline", "lifespan", "liveliness_lease_duration"):
        d = qos.get(key) or {}
        sec, nsec = int(d.get("sec", 0)), int(d.get("nsec", 0))
        if (sec, nsec) != (0, 0) and {"sec": sec, "nsec": nsec} != INFINITE_DURATION:
            kwargs[key] = Duration(seconds=sec, nanoseconds=nsec)
    return QoSProfile(**kwargs)


#: a package or message name: the only text of a recorded schema name that is imported
_IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,99}")


#: the message packages whose types railpad_sim records: the only ones a replay imports (a
#: schema name from the file is text, never an import of whatever package it names)
MESSAGE_PACKAGES = ("builtin_interfaces", "diagnostic_msgs", "geometry_msgs", "rcl_interfaces",
                    "rosgraph_msgs", "std_msgs")


def message_class(msg_type: str):
    """The Python class of ``pkg/msg/Type`` (rosidl_runtime_py if present, else importlib):
    only the ``pkg.msg`` modules of :data:`MESSAGE_PACKAGES` are imported, whatever a
    recording's schema names say."""
    name = _IDENTIFIER.pattern
    if not re.fullmatch(f"{name}/(msg/)?{name}", msg_type):
        raise ReplayError(f"message type {msg_type[:80]!r} is not of the form pkg/msg/Type")
    if msg_type.split("/")[0] not in MESSAGE_PACKAGES:
        raise ReplayError(f"message type {msg_type!r} is not replayed: its package is none of "
                          f"those railpad_sim records ({', '.join(MESSAGE_PACKAGES)})")
    try:
        from rosidl_runtime_py.utilities import get_message
    except ImportError:
        get_message = None
    if get_message is not None:
        try:
            return get_message(msg_type)
        except (AttributeError, ModuleNotFoundError, ValueError):
            raise ReplayError(f"message type {msg_type!r} is not installed") from None
    parts = msg_type.split("/")
    if len(parts) == 2:
        parts.insert(1, "msg")
    try:
        cls = getattr(importlib.import_module(f"{parts[0]}.msg"), parts[2])
    except (ImportError, AttributeError):
        raise ReplayError(f"message type {msg_type!r} is not installed") from None
    if not hasattr(cls, "get_fields_and_field_types"):
        raise ReplayError(f"message type {msg_type!r} is not a ROS 2 message class")
    return cls


# ----------------------------------------------------------------------------- parameters

_PARAMS = (
    ("bag", "", "recording to replay: an .mcap file or a rosbag2 directory holding one"),
    ("rate", 1.0, "playback speed relative to the recorded log time (> 0; 2.0 = twice as fast)"),
    ("start_offset_s", 0.0, "log time (s) from the start of the recording to begin at (>= 0)"),
    ("end_offset_s", 0.0, "log time (s) from the start of the recording to stop at; <= 0: the end"),
    ("loop", False, "start over after the last message"),
    ("topics", None, "topics to replay (string array); unset or empty: all"),
    ("delay_s", 0.5, "wall time (s) to wait after the subscribers matched, before the first "
     "message (>= 0)"),
    ("wait_for_subscribers", 1, "before the first message, wait until every replayed topic has "
     "this many matched subscriptions (>= 0; 0: start at once), at most wait_timeout_s"),
    ("wait_timeout_s", 10.0, "longest wall time (s) to wait for the subscribers, then start "
     "anyway (>= 0; 0: no limit)"),
)


#: wall time (s) without a new matched subscription after which a replay that has some starts
#: (DDS matches one subscriber's topics within milliseconds of each other)
MATCH_SETTLE_S = 1.0
#: the longest log time offset (s) and wall delay (s) a replay may be given
MAX_OFFSET_S = 1e9
MAX_DELAY_S = 86400.0


def _number(name: str, value, low: float, low_open: bool = False,
            high: float = MAX_OFFSET_S) -> float:
    try:
        return check_number(name, value, low=low, high=high, low_open=low_open)
    except ConfigError as exc:
        raise ReplayError(f"parameter {exc}") from None


class ReplayNode(Node):
    def __init__(self, **kwargs):
        super().__init__("replay_node", **kwargs)
        for name, default, text in _PARAMS:
            self.declare_parameter(name, default,
                                   ParameterDescriptor(description=text, dynamic_typing=True))
        p = {name: self.get_parameter(name).value for name, _, _ in _PARAMS}
        self.settings = self._check(p)
        self.count, self.publishers_ = self._load(self.settings)
        self.finished = threading.Event()
        self.stop = threading.Event()
        self.published = 0
        self.error: BaseException | None = None

    # -- set-up ---------------------------------------------------------------------------
    @staticmethod
    def _check(p: dict) -> dict:
        bag = p["bag"]
        if not isinstance(bag, str) or not bag.strip():
            raise ReplayError(f"parameter bag = {bag!r} is not allowed: the path of a recording "
                              "(required: -p bag:=RUN.mcap)")
        rate = _number("rate", p["rate"], 0.0, low_open=True, high=1e6)
        start = _number("start_offset_s", p["start_offset_s"], 0.0)
        end = _number("end_offset_s", p["end_offset_s"], -MAX_OFFSET_S)
        if 0 < end <= start:
            raise ReplayError(f"parameter end_offset_s = {end!r} is not allowed: greater than "
                              f"start_offset_s = {start:g}, or <= 0 for the end")
        loop = p["loop"]
        if not isinstance(loop, bool):
            raise ReplayError(f"parameter loop = {loop!r} is not allowed: true or false")
        topics = p["topics"]
        if topics is None or topics == "":
            topics = []
        elif isinstance(topics, str):
            topics = [t for t in topics.replace(",", " ").split() if t]
        if not isinstance(topics, (list, tuple)) or not all(isinstance(t, str) for t in topics):
            raise ReplayError(f"parameter topics = {topics!r} is not allowed: a list of topic "
                              "names, e.g. \"['/clock', '/load_point/samples']\"")
        topics = ["/" + t.lstrip("/") for t in topics if t.strip()]
        delay = _number("delay_s", p["delay_s"], 0.0, high=MAX_DELAY_S)
        wait = p["wait_for_subscribers"]
        if isinstance(wait, bool) or not isinstance(wait, int) or wait < 0:
            raise ReplayError(f"parameter wait_for_subscribers = {wait!r} is not allowed: an "
                              "integer >= 0")
        timeout = _number("wait_timeout_s", p["wait_timeout_s"], 0.0, high=MAX_DELAY_S)
        return {"bag": bag, "rate": rate, "start_offset_s": start, "end_offset_s": end,
                "loop": loop, "topics": topics, "delay_s": delay, "wait_for_subscribers": wait,
                "wait_timeout_s": timeout}

    def _load(self, s: dict):
        """Read the bag through once as a stream (its topics, times and sample gaps; nothing
        kept): the memory of a replay does not grow with the file's length."""
        stream = RecordingStream(s["bag"], decode=False)
        times: dict = {}              # topic -> [count, first, last] log time (ns)
        gaps = wire_samples.GapCheck()
        for m in stream:
            t = times.get(m.topic)
            if t is None:
                times[m.topic] = [1, m.log_time_ns, m.log_time_ns]
            else:
                t[0] += 1
                t[1], t[2] = min(t[1], m.log_time_ns), max(t[2], m.log_time_ns)
            if m.topic.endswith("/" + wire_samples.TOPIC):
                try:
                    gaps.add(m.topic, wire_samples.from_cdr(m.data))
                except ValueError:
                    pass
        for w in stream.warnings:
            self.get_logger().warning(w)
        if gaps.gaps:
            self.get_logger().warning(
                f"{stream.path} misses {gaps.lost} load-point sample(s) in {gaps.gaps} gap(s) "
                "of the step numbers: they are not replayed")
        if not times:
            raise ReplayError(f"{stream.path} holds no messages to replay")
        wanted = set(s["topics"]) if s["topics"] else set(stream.topics)
        missing = sorted(wanted - set(stream.topics))
        if missing:
            raise ReplayError(f"parameter topics: {', '.join(missing)} not in {stream.path} "
                              f"(it has {', '.join(sorted(stream.topics))})")
        publishers = {}
        for topic in sorted(wanted):
            info = stream.topics[topic]
            try:
                cls = message_class(info.msg_type)
            except ReplayError as exc:
                self.get_logger().warning(f"{topic} not replayed: {exc}")
                continue
            publishers[topic] = self.create_publisher(cls, topic, qos_profile(info.replay_qos))
        if not publishers:
            raise ReplayError(f"none of the topics of {stream.path} can be replayed (message "
                              "types not installed)")
        t0 = min(t[1] for t in times.values())
        lo = t0 + round(s["start_offset_s"] * 1e9)
        hi = t0 + round(s["end_offset_s"] * 1e9) if s["end_offset_s"] > 0 else None
        self.bag, self.lo, self.hi = stream.path, lo, hi
        # in log-time order through the chunk index; a file cut short or damaged has none
        # that can be trusted: its messages go out in the order they were written
        self.indexed = stream.has_summary and not stream.truncated and not stream.damaged_chunks
        if not self.indexed:
            self.get_logger().warning(f"{stream.path} is incomplete: its messages are replayed "
                                      "in the order they were written")
        if lo == t0 and hi is None:
            sel = [times[t] for t in publishers if t in times]
            count = sum(t[0] for t in sel)
            first = min((t[1] for t in sel), default=None)
            last = max((t[2] for t in sel), default=None)
        else:                   # a second pass for the messages between the offsets
            count, first, last = 0, None, None
            for _, _, t in self._selected(publishers):
                count += 1
                first = t if first is None else min(first, t)
                last = t if last is None else max(last, t)
        if not count or first is None or last is None:
            raise ReplayError(f"no message of {stream.path} lies between start_offset_s "
                              f"{s['start_offset_s']:g} and end_offset_s {s['end_offset_s']:g}")
        self.first_ns = first
        span = (last - first) / 1e9
        self.span_s = span / s["rate"]
        self.get_logger().info(
            f"replaying {stream.path}: {count} messages on {len(publishers)} topics, "
            f"{span:.3f} s of log time at rate {s['rate']:g} ({span / s['rate']:.3f} s)"
            + (", looping" if s["loop"] else ""))
        return count, publishers

    def _selected(self, publishers=None):
        """``(publisher, data, log time ns)`` of the messages to replay, read from the bag as a
        stream, in log-time order where it has an index."""
        publishers = publishers if publishers is not None else self.publishers_
        messages = iter_log_time_order(self.bag) if self.indexed else \
            RecordingStream(self.bag, decode=False)
        for m in messages:
            pub = publishers.get(m.topic)
            if pub is not None and m.log_time_ns >= self.lo and \
                    (self.hi is None or m.log_time_ns <= self.hi):
                yield pub, m.data, m.log_time_ns

    def _primed(self):
        """:meth:`_selected` with its first message already read (a burst of late messages
        at the start would overflow a best-effort subscriber's queue)."""
        messages = self._selected()
        first = next(messages, None)
        if first is None:
            return iter(())
        return itertools.chain([first], messages)

    # -- playback (own thread) -------------------------------------------------------------
    def _wait(self, seconds: float) -> bool:
        """Sleep; True if asked to stop meanwhile."""
        return self.stop.wait(seconds) if seconds > 0 else self.stop.is_set()

    def _wait_for_subscribers(self, need: int, timeout_s: float) -> bool:
        """Wait until every publisher has ``need`` matched subscriptions, or, once some have,
        until :data:`MATCH_SETTLE_S` passes without a new match (a subscriber of only some of
        the topics), at most ``timeout_s`` (0: no limit); True if asked to stop meanwhile."""
        now = time.monotonic()
        end, seen, last = now + timeout_s, 0, now
        while True:
            counts = {t: p.get_subscription_count() for t, p in self.publishers_.items()}
            short = sorted(t for t, c in counts.items() if c < need)
            if not short:
                return False
            now = time.monotonic()
            if sum(counts.values()) > seen:
                seen, last = sum(counts.values()), now
            if (seen and now - last >= MATCH_SETTLE_S) or (timeout_s > 0 and now >= end):
                self.get_logger().info(
                    f"starting after {now - (end - timeout_s):.1f} s with fewer than {need} "
                    f"subscriber(s) on {', '.join(short)}")
                return False
            if self._wait(0.02):
                return True

    def play(self) -> None:
        try:
            self._play()
        except Exception as exc:  # a publish cut short by shutdown is not an error
            if not self.stop.is_set() and rclpy.ok():
                self.error = exc
        finally:
            self.finished.set()

    def _play(self) -> None:
        s = self.settings
        if self._wait_for_subscribers(s["wait_for_subscribers"], s["wait_timeout_s"]):
            return
        if self._wait(s["delay_s"]):
            return
        first = self._primed()      # the first chunk read before the clock starts
        passes = iter([first])

        def messages():
            return next(passes, None) or self._primed()

        def publish(pub, data):
            pub.publish(data)
            self.published += 1
        if playback.play(messages, publish, self.first_ns, s["rate"], self.span_s, s["loop"],
                         time.monotonic, self._wait) is None:
            return
        end = time.monotonic() + ACK_TIMEOUT_S
        for pub in self.publishers_.values():
            if self.stop.is_set():
                return
            pub.wait_for_all_acked(Duration(seconds=max(0.0, end - time.monotonic())))
        self.get_logger().info(f"replay finished: {self.published} messages published")


def main(args=None) -> int:
    init = init_rclpy("replay_node", args)
    if init is None:
        return EXIT_ERROR
    with init:
        try:
            node = ReplayNode()
        except RailpadSimError as exc:
            print(f"replay_node: error: {exc}", file=sys.stderr)
            return EXIT_ERROR
        except (KeyboardInterrupt, ExternalShutdownException):
            return 0
        return run(node)


def run(node: ReplayNode) -> int:
    """Play in a thread, spin the node here until done or SIGINT / SIGTERM; exit code."""
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    player = threading.Thread(target=node.play, name="replay", daemon=True)
    player.start()
    try:
        while not node.finished.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if rclpy.ok() and not signalled():  # a real error, not a call cut short by a signal
            raise
    finally:
        node.stop.set()
        player.join(timeout=10.0)
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
    if node.error is not None:
        print(f"replay_node: error: playback failed: {node.error}", file=sys.stderr)
        return EXIT_ERROR
    return 0


if __name__ == "__main__":
    sys.exit(main())
