"""A test client process for the nodes: a spinning rclpy node in a background thread."""
from __future__ import annotations

import os
import signal
import subprocess
import threading
import time

import numpy as np

from railpad_sim.io.wire import command as wire_command
from railpad_sim.io.wire import samples as wire_samples
from railpad_sim.sweep.simulation import LoadCommand


def wait_future(fut, timeout: float) -> bool:
    """Whether the rclpy future ``fut`` completes within ``timeout`` s (an event, no polling)."""
    done = threading.Event()
    fut.add_done_callback(lambda f: done.set())
    return done.wait(timeout) or fut.done()


def private_namespace(tag: str = "rp") -> str:
    """A namespace of this test process's own, so parallel runs on one domain cannot mix."""
    return f"/{tag}{os.getpid()}"


def start_node(exe_path: str, *ros_args: str, ns: str | None = None) -> subprocess.Popen:
    """Start a node; with ``ns`` it runs in that namespace and its /clock goes to ns/clock."""
    args = [exe_path, "--ros-args", *ros_args]
    if ns:
        args += ["-r", f"__ns:={ns}", "-r", f"/clock:={ns}/clock"]
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ))


def stop_node(proc: subprocess.Popen, sig=signal.SIGINT, timeout=20.0):
    """Signal the node and return (exit code, stdout + stderr)."""
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
    return proc.returncode, out + err


def _proc_net_address(hex_addr: str) -> str:
    """``/proc/net/udp{,6}``'s local address (host-order 32-bit words in hex) as text."""
    import ipaddress
    raw = bytes.fromhex(hex_addr)
    packed = b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))
    return str(ipaddress.ip_address(packed))


def udp_bound_addresses(pid: int) -> set:
    """The local (address, port) of every UDP socket the process ``pid`` holds open: its
    ``/proc/<pid>/fd`` socket inodes matched against its ``/proc/<pid>/net/udp`` and ``udp6``."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            target = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:          # closed meanwhile
            continue
        if target.startswith("socket:["):
            inodes.add(target[len("socket:["):-1])
    bound = set()
    for table in ("udp", "udp6"):
        with open(f"/proc/{pid}/net/{table}") as f:
            next(f)
            for line in f:
                fields = line.split()
                if fields[9] in inodes:
                    addr, port = fields[1].split(":")
                    bound.add((_proc_net_address(addr), int(port, 16)))
    return bound


class Client:
    """Subscribes to a track_node's samples and /clock, sends commands, calls services."""

    def __init__(self, ns: str = "", clock_topic: str = "/clock"):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticStatus
        from geometry_msgs.msg import Vector3
        from rclpy.executors import SingleThreadedExecutor
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import Float64MultiArray
        from std_srvs.srv import Trigger

        from railpad_sim.ros import qos

        if not rclpy.ok():
            rclpy.init()
        self.rclpy = rclpy
        self.node = rclpy.create_node(f"test_client_{os.getpid()}_{id(self) % 10000}")
        p = (ns.rstrip("/") + "/") if ns else ""
        self.lock = threading.RLock()
        self.batches, self.clocks, self.arrays = [], [], {}
        self.statuses: list = []        # the node's ~/status values, as dicts, in arrival order
        self.node.create_subscription(DiagnosticStatus, p + "track_node/status",
                                      self._on_status, qos.STATUS)
        self.node.create_subscription(Float64MultiArray, p + "load_point/samples",
                                      self._on_batch, qos.samples(1000))
        self.node.create_subscription(Clock, clock_topic, self._on_clock, qos.clock())
        for topic, q in (("rail/displacement", qos.SNAPSHOT), ("pads/force", qos.SNAPSHOT),
                         ("rail/node_positions", qos.LATCHED), ("pads/positions", qos.LATCHED)):
            self.node.create_subscription(Float64MultiArray, p + topic,
                                          lambda m, t=topic: self._on_array(t, m), q)
        self.pub = self.node.create_publisher(Vector3, p + "load_command", qos.COMMAND)
        self.srv = {name: self.node.create_client(Trigger, p + "track_node/" + name)
                    for name in ("reset", "pause", "resume", "step")}
        self.Trigger = Trigger
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.running = True
        self.thread.start()

    def _spin(self):
        while self.running and self.rclpy.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def _on_batch(self, msg):
        with self.lock:
            self.batches.append(wire_samples.from_msg(msg))

    def _on_clock(self, msg):
        with self.lock:
            self.clocks.append(msg.clock.sec * 1_000_000_000 + msg.clock.nanosec)

    def _on_status(self, msg):
        with self.lock:
            self.statuses.append({kv.key: kv.value for kv in msg.values})

    def status_after(self, predicate=lambda st: True, count: int = 1, timeout=30.0,
                     what="status"):
        """The ``count``-th ~/status message from now on that satisfies ``predicate``."""
        with self.lock:
            seen = len(self.statuses)

        def got():
            return [st for st in self.statuses[seen:] if predicate(st)]
        self.wait_for(lambda: len(got()) >= count, timeout, what)
        with self.lock:
            return got()[count - 1]

    def last_step(self) -> int:
        with self.lock:
            return int(self.batches[-1].steps[-1]) if self.batches else 0

    def _on_array(self, topic, msg):
        with self.lock:
            self.arrays[topic] = np.asarray(msg.data)

    def wait_for(self, predicate, timeout=30.0, what="condition"):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            with self.lock:
                if predicate():
                    return
            time.sleep(0.02)
        raise AssertionError(f"timed out after {timeout} s waiting for {what}")

    def wait_connected(self, timeout=30.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self.pub.get_subscription_count() > 0 and self.batches:
                return
            time.sleep(0.05)
        raise AssertionError("track_node did not connect")

    def send(self, cmd: LoadCommand):
        self.pub.publish(wire_command.to_msg(cmd))

    def call(self, name: str, timeout=20.0):
        cli = self.srv[name]
        assert cli.wait_for_service(timeout_sec=timeout), f"service {name} not available"
        fut = cli.call_async(self.Trigger.Request())
        assert wait_future(fut, timeout), f"service {name} did not answer"
        return fut.result()

    def samples_for(self, cmd: LoadCommand):
        """(steps, displacement) of every received sample taken under ``cmd``."""
        with self.lock:
            sel = [b for b in self.batches if b.command == cmd]
        if not sel:
            return np.array([], dtype=int), np.array([]), None
        return (np.concatenate([b.steps for b in sel]),
                np.concatenate([b.displacement_m for b in sel]), sel[0])

    def close(self):
        self.running = False
        self.thread.join(timeout=5)
        self.executor.shutdown()
        self.node.destroy_node()


def running_track_node(exe_path: str, ns: str, *ros_args: str, check_output=None):
    """A generator for a pytest fixture: a track_node in ``ns`` and a connected Client, yielded
    as (process, client); stopped afterwards, which must end it cleanly (and, given,
    ``check_output(text)`` then checks its output)."""
    import pytest
    proc = start_node(exe_path, *ros_args, ns=ns)
    client = Client(ns, clock_topic=ns + "/clock")
    try:
        client.wait_connected(timeout=300)     # a cold compile of the model's kernel, under load
    except AssertionError:
        code, out = stop_node(proc)
        pytest.fail(f"track_node did not start (exit {code}):\n{out}")
    yield proc, client
    client.close()
    code, out = stop_node(proc)
    assert code == 0 and "Traceback" not in out, f"exit {code}:\n{out}"
    if check_output is not None:
        check_output(out)


class WheelChannel:
    """The moving-wheel side of a track_node for a :class:`Client`: publishes on
    ``wheel_command``, keeps every ``wheel_pass/samples`` batch (raw CDR, arrival time) and the
    last ``~/status`` values; ``record`` (a McapRecorder) also gets every batch, as a recorder
    subscribed to the topic would write it."""

    def __init__(self, client: Client, ns: str, record=None):
        from diagnostic_msgs.msg import DiagnosticStatus
        from geometry_msgs.msg import Vector3
        from std_msgs.msg import Float64MultiArray

        from railpad_sim.io.wire import wheels as ww
        from railpad_sim.ros import qos
        self.client, self.ww, self.record = client, ww, record
        p = ns.rstrip("/") + "/"
        self.samples_topic = p + ww.SAMPLES_TOPIC
        self.raw, self.arrivals, self.status = [], [], {}
        node = client.node
        self.pub = node.create_publisher(Vector3, p + ww.COMMAND_TOPIC, qos.COMMAND)
        node.create_subscription(Float64MultiArray, self.samples_topic, self._on_samples,
                                 qos.samples(1000), raw=True)
        node.create_subscription(DiagnosticStatus, p + "track_node/status", self._on_status,
                                 qos.STATUS)

    def _on_samples(self, raw: bytes):
        with self.client.lock:
            self.raw.append(bytes(raw))
            self.arrivals.append(time.monotonic())
            if self.record is not None:
                self.record.write_raw(self.samples_topic, raw, time.time_ns())

    def _on_status(self, msg):
        with self.client.lock:
            self.status = {kv.key: kv.value for kv in msg.values}
            self.status["_message"] = msg.message

    def send(self, cmd) -> None:
        self.pub.publish(self.ww.command_to_msg(cmd))

    def batches(self, pass_id=None) -> list:
        with self.client.lock:
            out = [self.ww.samples_from_cdr(r) for r in self.raw]
        return [b for b in out if pass_id is None or b.pass_id == pass_id]

    def wait_final(self, pass_id: int, timeout=120.0) -> list:
        """The batches of pass ``pass_id`` once its final batch is in."""
        self.client.wait_for(lambda: any(b.final for b in self.batches(pass_id)), timeout,
                             f"the final batch of wheel pass {pass_id}")
        return self.batches(pass_id)
