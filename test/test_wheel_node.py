"""Moving wheels on a live track_node over DDS (the installed executable): the wheel command,
the contact-force stream against the in-process pass, pacing, status, a recording of the stream
and its analysis, and bad commands."""
import time

import numpy as np
import pytest

from conftest import executable
from railpad_sim.analysis.passes import assemble_passes, pass_statistics
from railpad_sim.io.config import load_track_config
from railpad_sim.io.wire.wheels import WheelCommand
from railpad_sim.solve.vehicle_pass import run
from railpad_sim.sweep.pass_session import WheelParams, pass_spec
from railpad_sim.sweep.simulation import LoadCommand
from ros_helpers import WheelChannel, private_namespace, running_track_node

NS = private_namespace("wheels")
DT = 1e-4
CONFIG = """\
/**/track_node:
  ros__parameters:
    track: {bays: 40}
    pad: {dynamic_model: nonlinear}
    integration: {dt_s: 1.0e-4}
    publish: {samples_per_message: 200}
    wheel: {distance_m: 3.0}
"""
#: one-line errors the node must have logged (checked on its output when it stops)
EXPECTED_LOG: list = []


def _check_output(out: str):
    for text in EXPECTED_LOG:
        assert text in out, f"{text!r} not in the node's output"


@pytest.fixture(scope="module")
def config_path(tmp_path_factory):
    p = tmp_path_factory.mktemp("wheels") / "track.yaml"
    p.write_text(CONFIG)
    return str(p)


@pytest.fixture(scope="module")
def node(config_path, tmp_path_factory):
    from railpad_sim.io.recording import McapRecorder
    from railpad_sim.io.wire import wheels as ww
    path = tmp_path_factory.mktemp("rec") / "wheels.mcap"
    rec = McapRecorder(path, {"test": "wheel stream"})
    gen = running_track_node(executable("track_node"), NS, "--params-file", config_path,
                             "-p", "real_time_factor:=0.0", check_output=_check_output)
    proc, client = next(gen)
    rec.add_topic(f"{NS}/{ww.SAMPLES_TOPIC}", ww.SAMPLES_TYPE)
    wheels = WheelChannel(client, NS, record=rec)
    # discovery of the new endpoints: the node subscribes to the commands and publishes samples
    client.wait_for(lambda: wheels.pub.get_subscription_count() >= 1
                    and client.node.count_publishers(wheels.samples_topic) >= 1, 60,
                    "the wheel topics discovered")
    yield proc, client, wheels, rec, path
    rec.close()
    next(gen, None)


def _next_id(wheels) -> int:
    """The number the node gives the next accepted wheel command."""
    return max((b.pass_id for b in wheels.batches()), default=0) + 1


def _in_process(config_path, cmd, **wheel):
    cfg = load_track_config(config_path)
    return run(cfg, pass_spec(cfg, DT, WheelParams(distance_m=3.0, **wheel), cmd))


def test_node_pass_equals_the_in_process_pass(node, config_path):
    # The node's PassSession and railpad-sim pass drive one engine (vehicle_pass.WheelPass)
    # with the same configuration, dt and command, one stepper.advance per step; the stream
    # carries float64 unchanged. So the contact force is the same to the last bit (asserted:
    # a difference would mean the stepping depends on how it is cut into pieces); the
    # displacements to 1e-12 (relative), room for a library change of summation order.
    proc, client, wheels, rec, _ = node
    cmd = WheelCommand(80e3, 30.0, 0.0)
    pid = _next_id(wheels)
    EXPECTED_LOG.append(f"wheel pass {pid} finished after 1000 steps")
    wheels.send(cmd)
    batches = wheels.wait_final(pid)
    (p,) = assemble_passes([("", b) for b in batches])
    assert p.complete and p.missing_steps == 0
    assert all(b.n_steps <= 200 for b in batches) and len(batches) >= 5
    ref = _in_process(config_path, cmd)
    assert p.steps.size == ref.n_steps == 1000
    np.testing.assert_array_equal(p.contact_force_N, ref.contact_force_N)
    np.testing.assert_allclose(p.rail_displacement_m, ref.rail_displacement_m, rtol=1e-12)
    np.testing.assert_allclose(p.wheel_displacement_m, ref.wheel_displacement_m, rtol=1e-12)
    np.testing.assert_array_equal(p.x_m, ref.wheel_x_m)
    # the node reports the pass's end in its status
    st = pass_statistics(p)
    client.wait_for(lambda: wheels.status.get("wheel_pass") == "finished", 10, "the status")
    s = wheels.status
    assert s["wheel_pass_id"] == str(pid)
    assert s["wheel_pass_step"] == s["wheel_pass_steps"] == "1000"
    assert float(s["wheel_peak_contact_force_N"]) == st.peak_contact_force_N
    assert "reached" in s["wheel_pass_end"]
    # and the fixed load runs on where it stood
    good = LoadCommand(0.0, 1.0, 150.0)
    client.send(good)
    client.wait_for(lambda: client.samples_for(good)[0].size > 0, what="load samples after")


def test_pass_is_paced_by_the_real_time_factor(node):
    # 1000 steps of 1e-4 s at real_time_factor 0.02 (the pass steps at about 1 ms a step: 5 %
    # of a core, kept on a loaded machine): 5 s of wall time, 5 batches of 200 steps each 1 s
    # apart. The node may fall behind, never run ahead: the first to the last batch take at
    # least 4 x 1 s less a chunk period (0.05 s) each side.
    from test_track_node import _set_params
    proc, client, wheels, rec, _ = node
    (ok,) = _set_params(client, NS, real_time_factor=0.02)
    assert ok.successful, ok.reason
    try:
        with client.lock:
            last_step = max(b.steps[-1] for b in client.batches)
        pid = _next_id(wheels)
        wheels.send(WheelCommand(80e3, 30.0, 0.0))
        client.wait_for(lambda: wheels.batches(pid), 30, "the first batch of the pass")
        # a load command meanwhile waits for the pass: the fixed-load track stands still
        # (checked once two more batches of the pass have come; the pace itself is the
        # runner's, on a fake clock: test_track_runner)
        good = LoadCommand(0.0, 1.0, 140.0)
        client.send(good)
        client.wait_for(lambda: len(wheels.batches(pid)) >= 3, 60, "two more batches")
        assert not any(b.final for b in wheels.batches(pid))
        assert client.samples_for(good)[0].size == 0
        wheels.wait_final(pid, timeout=60)
        client.wait_for(lambda: client.samples_for(good)[0].size > 0, what="the load after")
        with client.lock:
            steps = np.concatenate([b.steps for b in client.batches])
        # the load-point stream goes on from the step it stood at: no gap, nothing repeated
        assert steps[steps > last_step][0] == last_step + 1
        assert np.all(np.diff(steps) == 1)
    finally:
        _set_params(client, NS, real_time_factor=0.0)


def test_recorded_stream_is_analysed_per_pass(node, config_path, exe):
    import subprocess
    proc, client, wheels, rec, path = node
    cmd = WheelCommand(60e3, 40.0, 8.0)
    pid = _next_id(wheels)
    wheels.send(cmd)
    wheels.wait_final(pid)
    assert rec.flush()
    from railpad_sim.analysis.recorded import analyze_recording
    got = {s.pass_id: s for s in analyze_recording(path).passes}
    ref = _in_process(config_path, cmd)
    s = got[pid]
    assert s.complete and s.missing_steps == 0
    assert s.peak_contact_force_N == pytest.approx(ref.contact_force_N.max(), rel=1e-12)
    assert s.rms_contact_force_N == pytest.approx(
        np.sqrt(np.mean(ref.contact_force_N ** 2)), rel=1e-12)
    assert s.dynamic_amplification == pytest.approx(ref.contact_force_N.max() / 60e3, rel=1e-12)
    assert s.sleeper_passing_Hz == pytest.approx(40.0 / 0.6)
    p = subprocess.run([exe("railpad-sim"), "analyze", str(path)], capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 0 and "wheel passes" in p.stdout, p.stderr


def test_reset_ends_a_running_pass(node):
    # at real_time_factor 1 the pass (about 1 ms a step against 0.1 ms of simulated time) is
    # behind and steps flat out, a chunk period at a time: services are answered between, so
    # the reset lands long before the pass's 1000 steps are done
    from test_track_node import _set_params
    proc, client, wheels, rec, _ = node
    (ok,) = _set_params(client, NS, real_time_factor=1.0)
    assert ok.successful, ok.reason
    try:
        pid = _next_id(wheels)
        wheels.send(WheelCommand(80e3, 30.0, 0.0))
        client.wait_for(lambda: wheels.batches(pid), 30, "the first batch of the pass")
        assert client.call("reset").success
        batches = wheels.wait_final(pid, timeout=10)
    finally:
        _set_params(client, NS, real_time_factor=0.0)
    (p,) = assemble_passes([("", b) for b in batches])
    assert p.complete and p.missing_steps == 0 and 0 < p.steps.size < 1000
    client.wait_for(lambda: wheels.status.get("wheel_pass_id") == str(pid) and
                    wheels.status.get("wheel_pass") == "aborted", 10, "the status")
    assert wheels.status["wheel_pass_end"] == "reset"
    EXPECTED_LOG.append(f"wheel pass {pid} aborted after")


@pytest.mark.parametrize("cmd, text", [
    (WheelCommand(80e3, -5.0), "speed_m_s = -5.0 is not allowed"),
    (WheelCommand(80e3, 0.0), "speed_m_s = 0.0 is not allowed"),
    (WheelCommand(80e3, float("nan")), "speed_m_s = nan is not allowed"),
    (WheelCommand(80e3, 5e-324), "speed_m_s = 5e-324 is not allowed"),
    (WheelCommand(80e3, 1e308), "speed_m_s = 1e+308 is not allowed"),
    (WheelCommand(2e6, 30.0), "static_load_N = 2000000.0 is not allowed"),
    (WheelCommand(5e-324, 30.0), "static_load_N = 5e-324 is not allowed"),
    (WheelCommand(1e308, 30.0), "static_load_N = 1e+308 is not allowed"),
    (WheelCommand(float("nan"), 30.0), "static_load_N = nan is not allowed"),
    (WheelCommand(80e3, 30.0, 1e308), "start_m = 1e+308 is not allowed"),
])
def test_bad_wheel_commands_are_rejected_and_the_node_runs_on(node, cmd, text):
    proc, client, wheels, rec, _ = node
    before = len(wheels.batches())
    wheels.send(cmd)
    EXPECTED_LOG.append("wheel command rejected: " + text)
    good = LoadCommand(0.0, 1.0, 160.0 + len(EXPECTED_LOG))
    client.send(good)
    client.wait_for(lambda: client.samples_for(good)[0].size > 0, what="the next command")
    # the rejection itself is in the node's log (EXPECTED_LOG, checked when it stops)
    assert proc.poll() is None and len(wheels.batches()) == before, "accepted"


def test_a_sweep_records_a_pass_on_its_track_node(tmp_path):
    """The sweep_node's recording holds <ns>/wheel_command and <ns>/wheel_pass/samples once a
    pass runs on a driven track node (the channels are added with their first message), and
    analyze reports the pass beside the sweep's points. The pass (prescribed force, 0.3 m) halts
    the fixed load for well under the point timeout, its kernels' compile included."""
    import rclpy
    from geometry_msgs.msg import Vector3

    from railpad_sim.analysis.recorded import analyze_recording
    from railpad_sim.io.recording_reader import read_recording
    from railpad_sim.io.wire import wheels as ww
    from railpad_sim.ros import qos
    from test_sweep import RESTART, stop_all, sweep_node, track_node
    ns = private_namespace("wsweep")
    path = tmp_path / "sweep.mcap"
    tn = track_node(ns, RESTART, "wheel.model:=force", "wheel.distance_m:=0.3")
    sw = None
    if not rclpy.ok():
        rclpy.init()
    node = rclpy.create_node(f"wheel_sender_{id(path) % 10000}")
    try:
        pub = node.create_publisher(Vector3, f"{ns}/{ww.COMMAND_TOPIC}", qos.COMMAND)
        # long enough a sweep that the command lands while it runs (0 kN points from rest
        # take 0.1 to 1 s each here); the pass itself stops the sweep's points while it runs
        freqs = tuple(200.0 + 1.25 * i for i in range(240))
        end = time.monotonic() + 60
        # matched to the track node before the sweep starts: the sweep's points can take
        # less time than a new publisher's discovery
        while pub.get_subscription_count() < 1 and time.monotonic() < end:
            time.sleep(0.05)
        # the pass halts the fixed load, on a cold cache with the wheel-pass kernels' compile
        # (started at the first wheel command): a timeout that covers it
        sw = sweep_node(path, [ns], (0.0,), freqs, 120.0)
        samples = f"{ns}/{ww.SAMPLES_TOPIC}"
        # the track node and the sweep's recorder on the command, the recorder on the samples
        # (a reliable, volatile stream: a batch sent before the recorder matched is not its)
        while (pub.get_subscription_count() < 2 or node.count_subscribers(samples) < 1) \
                and time.monotonic() < end:
            time.sleep(0.05)
        assert pub.get_subscription_count() >= 2, sw.text
        time.sleep(0.5)                 # matched on the readers' side too (volatile QoS)
        pub.publish(ww.command_to_msg(WheelCommand(80e3, 30.0, 0.0)))
        code = sw.wait(300)
    finally:
        node.destroy_node()
        stop_all(sw, tn)
    assert code == 0, sw.text
    rec = read_recording(path)
    assert f"{ns}/{ww.COMMAND_TOPIC}" in rec.topics, (tn.text[-2000:], sw.text[-3000:])
    assert rec.topics[f"{ns}/{ww.COMMAND_TOPIC}"].message_count == 1
    assert f"{ns}/{ww.SAMPLES_TOPIC}" in rec.topics, tn.text
    run_ = analyze_recording(path)
    (s,) = run_.passes
    assert s.complete and s.missing_steps == 0 and s.static_load_N == 80e3
    assert s.dynamic_amplification == 1.0            # a prescribed force
    assert len(run_.points) == len(freqs) and f"[{len(freqs)}/{len(freqs)}]" in sw.text


VEHICLE_CONFIG = """\
/**/track_node:
  ros__parameters:
    track: {bays: 44}
    pad: {dynamic_model: nonlinear}
    integration: {dt_s: 1.0e-4}
    publish: {samples_per_message: 200}
    wheel: {vehicle: manchester_passenger, margin_bays: 3, distance_m: 0.6}
"""


def test_a_vehicle_pass_on_a_track_node(tmp_path):
    """wheel.vehicle on a live track_node: a wheel command rolls the Manchester vehicle (four
    wheelsets, their static loads from its suspension, the command's load unused), and the
    stream is the in-process pass of the same parameters to the last bit (one engine, as for
    independent wheels above)."""
    path = tmp_path / "track.yaml"
    path.write_text(VEHICLE_CONFIG)
    ns = private_namespace("vehicle")
    gen = running_track_node(executable("track_node"), ns, "--params-file", str(path),
                             "-p", "real_time_factor:=0.0")
    proc, client = next(gen)
    try:
        wheels = WheelChannel(client, ns)
        client.wait_for(lambda: wheels.pub.get_subscription_count() >= 1
                        and client.node.count_publishers(wheels.samples_topic) >= 1, 60,
                        "the wheel topics discovered")
        cmd = WheelCommand(1e3, 20.0, 0.0)
        wheels.send(cmd)
        (p,) = assemble_passes([("", b) for b in wheels.wait_final(1)])
        assert p.complete and p.contact_force_N.shape == (300, 4)
        cfg = load_track_config(str(path))
        params = WheelParams(vehicle="manchester_passenger", margin_bays=3, distance_m=0.6)
        ref = run(cfg, pass_spec(cfg, DT, params, cmd))
        np.testing.assert_array_equal(p.contact_force_N, ref.contact_force_N)
        client.wait_for(lambda: wheels.status.get("wheel_pass") == "finished", 10,
                        "the status")
        assert 1.0 < float(wheels.status["wheel_dynamic_amplification"]) < 1.05
    finally:
        next(gen, None)
