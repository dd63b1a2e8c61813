"""The fault-injection suite (issue 16): bad input at every door, signals, damaged files,
floods and a second participant on the domain, against the installed executables over DDS
(loopback, this run's own domain). Each case is logged with conftest.record_fault; the run's
summary lists inputs tried, faults survived and data lost."""
import math
import os
import signal
import subprocess
import time

import numpy as np
import pytest

from conftest import executable, record_fault
from railpad_sim.io.config import default_config_path
from railpad_sim.sweep.simulation import LoadCommand
from ros_helpers import Client, private_namespace, running_track_node

NS = private_namespace("fault")


@pytest.fixture(scope="module")
def node():
    yield from running_track_node(executable("track_node"), NS, "--params-file",
                                  default_config_path(), "-p", "real_time_factor:=0.0")


def _alive_and_obeying(proc, client, tag: float):
    """The node still runs and takes the next good command."""
    assert proc.poll() is None, "track_node died"
    good = LoadCommand(0.0, 1.0, 100.0 + tag)
    client.send(good)
    client.wait_for(lambda: client.samples_for(good)[0].size > 0, what="the next good command")
    _, y, _ = client.samples_for(good)
    assert np.all(np.isfinite(y))


def _set_params(client, **values):
    from test_track_node import _set_params as set_params
    return set_params(client, NS, **values)


@pytest.fixture(scope="module")
def wheels(node):
    from ros_helpers import WheelChannel
    channel = WheelChannel(node[1], NS)
    node[1].wait_for(lambda: channel.pub.get_subscription_count() > 0, what="wheel_command")
    return channel


def _rejected(client, send) -> None:
    """``send()`` a load command; return once the node has taken it, as its samples show: a
    command takes effect within 400 steps of its arrival (~/status counts the arrival)."""
    received = int(client.status_after(what="~/status")["commands_received"])
    send()
    st = client.status_after(lambda st: int(st["commands_received"]) > received,
                             what="the command received")
    past = int(st["step"]) + 400
    client.wait_for(lambda: client.last_step() > past, what="samples past the command")


def _one_line(args, code=2, cwd=None, timeout=120):
    p = subprocess.run([executable(args[0]), *args[1:]], capture_output=True, text=True,
                       timeout=timeout, cwd=cwd)
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    assert p.returncode == code and len(lines) == 1 and "Traceback" not in p.stderr, \
        (p.returncode, p.stdout[-2000:], p.stderr[-3000:])
    return lines[0]


def _files(tmp_path):
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(bytes(range(256)) * 4)
    spacing = tmp_path / "spacing.yaml"
    spacing.write_text("/**/track_node:\n  ros__parameters:\n    track:\n"
                       "      pad_spacing_m: 1.0e-300\n")
    misspelt = tmp_path / "misspelt.yaml"
    misspelt.write_text("/**/track_node:\n  ros_parameters:\n    track:\n      bays: 100\n")
    unknown = tmp_path / "unknown.yaml"
    unknown.write_text("/**/track_node:\n  ros__parameters:\n    track:\n      bayz: 100\n")
    readonly = tmp_path / "ro"
    readonly.mkdir()
    (tmp_path / "old.mcap").write_bytes(b"an existing recording")
    return {"binary": binary, "spacing": spacing, "misspelt": misspelt, "unknown": unknown}


@pytest.mark.parametrize("args, names", [
    (["receptance", "--freq", "10:1000:1e-9"], "--freq"),            # tried to allocate 7 TiB
    (["receptance", "--freq", "100", "--csv", "{tmp}"], "--csv"),    # a folder
    (["receptance", "--freq", "100", "--plot", "{tmp}/no/such/dir/r.png"], "--plot"),
    (["receptance", "--freq", "100", "--plot", "{tmp}/r.xyz"], "--plot"),
    (["receptance", "--freq", "1e-300"], "--freq"),
    (["receptance", "--load", "1e308", "--freq", "100"], "--load"),  # NaN, exit 0
    (["static", "--load", "1e308"], "--load"),
    (["static", "--pads", "-3"], "--pads"),                          # printed every row
    (["--config", "{binary}", "static"], "--config"),
    (["--config", "{spacing}", "static"], "track.pad_spacing_m"),
    (["--config", "{misspelt}", "static"], "ros_parameters"),        # ran the defaults
    (["--config", "{unknown}", "static"], "did you mean track.bays"),
    (["sweep", "--freq", "1e-300"], "--freq"),
    (["sweep", "--freq", "0.01:1e5:0.01"], "--freq"),                # 1e7 points
    (["sweep", "--mcap", "{tmp}/old.mcap"], "does not exist yet"),   # overwritten silently
    (["sweep", "--out", "/proc/railpad/out"], "--out"),               # cannot be created
    (["analyze", "{tmp}/old.mcap", "--plot", "{tmp}/a.bmpx"], "--plot"),
])
def test_cli_bad_input_is_one_line(tmp_path, args, names):
    files = {k: str(v) for k, v in _files(tmp_path).items()}
    args = [a.format(tmp=tmp_path, **files) for a in args]
    line = _one_line(["railpad-sim", *args], cwd=tmp_path)
    assert line.startswith("railpad-sim: error:") and names in line, line
    assert "Traceback" not in line
    record_fault(f"railpad-sim {' '.join(args)}", True)


def test_analyze_does_not_echo_a_foreign_file(tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text("PASSWORD=hunter2\n")
    line = _one_line(["railpad-sim", "analyze", str(secret)])
    assert "hunter2" not in line and "PASSWORD" not in line, line
    record_fault("railpad-sim analyze on a text file", True)


def _children(pid):
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as fh:
            return [int(c) for c in fh.read().split()]
    except OSError:
        return []


def _alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


def test_killed_launcher_takes_its_nodes_with_it(tmp_path):
    """SIGKILL of railpad-sim sweep used to leave its track_node stepping at 100 % CPU
    forever: the children now get SIGTERM when it dies (and the MCAP is closed cleanly)."""
    mcap = tmp_path / "k.mcap"
    p = subprocess.Popen([executable("railpad-sim"), "sweep", "--mcap", str(mcap), "--load", "0",
                          "--freq", "10:1000:10", "--timeout", "10"], cwd=tmp_path,
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        import re
        for line in p.stderr:
            if re.search(r"\[([2-9]|[1-9][0-9])/100\]", line):
                break
        kids = _children(p.pid)
        assert len(kids) == 2, kids          # track_node and sweep_node
        p.kill()
        p.wait(10)
        end = time.monotonic() + 60
        while any(_alive(k) for k in kids) and time.monotonic() < end:
            time.sleep(0.2)
        survivors = [k for k in kids if _alive(k)]
    finally:
        for k in _children(p.pid):
            os.kill(k, signal.SIGKILL)
        p.stderr.close()
    for k in survivors:
        os.kill(k, signal.SIGKILL)
    assert not survivors, "children outlived the launcher"
    from railpad_sim.io.recording_reader import read_recording
    rec = read_recording(mcap)
    assert rec.has_summary and not rec.truncated
    record_fault("SIGKILL of railpad-sim sweep mid-sweep", True)


def test_two_sweeps_never_share_a_domain():
    from railpad_sim.cli.sweep import claim_domain
    a, fa = claim_domain(7)
    b, fb = claim_domain(a)          # the same first choice: the next free id instead
    try:
        assert a != b
    finally:
        fa.close()
        fb.close()
    record_fault("two sweeps starting with the same domain id", True)


def test_nodes_discover_on_localhost_unless_told(monkeypatch):
    from railpad_sim.ros import default_environment
    monkeypatch.delenv("ROS_AUTOMATIC_DISCOVERY_RANGE", raising=False)
    default_environment()
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")     # explicit: respected
    default_environment()
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


@pytest.mark.parametrize("name", ["os/system/x", "subprocess/msg/Popen", "builtins/msg/eval",
                                  "railpad_sim/cli/main", "../x/msg/y", "os/msg/system"])
def test_replay_imports_message_modules_only(name):
    from railpad_sim.ros.replay_node import ReplayError, message_class
    with pytest.raises(ReplayError):
        message_class(name)
    record_fault(f"replay of a schema named {name!r}", True)


# =============================================================================== the sweep


def test_a_model_change_mid_sweep_fails_its_points_and_is_recorded(tmp_path):
    """set_parameters rail.bending_stiffness_N_m2 = 3.2e6 from another participant mid-sweep
    used to end with exit 0, 'recording complete' and results 25 % off under metadata that
    still said 6.4e6: the sweep now sees the change, fails the points it touches, records it."""
    from railpad_sim.io.recording_reader import read_recording
    from test_sweep import RESTART, results_of, sweep_node, track_node
    from test_track_node import _set_params
    ns = private_namespace("chg")
    mcap = tmp_path / "changed.mcap"
    tn = track_node(ns, RESTART)
    # 450 points, some 10 s: the change lands mid-sweep (90 points, 3 s on an idle machine,
    # could end before the parameter service answered)
    freqs = tuple(range(100, 1000, 2))
    sw = sweep_node(mcap, [ns], loads=(0.0,), freqs=freqs, timeout=20.0)
    client = Client(ns, clock_topic=ns + "/clock")
    try:
        sw.wait_for(rf"\[([3-9]|[1-9][0-9])/{len(freqs)}\]", timeout=120)
        (ok,) = _set_params(client, ns, **{"rail.bending_stiffness_N_m2": 3.2e6})
        assert ok.successful, ok.reason
        code = sw.wait(120)
    finally:
        client.close()
        sw.stop()
        tn.stop()
    assert code == 1, sw.text
    assert "changed its model during the sweep (rail.bending_stiffness_N_m2 = 3200000.0" \
        in sw.text, sw.text
    assert "Traceback" not in sw.text and "point(s) failed" in sw.text
    rec = read_recording(mcap)
    events = [m.message for m in rec.messages_on("/parameter_events")
              if m.message.node == f"{ns}/track_node"]
    assert any(p.name == "rail.bending_stiffness_N_m2" and p.value.double_value == 3.2e6
               for e in events for p in e.changed_parameters)
    done = len(results_of(rec))
    assert 3 <= done < len(freqs)
    record_fault(f"set_parameters rail.bending_stiffness_N_m2 = 3.2e6 mid-sweep "
                 f"({len(freqs) - done} point(s) failed, named; the change recorded)", True)


def test_a_stalled_sweep_node_does_not_fail_its_points(tmp_path):
    """SIGSTOP of the sweep_node for longer than point_timeout_s used to fail every pending
    point at once on resumption: the sweep's timeouts now count only what it could observe,
    and samples that its stall cost are counted (never 'no samples lost' when some were)."""
    from railpad_sim.io.recording_reader import read_recording
    from test_sweep import RESTART, results_of, sweep_node, track_node
    ns = private_namespace("stall")
    mcap = tmp_path / "stalled.mcap"
    # paced in real time: the sweep lasts its simulated seconds however fast the machine, so
    # it is still running when the stop lands
    tn = track_node(ns, RESTART, "real_time_factor:=1.0")
    sw = sweep_node(mcap, [ns], loads=(0.0,), freqs=tuple(range(100, 700, 20)), timeout=3.0)
    try:
        sw.wait_for(r"\[([2-9]|[1-9][0-9])/30\]", timeout=120)
        sw.p.send_signal(signal.SIGSTOP)
        # stopped for longer than point_timeout_s: six status windows of the track_node (1 Hz)
        client = Client(ns, clock_topic=ns + "/clock")
        try:
            client.status_after(count=6, what="the track_node's status while the sweep stands")
        finally:
            client.close()
            sw.p.send_signal(signal.SIGCONT)
        code = sw.wait(180)
    finally:
        sw.stop()
        tn.stop()
    assert "did not run for" in sw.text, sw.text
    assert code == 0, sw.text
    rec = read_recording(mcap)
    results = results_of(rec)
    assert len(results) == 30
    # never a point decided over a hole in its samples (test_scheduler: measured again)
    assert all(r["settled"] and math.isfinite(r["amplitude_m_per_N"]) for r in results)
    lost = "no samples lost" not in sw.text
    record_fault("SIGSTOP of the sweep_node for 8 s with point_timeout_s 3", True,
                 "samples counted as lost, reported" if lost else "nothing")


def test_a_foreign_command_mid_sweep_is_seen_and_the_point_resent(tmp_path):
    """Another participant publishing on load_command used to stall the sweep for
    point_timeout_s (30 s) before the point was handed on: the next sample batch now shows a
    command the sweep never sent, the sweep says so and sends the point again at once."""
    from railpad_sim.io.config import load_track_config
    from railpad_sim.io.recording_reader import read_recording
    from railpad_sim.solve.linear import linearise
    from railpad_sim.solve.static import solve_static
    from railpad_sim.solve.steady import SettlingCriteria, batched_steady_state
    from test_sweep import DT, RESTART, by_point, results_of, sweep_node, track_node
    ns = private_namespace("foreign")
    mcap = tmp_path / "foreign.mcap"
    # 150 points, some 5 s: long enough for the sweep_node's new /diagnostics publisher to be
    # matched (discovery under load can take longer than a short sweep)
    freqs = tuple(float(f) for f in range(150, 600, 3))
    tn = track_node(ns, RESTART)
    client = Client(ns, clock_topic=ns + "/clock")
    import threading

    from diagnostic_msgs.msg import DiagnosticArray

    from railpad_sim.ros import qos
    diagnostics, lock = [], threading.Lock()

    def on_diagnostics(msg):
        with lock:
            diagnostics.extend({kv.key: kv.value for kv in st.values} | {"level": st.level[0]}
                               for st in msg.status if st.name == "/sweep_node")
    sub = client.node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics,
                                          qos.STATUS)
    # the foreign publisher is matched before the sweep starts: a new publisher's discovery
    # can take longer under load than the sweep
    client.wait_for(lambda: client.pub.get_subscription_count() > 0, timeout=60.0,
                    what="the foreign publisher matched to the track_node")
    sw = sweep_node(mcap, [ns], loads=(0.0,), freqs=freqs, timeout=120.0)
    try:
        client.wait_for(lambda: sub.get_publisher_count() > 0, timeout=60.0,
                        what="the sweep_node's /diagnostics matched")
        sw.wait_for(rf"\[([3-9]|[1-9][0-9])/{len(freqs)}\]", timeout=120)
        client.send(LoadCommand(0.0, 3.0, 77.0))
        code = sw.wait(110)              # a wait for the timeout would take 120 s
    finally:
        client.close()
        sw.stop()
        tn.stop()
    assert code == 0, sw.text
    assert "a load command this sweep did not send took effect" in sw.text, sw.text
    assert "f0 77 Hz" in sw.text and "not answering" not in sw.text
    with lock:          # the sweep_node's /diagnostics: about once a second, and at the end
        assert diagnostics and diagnostics[0]["points"] == str(len(freqs))
        last = diagnostics[-1]
    assert (last["level"], last["foreign_commands"], last["retries"], last["points_done"]) == \
        (1, "1", "1", str(len(freqs))), diagnostics
    res = by_point(results_of(read_recording(mcap)))
    assert len(res) == len(freqs)
    # every point, the repeated one too, has the numbers of the core's batched run (as in
    # test_sweep: the same samples, so to rounding)
    cfg = load_track_config()
    lin = linearise(cfg.model(), solve_static(cfg.model(), 0.0, cfg.newton))
    for f, ss in zip(freqs, batched_steady_state(lin, freqs, DT, SettlingCriteria())):
        r = res[(0.0, f)]
        assert r["periods"] == ss.periods and r["settled"] == ss.settled, f
        assert r["amplitude_m_per_N"] == pytest.approx(ss.amplitude_m_per_N, rel=1e-8), f
        assert r["phase_deg"] == pytest.approx(ss.phase_deg, abs=1e-7), f
    record_fault("a foreign load command mid-sweep (seen in the next batch, point resent)", True)


def test_a_lift_off_static_load_fails_fast_with_the_reason(tmp_path):
    """A static load lifting the rail off its pads used to be sent three times per attempt and
    failed after point_attempts attempts (18.7 s a point): it now fails before any command,
    refused on the track_node's own model with the node's reason."""
    from railpad_sim.io.recording_reader import read_recording
    from test_sweep import RESTART, by_point, results_of, sweep_node, track_node
    ns = private_namespace("lift")
    mcap = tmp_path / "lift.mcap"
    tn = track_node(ns, RESTART)
    sw = sweep_node(mcap, [ns], loads=(-1e6, 0.0), freqs=(200.0, 300.0), timeout=30.0)
    try:
        code = sw.wait(120)
    finally:
        sw.stop()
        tn.stop()
    assert code == 1, sw.text
    assert sw.text.count("would reject it: static_load_N = -1000000.0 is not allowed") >= 2
    assert "ignores the command" not in sw.text and "goes back to the queue" not in sw.text
    assert sorted(by_point(results_of(read_recording(mcap)))) == [(0.0, 200.0), (0.0, 300.0)]
    record_fault("a lift-off static load in a sweep (failed at once, named)", True)


def test_a_failed_step_fails_its_point_at_once_and_the_sweep_goes_on(tmp_path):
    """A track_node paused by a time step that did not converge used to cost the sweep
    point_timeout_s per attempt of every point after it (the node stood paused): its ~/status
    names the failure, the sweep fails that point at once with the reason, and the next
    command restarts the node from rest. Nonlinear pads with one Newton iteration allowed and a
    1e-12 N tolerance fail at the first step of every point (measured residual 1e-11 N)."""
    from railpad_sim.io.recording_reader import read_recording
    from test_sweep import RESTART, results_of, sweep_node, track_node
    ns = private_namespace("failstep")
    mcap = tmp_path / "failstep.mcap"
    tn = track_node(ns, RESTART, "pad.dynamic_model:=nonlinear", "integration.max_iterations:=1",
                    "integration.residual_tolerance_N:=1e-12",
                    "integration.relative_tolerance:=0.0")
    sw = sweep_node(mcap, [ns], loads=(50e3,), freqs=(200.0, 300.0), timeout=120.0)
    try:
        code = sw.wait(100)             # a wait for the timeout would take 120 s a point
    finally:
        sw.stop()
        tn.stop()
    assert code == 1, sw.text
    assert sw.text.count("did not converge in 1 Newton iterations") >= 2, sw.text
    assert "not answering" not in sw.text and "goes back to the queue" not in sw.text
    assert "stepping resumed after the failed step" in tn.text, tn.text
    assert results_of(read_recording(mcap)) == []
    record_fault("a time step that does not converge in a sweep (its point failed at once, "
                 "named; the next point run)", True)


def test_a_command_flood_is_counted_logged_and_in_diagnostics():
    """10 000 commands in 0.4 s used to lose 99 % without a word: the node now reports the
    flood (log, ~/status and /diagnostics counters) and obeys the next command."""
    import threading

    from diagnostic_msgs.msg import DiagnosticStatus

    from railpad_sim.ros import qos
    ns = private_namespace("flood")

    def logged(out):
        assert "load_command flood:" in out, out
    gen = running_track_node(executable("track_node"), ns, "--params-file",
                             default_config_path(), "-p", "real_time_factor:=0.0",
                             "-p", "publish.status_rate_Hz:=5.0", check_output=logged)
    proc, client = next(gen)
    got, lock = [], threading.Lock()

    def on_status(msg):
        with lock:
            got.append({kv.key: kv.value for kv in msg.values})
    client.node.create_subscription(DiagnosticStatus, ns + "/track_node/status", on_status,
                                    qos.STATUS)
    from rclpy.duration import Duration

    def counts():
        with lock:
            return got[-1] if got else {}
    try:
        start = time.monotonic()
        for k in range(10000):
            client.send(LoadCommand(0.0, 1.0, 100.0 + (k % 500) * 0.5))
        spent = time.monotonic() - start
        # DDS may drop that burst in the writer's KEEP_LAST history before the node hears of it
        # (under load it got 10 of 10 000, no loss reported): a flood the node can see reaches
        # it, so 2000 more, each five acknowledged (below the queue depth of 10) before the next
        # (the counting itself: test_track_runner; here only until the status shows a flood)
        for k in range(2000):
            client.send(LoadCommand(0.0, 1.0, 100.0 + (k % 500) * 0.5))
            if k % 5 == 4:
                client.pub.wait_for_all_acked(Duration(seconds=0.25))  # acks ride on heartbeats
                if int(counts().get("command_floods", 0)) >= 1:
                    break
        try:
            client.wait_for(lambda: int(counts().get("command_floods", 0)) >= 1, 30, "flood")
        except AssertionError:
            raise AssertionError(f"no flood in the status: {counts()}") from None
        v = counts()
        assert int(v["commands_lost"]) > 0 or int(v["commands_received"]) > 100, v
        _alive_and_obeying(proc, client, 0.25)
    finally:
        try:
            next(gen)
        except StopIteration:
            pass
    received, lost = int(v["commands_received"]), int(v["commands_lost"])
    sent = 10000 + k + 1
    # DDS drops most of the burst in the writer's KEEP_LAST history before the reader hears of
    # it: the receiving node can count only what it got and what the middleware reports lost
    record_fault(f"10 000 load commands in {spent:.2f} s, then {k + 1} five at a time ({received} "
                 f"of {sent} received, {lost} reported lost by the middleware: the flood "
                 "logged, in ~/status and /diagnostics)", True,
                 "nothing" if received + lost >= sent else
                 f"{sent - received - lost} load commands dropped by DDS before the node "
                 "could see them (reported as a flood)")


@pytest.mark.parametrize("i, cmd", list(enumerate([
    LoadCommand(0.0, 1.0, 5e-324),       # ZeroDivisionError in check_command killed the node
    LoadCommand(0.0, 1e308, 100.0),      # made every later sample NaN
    LoadCommand(1e308, 1.0, 100.0),
    LoadCommand(0.0, 1.0, 1e-3),         # 4e7 steps per period
])))
def test_no_load_command_kills_the_node_or_poisons_its_samples(node, i, cmd):
    proc, client = node
    _rejected(client, lambda: client.send(cmd))
    assert client.samples_for(cmd)[0].size == 0, "accepted"
    _alive_and_obeying(proc, client, i)
    record_fault(f"track_node load_command {cmd}", True)


_MARKER_PASSES = [0]         # good wheel passes started by the test below


@pytest.mark.parametrize("i, cmd", list(enumerate([
    (80e3, -5.0, 0.0), (80e3, 0.0, 0.0), (80e3, float("nan"), 0.0), (80e3, 5e-324, 0.0),
    (80e3, 1e308, 0.0), (float("nan"), 30.0, 0.0), (5e-324, 30.0, 0.0), (1e308, 30.0, 0.0),
    (-80e3, 30.0, 0.0), (80e3, 30.0, 1e308), (80e3, 30.0, 1.0),
])))
def test_no_wheel_command_kills_the_node_or_starts_a_pass(node, wheels, i, cmd):
    from railpad_sim.io.wire.wheels import WheelCommand
    proc, client = node
    # a good command after it on the same topic (in order): its pass is the next one only if
    # the bad one started none; reset ends it
    expected = _MARKER_PASSES[0] + 1
    wheels.send(WheelCommand(*cmd))
    wheels.send(WheelCommand(80e3, 30.0, 0.0))
    st = client.status_after(lambda st: int(st.get("wheel_pass_id", 0)) >= expected,
                             timeout=60, what="the marker pass")
    _MARKER_PASSES[0] = int(st["wheel_pass_id"])
    assert st["wheel_pass_id"] == str(expected), "the bad wheel command started a pass"
    assert client.call("reset").success
    _alive_and_obeying(proc, client, 50 + i)
    record_fault(f"track_node wheel_command {WheelCommand(*cmd)}", True)


@pytest.mark.parametrize("name, value", [
    ("wheel.roughness", "sine:0.1"), ("wheel.roughness", "random:/nonexistent.csv"),
    ("wheel.hertz_constant_N_per_m15", 5e-324), ("wheel.mass_kg", 1e308),
    ("wheel.distance_m", float("nan")),
])
def test_no_wheel_parameter_kills_the_node(node, name, value):
    proc, client = node
    (res,) = _set_params(client, **{name: value})
    assert not res.successful and name in res.reason and "\n" not in res.reason, res.reason
    _alive_and_obeying(proc, client, len(name) + 0.25)
    record_fault(f"track_node set_parameters {name} = {value!r}", True)


@pytest.mark.parametrize("name, value", [
    ("rail.bending_stiffness_N_m2", 1e308), ("track.pad_spacing_m", 1e-300),
    ("integration.dt_s", 1e-300), ("load.frequency_Hz", 5e-324),
    ("rail.mass_per_length_kg_per_m", 1e-300), ("pad.a1_kN_per_mm", 1e308),
    ("pad.damping_c0_N_s_per_m", 1e308), ("load.amplitude_N", 1e308),
    ("track.bays", 100000),
])
def test_no_parameter_value_kills_the_node(node, name, value):
    proc, client = node
    (res,) = _set_params(client, **{name: value})
    assert not res.successful and name in res.reason, res.reason
    _alive_and_obeying(proc, client, len(name) + 0.5)
    record_fault(f"track_node set_parameters {name} = {value!r}", True)


def test_a_long_step_request_does_not_block_the_node(node):
    """step.count 1e7 used to block the executor for minutes: now the steps are taken a chunk
    at a time and every service answers meanwhile."""
    proc, client = node
    (ok,) = _set_params(client, **{"step.count": 10_000_000})
    assert ok.successful, ok.reason
    try:
        assert client.call("pause").success
        assert client.call("step", timeout=20).success
        with client.lock:
            n = len(client.batches)
        client.wait_for(lambda: len(client.batches) > n + 2, what="stepping in pieces")
        r = client.call("resume", timeout=20)      # answered while the steps are under way
        assert r.success
    finally:
        _set_params(client, **{"step.count": 100})
    _alive_and_obeying(proc, client, 0.25)
    record_fault("track_node step service with step.count 1e7", True)


# =============================================================================== command line


@pytest.mark.parametrize("node, arg, field", [
    ("replay_node", "start_offset_s:=1e308", "start_offset_s = 1e+308"),
    ("track_node", "track.bayz:=100", "did you mean track.bays"),
    ("sweep_node", "point_timeuot_s:=3.0", "did you mean point_timeout_s"),
])
def test_nodes_bad_parameter_is_one_line(tmp_path, node, arg, field):
    args = ["-p", "bag:=/nonexistent.mcap"] if node == "replay_node" else []
    p = subprocess.run([executable(node), "--ros-args", *args, "-p", arg], capture_output=True,
                       text=True, timeout=60)
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    assert p.returncode != 0 and len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    assert field in lines[0], lines[0]
    record_fault(f"{node} -p {arg}", True)


@pytest.mark.parametrize("node", ["track_node", "sweep_node"])
def test_nodes_refuse_a_params_file_they_cannot_parse(tmp_path, node):
    files = _files(tmp_path)
    for f in (files["binary"], files["misspelt"]):
        p = subprocess.run([executable(node), "--ros-args", "--params-file", str(f)],
                           capture_output=True, text=True, timeout=60)
        lines = [line for line in p.stderr.splitlines() if line.strip()]
        assert p.returncode != 0 and len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
        record_fault(f"{node} --params-file {f.name}", True)


# =============================================================================== confinement
