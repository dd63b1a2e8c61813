"""A sample subscriber that falls behind the track_node is told by the step numbers: the gap
check of railpad_sim.io.wire (what the sweep_node, replay, analyze and rs.read_recording use) in
a subscriber of the user's own, over DDS against the real track_node."""
import threading
import time

from railpad_sim.io.config import default_config_path
from railpad_sim.io.wire import samples
from ros_helpers import private_namespace, start_node, stop_node

NS = private_namespace("gap")


def test_a_slow_subscriber_sees_every_lost_sample_as_a_gap():
    """track_node as fast as it can (real_time_factor 0), batches of 100 steps, history 5;
    a reliable subscriber of depth 5 that takes 20 ms a batch falls behind and loses batches:
    the gap check names them, and received + lost = every step from its first to its last."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import Float64MultiArray

    from conftest import executable
    from railpad_sim.ros import qos
    proc = start_node(executable("track_node"), "--params-file", default_config_path(),
                      "-p", "real_time_factor:=0.0", "-p", "publish.samples_per_message:=100",
                      "-p", "publish.qos_depth:=5", ns=NS)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("slow_subscriber", context=ctx)
    check = samples.GapCheck()
    got = {"batches": 0, "samples": 0, "first": None, "last": None, "events": []}
    lock = threading.Lock()

    def on_samples(raw):
        b = samples.from_cdr(raw)
        with lock:
            gap = check.add("samples", b)
            if gap is not None:
                got["events"].append(gap)
            got["batches"] += 1
            got["samples"] += b.displacement_m.size
            got["first"] = b.first_step if got["first"] is None else got["first"]
            got["last"] = b.last_step
        time.sleep(0.02)            # a slow consumer

    node.create_subscription(Float64MultiArray, NS + "/load_point/samples", on_samples,
                             qos.samples(5), raw=True)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    try:
        end = time.monotonic() + 60
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
            with lock:
                if got["batches"] >= 150 and check.lost > 0:
                    break
        with lock:
            events, lost = list(got["events"]), check.lost
            span = got["last"] - got["first"] + 1
            received = got["samples"]
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        code, out = stop_node(proc)
    assert code == 0 and "Traceback" not in out, out
    assert lost > 0, "the slow subscriber lost nothing: not slow enough to show a gap"
    assert all(e.missing > 0 for e in events), [e.describe() for e in events]
    # every step accounted for: what arrived and what the gaps name
    assert received + lost == span
    assert "sample(s) lost" in events[0].describe()
