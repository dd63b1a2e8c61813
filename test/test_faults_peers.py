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
    tn = track_node(ns, RESTART)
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
        for topic, pub in pubs.items():
            client.wait_for(lambda p=pub: p.get_subscription_count() > 0, 60,
                            f"a reader of {topic}")
            for attempt in range(6):        # again if it reached no reader (still matching)
                pub.publish(MALFORMED)
                try:
                    sw.wait_for(rf"{topic}: malformed message 1 ignored", timeout=10)
                    break
                except AssertionError:
                    if attempt == 5 or sw.p.poll() is not None:
                        raise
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

