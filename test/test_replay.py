"""replay_node as a separate process, re-publishing a recording to a subscriber in this process."""
import os
import signal
import threading
import time

import numpy as np
import pytest

from railpad_sim.io.recording import McapRecorder
from railpad_sim.io.recording_reader import read_recording
from ros_helpers import start_node, stop_node

RELIABLE = {"reliability": "reliable", "depth": 10}
SPAN_S = 1.0
T0 = 5_000_000_000          # log time of the first message (ns)
F64MA = "std_msgs/msg/Float64MultiArray"


def _batch(first, values):
    n = len(values)
    return {"layout": {"dim": [{"label": "meta", "size": 6, "stride": 6 + n},
                               {"label": "displacement_m", "size": n, "stride": n}]},
            "data": [first, 2.5e-5, 0, 1e3, 10.0, 100.0, *values]}


def _ns(offset_s):
    return T0 + round(offset_s * 1e9)


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    """~1 s of log time: /clock at 100 Hz, sample batches at uneven gaps, a latched topic,
    a best-effort snapshot stream, commands and results."""
    path = tmp_path_factory.mktemp("replay") / "run.mcap"
    with McapRecorder(path, {"track": {}}) as rec:
        rec.add_topic("/clock", "rosgraph_msgs/msg/Clock", RELIABLE)
        rec.add_topic("/rp/load_point/samples", F64MA, {"reliability": "reliable",
                                                        "depth": 1000})
        rec.add_topic("/rp/load_command", "geometry_msgs/msg/Vector3", RELIABLE)
        rec.add_topic("/rp/pads/positions", F64MA, {"reliability": "reliable", "depth": 1,
                                                    "durability": "transient_local"})
        rec.add_topic("/rp/rail/displacement", F64MA, {"reliability": "best_effort",
                                                       "depth": 5})
        rec.add_topic("/sweep/results", F64MA, RELIABLE)
        rec.write("/rp/pads/positions", {"data": np.arange(11) * 0.6}, _ns(0.0))
        rec.write("/rp/load_command", {"x": 1e3, "y": 10.0, "z": 100.0}, _ns(0.0))
        for i in range(101):
            t = _ns(i * 0.01)
            rec.write("/clock", {"clock": {"sec": t // 10**9, "nanosec": t % 10**9}}, t)
        for k in range(20):       # uneven gaps: offsets (k/19)^2 s
            rec.write("/rp/load_point/samples", _batch(1 + 50 * k, np.sin(np.arange(50) + k)),
                      _ns((k / 19) ** 2))
        for k in range(10):
            rec.write("/rp/rail/displacement", {"data": np.full(5, k * 1e-4)}, _ns(0.05 + k * 0.1))
        rec.write("/rp/load_command", {"x": 1e3, "y": 10.0, "z": 200.0}, _ns(0.5))
        rec.write("/sweep/results", {"data": [1e3, 100.0, 10.0, 1e-9, -5.0, 6, 1e-5, 1]},
                  _ns(0.5))
        rec.write("/sweep/results", {"data": [1e3, 200.0, 10.0, 2e-9, -9.0, 6, 1e-5, 1]},
                  _ns(SPAN_S))
    return path


class Listener:
    """Raw subscriptions to every topic of a recording (recorded QoS), arrival times kept."""

    def __init__(self, recording):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        from railpad_sim.ros.replay_node import message_class, qos_profile
        if not rclpy.ok():
            rclpy.init()
        self.rclpy = rclpy
        self.node = rclpy.create_node(f"replay_listener_{os.getpid()}_{id(self) % 10000}")
        self.lock = threading.Lock()
        self.got = {t: [] for t in recording.topics}
        self.subs = [self.node.create_subscription(
            message_class(info.msg_type), topic, lambda data, t=topic: self._on(t, data),
            self._deep(qos_profile(info.replay_qos)), raw=True)
            for topic, info in recording.topics.items()]
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.running = True
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    @staticmethod
    def _deep(profile):
        """The recorded QoS with a deep reader history: /clock's KEEP_LAST 1 dropped messages
        that came (400 a second at rate 4) faster than this thread took them on a loaded
        machine. The depth is no part of QoS compatibility: the match is the same."""
        profile.depth = max(profile.depth, 1000)
        return profile

    def _spin(self):
        while self.running and self.rclpy.ok():
            self.executor.spin_once(timeout_sec=0.02)

    def _on(self, topic, data):
        now = time.monotonic()
        with self.lock:
            self.got[topic].append((now, bytes(data)))

    def counts(self):
        with self.lock:
            return {t: len(v) for t, v in self.got.items()}

    def times(self, topic):
        with self.lock:
            return np.array([t for t, _ in self.got[topic]])

    def wait_for(self, predicate, timeout, what):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if predicate(self.counts()):
                return
            time.sleep(0.02)
        raise AssertionError(f"timed out after {timeout} s waiting for {what}: {self.counts()}")

    def close(self):
        self.running = False
        self.thread.join(timeout=5)
        self.executor.shutdown()
        self.node.destroy_node()


@pytest.fixture
def listener(bag):
    lst = Listener(read_recording(bag))
    yield lst
    lst.close()


def replay(bag, *params):
    from conftest import executable
    args = [f"bag:={bag}", "wait_for_subscribers:=1", "delay_s:=0.5", *params]
    return start_node(executable("replay_node"), *[x for p in args for x in ("-p", p)])


def finish(proc, timeout=30.0):
    """Wait for the node to end by itself; (exit code, output)."""
    try:
        out, err = proc.communicate(timeout=timeout)
    except Exception:
        code, text = stop_node(proc)
        raise AssertionError(f"replay_node did not end by itself (exit {code}):\n{text}") \
            from None
    return proc.returncode, out + err


def test_replays_every_message_with_original_bytes_and_timing(bag, listener):
    rec = read_recording(bag)
    proc = replay(bag, "rate:=2.0")
    code, out = finish(proc)
    assert code == 0 and "Traceback" not in out, out
    assert f"replay finished: {len(rec.messages)} messages published" in out
    counts = listener.counts()
    expected = {t: info.message_count for t, info in rec.topics.items()}
    # best effort over loopback loses nothing in practice; allow one lost snapshot
    be = "/rp/rail/displacement"
    assert {t: c for t, c in counts.items() if t != be} == \
        {t: c for t, c in expected.items() if t != be}
    assert expected[be] - 1 <= counts[be] <= expected[be]
    # the raw CDR bytes go out unchanged and in order
    for topic in ("/clock", "/rp/load_point/samples", "/sweep/results", "/rp/pads/positions"):
        assert [d for _, d in listener.got[topic]] == [m.data for m in rec.messages_on(topic)]
    # the timing (log time over the rate, loops on one grid) is sweep.playback's, tested on a
    # fake clock in test_playback.py; here: the messages of every topic arrive in log order
    clock = listener.times("/clock")
    assert np.all(np.diff(clock) >= 0)


def test_defaults_lose_nothing_to_a_subscriber_that_subscribes_late(bag):
    """No wait_for_subscribers or delay_s given: once the replay has made its publishers
    (its "replaying" line), a subscriber that only then subscribes still gets every message, as
    the replay waits for matched subscriptions (default 1, at most wait_timeout_s) before its
    first one. Before, it published at once: the first /clock messages went out unmatched."""
    import rclpy

    from conftest import executable
    from railpad_sim.ros.replay_node import message_class
    rec = read_recording(bag)
    if not rclpy.ok():
        rclpy.init()
    for info in rec.topics.values():    # imported now: subscribing below takes milliseconds
        message_class(info.msg_type)
    proc = start_node(executable("replay_node"), "-p", f"bag:={bag}")
    head = []
    for line in proc.stderr:        # logged after its publishers are made, before playing
        head.append(line)
        if "replaying " in line:
            break
    lst = Listener(rec)
    try:
        code, out = finish(proc)
        out = "".join(head) + out
        assert code == 0 and "Traceback" not in out, out
        assert "starting after" not in out, out
        reliable = [t for t in rec.topics if t != "/rp/rail/displacement"]
        counts = lst.counts()
        assert {t: counts[t] for t in reliable} == \
            {t: rec.topics[t].message_count for t in reliable}
        assert [d for _, d in lst.got["/clock"]] == [m.data for m in rec.messages_on("/clock")]
    finally:
        lst.close()


def test_wait_for_subscribers_gives_up_after_its_timeout(bag):
    """Nobody subscribes: the replay starts after wait_timeout_s, says so, and ends."""
    from conftest import executable
    proc = start_node(executable("replay_node"), "-p", f"bag:={bag}", "-p", "rate:=8.0",
                      "-p", "wait_timeout_s:=0.2", "-p", "topics:=['/clock']")
    code, out = finish(proc)
    assert code == 0, out
    assert "starting after" in out and "fewer than 1 subscriber(s) on /clock" in out, out
    assert "replay finished: 101 messages published" in out


def test_topics_filter_and_offsets(bag, listener):
    rec = read_recording(bag)
    # slow, filtered: only /clock and the samples
    proc = replay(bag, "rate:=0.5", "topics:=['/clock', 'rp/load_point/samples']")
    code, out = finish(proc)
    assert code == 0 and "Traceback" not in out, out
    counts = listener.counts()
    assert counts["/clock"] == 101 and counts["/rp/load_point/samples"] == 20
    assert sum(counts.values()) == 121
    # offsets: log time 0.25 .. 0.75 s at rate 4
    before = listener.counts()["/clock"]
    proc = replay(bag, "rate:=4.0", "start_offset_s:=0.25", "end_offset_s:=0.75",
                  "topics:=['/clock']")
    code, out = finish(proc)
    assert code == 0, out
    window = [m for m in rec.messages_on("/clock")
              if _ns(0.25) <= m.log_time_ns <= _ns(0.75)]
    assert listener.counts()["/clock"] - before == len(window) == 51


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_loop_until_signal_exits_cleanly(bag, listener, sig):
    proc = replay(bag, "rate:=4.0", "loop:=true", "topics:=['/clock']")
    listener.wait_for(lambda c: c["/clock"] > 150, timeout=30, what="a second pass")
    code, out = stop_node(proc, sig)
    assert code == 0 and "Traceback" not in out, out


@pytest.mark.parametrize("params, what", [
    ([], "parameter bag"),
    (["bag:=/nonexistent/run.mcap"], "no such recording file"),
    (["bag:=NOTMCAP"], "not an MCAP file"),
    (["bag:=BAG", "rate:=0.0"], "parameter rate"),
    (["bag:=BAG", "rate:=fast"], "parameter rate"),
    (["bag:=BAG", "loop:=3"], "parameter loop"),
    (["bag:=BAG", "wait_timeout_s:=-1.0"], "parameter wait_timeout_s"),
    (["bag:=BAG", "start_offset_s:=0.5", "end_offset_s:=0.2"], "end_offset_s"),
    (["bag:=BAG", "topics:=['/nope']"], "/nope not in"),
])
def test_bad_bag_or_parameter_is_a_clear_error(bag, tmp_path, params, what):
    from conftest import executable
    text = tmp_path / "notes.txt"
    text.write_text("not a recording\n")
    params = [p.replace("NOTMCAP", str(text)).replace("BAG", str(bag)) for p in params]
    proc = start_node(executable("replay_node"), *[x for p in params for x in ("-p", p)])
    code, out = finish(proc, timeout=30)
    assert code == 1, out
    assert "Traceback" not in out
    errors = [line for line in out.splitlines() if "error" in line]
    assert len(errors) == 1 and errors[0].startswith("replay_node: error: ") and what in \
        errors[0], out
