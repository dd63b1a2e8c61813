"""Fault cases of issue 31 from another participant on the domain: malformed messages on the
topics sweep_node reads. Logged with conftest.record_fault (test_faults.py)."""
from conftest import record_fault
from ros_helpers import Client, private_namespace

#: 16 bytes that are no message of any of these types (a CDR header, then garbage lengths)
MALFORMED = b"\x00\x01\x00\x00" + b"\xff" * 12


def test_malformed_messages_do_not_stop_the_sweep(tmp_path):
    """16 malformed bytes on /parameter_events (or the status or samples topics) raised an
    RMWError traceback in sweep_node: the sweep aborted, and the bad message was recorded,
    after which rosbags failed on the file."""
    from diagnostic_msgs.msg import DiagnosticStatus
    from rcl_interfaces.msg import ParameterEvent
    from rclpy.qos import qos_profile_parameter_events
    from std_msgs.msg import Float64MultiArray

    from railpad_sim.io.recording_reader import read_recording
    from railpad_sim.ros import qos
    from test_sweep import RESTART, results_of, sweep_node, track_node
    ns = private_namespace("malformed")
    mcap = tmp_path / "malformed.mcap"
    freqs = tuple(range(100, 1000, 10))
    # paced at half real time (a sweep of ~9 s however fast the machine): the pause lands in it
    tn = track_node(ns, RESTART, "real_time_factor:=0.5")
    client = Client(ns, clock_topic=ns + "/clock")
    node = client.node
    pubs = {"/parameter_events": node.create_publisher(ParameterEvent, "/parameter_events",
                                                       qos_profile_parameter_events),
            f"{ns}/track_node/status": node.create_publisher(
                DiagnosticStatus, f"{ns}/track_node/status", qos.STATUS),
            f"{ns}/load_point/samples": node.create_publisher(
                Float64MultiArray, f"{ns}/load_point/samples", qos.samples(100))}
    sw = sweep_node(mcap, [ns], loads=(0.0,), freqs=freqs, timeout=30.0)
    try:
        sw.wait_for(rf"\[([3-9]|[1-9][0-9])/{len(freqs)}\]", timeout=120)
        # the track_node paused: the sweep waits for its point (however fast the machine)
        assert client.call("pause").success
        for topic, pub in pubs.items():
            client.wait_for(lambda p=pub: p.get_subscription_count() > 0, 60,
                            f"a reader of {topic}")
            for attempt in range(6):        # again if it reached no reader (still matching)
                pub.publish(MALFORMED)
                try:
                    # the samples topic's reader drops a stranger's message before decoding
                    sw.wait_for(rf"{topic}: 1 message\(s\) from node \S+, not \S+, ignored"
                                if "samples" in topic else
                                rf"{topic}: malformed message 1 ignored", timeout=10)
                    break
                except AssertionError:
                    if attempt == 5 or sw.p.poll() is not None:
                        raise
        assert client.call("resume").success
        code = sw.wait(180)
    finally:
        client.close()
        sw.stop()
        tn.stop()
    assert code == 0 and "Traceback" not in sw.text, sw.text[-3000:]
    rec = read_recording(mcap)
    assert not [w for w in rec.warnings if "cannot decode" in w], rec.warnings
    assert len(results_of(rec)) == len(freqs)
    for topic in pubs:
        assert all(m.data != MALFORMED for m in rec.messages_on(topic)), topic
    record_fault("16 malformed bytes on /parameter_events, ~/status and load_point/samples "
                 "mid-sweep (ignored, counted, not recorded)", True)


def test_forged_sample_batches_are_neither_used_nor_recorded(tmp_path):
    """Well-formed sample batches published on the load-point samples topic by another
    participant, continuing each point's steps, used to be taken as the track's: the points
    at or below 50 Hz came out 5x off, "recording complete", rc 0, and analyze reproduced
    them. Only the track_node's own publisher is taken now (railpad_sim.sweep.stream_sources):
    every point equals the core's batched run (to 1e-8, as in test_sweep) and the recording
    holds no forged batch."""
    import threading

    import numpy as np
    import pytest
    from std_msgs.msg import Float64MultiArray

    from railpad_sim.io.config import load_track_config
    from railpad_sim.io.recording_reader import read_recording
    from railpad_sim.io.wire import samples as wire_samples
    from railpad_sim.ros import qos
    from railpad_sim.solve.linear import linearise
    from railpad_sim.solve.static import solve_static
    from railpad_sim.solve.steady import SettlingCriteria, batched_steady_state
    from test_sweep import DT, RESTART, by_point, results_of, sweep_node, track_node
    FORGED = 1e-3          # m: no load-point displacement of a 1 N load comes near it
    ns = private_namespace("forged")
    mcap = tmp_path / "forged.mcap"
    freqs = tuple(float(f) for f in range(20, 120, 5))
    # paced at 0.2x real time: the sweep lasts its ~3 simulated seconds x 5 however fast the
    # machine, so the forger is in it
    tn = track_node(ns, RESTART, "real_time_factor:=0.2")
    client = Client(ns, clock_topic=ns + "/clock")
    pub = client.node.create_publisher(Float64MultiArray, f"{ns}/load_point/samples",
                                       qos.samples(100))
    forged, stop = [0], threading.Event()

    def forge():
        """Continuations of the track_node's stream: after its latest batch (or our own
        last), 50 steps each 10 ms, under the same command."""
        last = None
        while not stop.is_set():
            with client.lock:
                real = [b for b in client.batches if b.displacement_m[:1].tolist() != [FORGED]]
            if real and (last is None or real[-1].last_step > last.last_step):
                last = real[-1]
            if last is not None:
                last = wire_samples.SampleBatch(last.last_step + 1, last.dt_s,
                                                last.load_start_step, last.command,
                                                np.full(50, FORGED))
                pub.publish(wire_samples.to_msg(last))
                forged[0] += 1
            stop.wait(0.01)
    client.wait_for(lambda: pub.get_subscription_count() > 0, 60, "the forger's publisher matched")
    forger = threading.Thread(target=forge, daemon=True)
    forger.start()
    sw = sweep_node(mcap, [ns], loads=(0.0,), freqs=freqs, timeout=60.0)
    try:
        code = sw.wait(180)
    finally:
        stop.set()
        forger.join(5)
        client.close()
        sw.stop()
        tn.stop()
    assert code == 0, sw.text[-3000:]
    assert forged[0] > 0
    assert "from other publishers than its track_node ignored" in sw.text, sw.text[-3000:]
    rec = read_recording(mcap)
    batches = [wire_samples.from_cdr(m.data) for m in rec.messages_on(f"{ns}/load_point/samples")]
    assert batches and not any(np.any(b.displacement_m == FORGED) for b in batches)
    res = by_point(results_of(rec))
    cfg = load_track_config()
    lin = linearise(cfg.model(), solve_static(cfg.model(), 0.0, cfg.newton))
    for f, ss in zip(freqs, batched_steady_state(lin, freqs, DT, SettlingCriteria())):
        r = res[(0.0, f)]
        assert r["amplitude_m_per_N"] == pytest.approx(ss.amplitude_m_per_N, rel=1e-8), f
        assert r["phase_deg"] == pytest.approx(ss.phase_deg, abs=1e-7), f
    record_fault(f"{forged[0]} forged sample batches continuing the track_node's steps "
                 "(ignored by publisher id, not recorded)", True)


def test_a_restart_from_rest_change_mid_sweep_fails_its_points(tmp_path):
    """command.restart_from_rest = false set by a peer mid-sweep: every later point started
    from the last one's motion (3.7e-4 off against the documented 1e-8), rc 0."""
    from railpad_sim.io.recording_reader import read_recording
    from test_sweep import RESTART, results_of, sweep_node, track_node
    from test_track_node import _set_params
    ns = private_namespace("rfr")
    mcap = tmp_path / "rfr.mcap"
    freqs = tuple(range(100, 1000, 2))
    tn = track_node(ns, RESTART)
    sw = sweep_node(mcap, [ns], loads=(0.0,), freqs=freqs, timeout=20.0)
    client = Client(ns, clock_topic=ns + "/clock")
    try:
        sw.wait_for(rf"\[([3-9]|[1-9][0-9])/{len(freqs)}\]", timeout=120)
        (ok,) = _set_params(client, ns, **{"command.restart_from_rest": False})
        assert ok.successful, ok.reason
        code = sw.wait(120)
    finally:
        client.close()
        sw.stop()
        tn.stop()
    assert code == 1, sw.text[-3000:]
    assert "changed its model during the sweep (command.restart_from_rest = False" in sw.text
    done = len(results_of(read_recording(mcap)))
    assert 3 <= done < len(freqs)
    record_fault(f"set_parameters command.restart_from_rest = false mid-sweep "
                 f"({len(freqs) - done} point(s) failed, named)", True)


def test_a_wheel_parameter_change_mid_speed_sweep_fails_its_points(tmp_path, exe):
    """wheel.mass_kg = 5000 mid speed-sweep: the dynamic amplification at 70 m/s went from
    1.0657 to 1.2413, rc 0 (wheel.* was not among the watched parameters)."""
    from railpad_sim.io.recording_reader import read_recording
    from railpad_sim.io.wire import results as wire_results
    from test_sweep import CONFIG as PACKAGED
    from test_sweep import Proc, ros_list, stop_all
    from test_track_node import _set_params
    from test_wheel_node import CONFIG as TRACK  # 40 bays, dt 1e-4 s, 3 m passes
    track_yaml = tmp_path / "track.yaml"
    track_yaml.write_text(TRACK)
    ns = private_namespace("wfp")
    mcap = tmp_path / "wheel.mcap"
    speeds = [float(v) for v in range(10, 70, 2)]
    # real time (not as fast as possible): the 30 passes take ~3 s of simulated time, so the
    # change set after the second one lands mid-sweep on any machine (a slow one only takes
    # longer); at real_time_factor 0 an idle machine ran all 30 in 2.5 s, before the change
    tn = Proc([exe("track_node"), "--ros-args", "--params-file", str(track_yaml),
               "-p", "real_time_factor:=1.0", "-r", f"__ns:={ns}"])
    sw = Proc([exe("sweep_node"), "--ros-args", "--params-file", PACKAGED,
               "-p", f"static_loads_N:={ros_list([80e3])}",
               "-p", f"speeds_m_s:={ros_list(speeds)}",
               "-p", f"track_namespaces:={ros_list([ns])}", "-p", "point_timeout_s:=40.0",
               "-p", f"output.mcap_path:={mcap}"])
    client = Client(ns, clock_topic=ns + "/clock")
    try:
        sw.wait_for(rf"\[([2-9]|[1-9][0-9])/{len(speeds)}\]", timeout=120)
        (ok,) = _set_params(client, ns, **{"wheel.mass_kg": 5000.0})
        assert ok.successful, ok.reason
        code = sw.wait(120)
    finally:
        client.close()
        stop_all(sw, tn)
    assert code == 1, sw.text[-3000:]
    assert "changed its model during the sweep (wheel.mass_kg = 5000.0" in sw.text, sw.text
    done = len(read_recording(mcap).messages_on("/" + wire_results.PASS_TOPIC))
    assert 2 <= done < len(speeds)
    record_fault(f"set_parameters wheel.mass_kg = 5000 mid speed-sweep ({len(speeds) - done} "
                 "pass(es) failed, named)", True)
