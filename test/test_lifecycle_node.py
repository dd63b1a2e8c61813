"""track_lifecycle_node, the installed executable, driven over the real lifecycle services
(lifecycle_msgs/srv/ChangeState, GetState) by a client process: configure, activate, deactivate
(hold), activate again, cleanup and shutdown; a transition the state machine does not allow is
refused with the standard answer (success false) and nothing is ended.

Synchronised on answers and messages only: a deactivation's marker is the status it publishes
at the step held (``holding`` true), after which every sample up to that step arrives and none
beyond it; the step count held is proven by the next activation's first batch starting right
after it."""
import signal

import numpy as np
import pytest

from railpad_sim.io.config import default_config_path
from ros_helpers import Client, private_namespace, start_node, stop_node, wait_future

# lifecycle_msgs/msg/State and Transition ids (the standard state machine)
UNCONFIGURED, INACTIVE, ACTIVE, FINALIZED = 1, 2, 3, 4
CONFIGURE, CLEANUP, ACTIVATE, DEACTIVATE = 1, 2, 3, 4
UNCONFIGURED_SHUTDOWN, INACTIVE_SHUTDOWN, ACTIVE_SHUTDOWN = 5, 6, 7
#: configure builds the model and compiles its stepper: a cold numba compile takes a minute
CONFIGURE_TIMEOUT_S = 600.0


class Lifecycle:
    """ChangeState / GetState clients of ``<ns>/track_node`` on a test Client's node."""

    def __init__(self, client: Client, ns: str):
        from lifecycle_msgs.srv import ChangeState, GetState
        self.ChangeState, self.GetState = ChangeState, GetState
        self.change = client.node.create_client(ChangeState, ns + "/track_node/change_state")
        self.get = client.node.create_client(GetState, ns + "/track_node/get_state")
        assert self.change.wait_for_service(timeout_sec=60.0), "no change_state service"
        assert self.get.wait_for_service(timeout_sec=60.0), "no get_state service"

    def state(self) -> int:
        fut = self.get.call_async(self.GetState.Request())
        assert wait_future(fut, 30.0), "get_state did not answer"
        return fut.result().current_state.id

    def transition(self, transition_id: int, timeout: float = 60.0) -> bool:
        req = self.ChangeState.Request()
        req.transition.id = transition_id
        fut = self.change.call_async(req)
        assert wait_future(fut, timeout), f"change_state {transition_id} did not answer"
        return fut.result().success


def _start(ns: str, *params: str) -> tuple:
    from conftest import executable
    proc = start_node(executable("track_lifecycle_node"), "--params-file",
                      default_config_path(), "-p", "real_time_factor:=0.0",
                      "-p", "publish.status_rate_Hz:=20.0", *params, ns=ns)
    client = Client(ns, clock_topic=ns + "/clock")
    return proc, client, Lifecycle(client, ns)


def _held(client: Client) -> int:
    """The step of the next status that says the node holds (a deactivation's marker)."""
    return int(client.status_after(lambda st: st["holding"] == "true", timeout=60.0,
                                   what="an inactive status")["step"])


def _steps(client: Client) -> np.ndarray:
    with client.lock:
        return np.concatenate([b.steps for b in client.batches])


def test_transitions_over_the_lifecycle_services():
    ns = private_namespace("lc")
    proc, client, lc = _start(ns)
    try:
        assert lc.state() == UNCONFIGURED
        # not allowed from unconfigured: the standard answer, the node lives on
        assert lc.transition(ACTIVATE) is False
        assert lc.state() == UNCONFIGURED and proc.poll() is None

        assert lc.transition(CONFIGURE, timeout=CONFIGURE_TIMEOUT_S)
        assert lc.state() == INACTIVE
        # the model is there (latched positions, a status at step 0), nothing steps
        client.wait_for(lambda: "pads/positions" in client.arrays, what="latched positions")
        assert _held(client) == 0
        with client.lock:
            assert client.batches == [] and client.clocks == [], "published while inactive"
        assert client.call("pause").success is False    # the services wait for activation

        assert lc.transition(ACTIVATE)
        assert lc.state() == ACTIVE
        client.wait_for(lambda: client.last_step() > 4000, timeout=60.0, what="samples")
        with client.lock:
            assert client.batches[0].steps[0] == 1, "stepped while inactive"

        assert lc.transition(DEACTIVATE)
        held = _held(client)
        client.wait_for(lambda: client.last_step() == held, what="every sample up to the hold")
        assert lc.state() == INACTIVE
        with client.lock:
            n_batches = len(client.batches)
        # two status windows later the node still stands at that step, and no sample came
        assert _held(client) == held and _held(client) == held
        with client.lock:
            assert len(client.batches) == n_batches and client.last_step() == held
        r = client.call("step")
        assert not r.success and "inactive" in r.message

        assert lc.transition(ACTIVATE)
        client.wait_for(lambda: len(client.batches) > n_batches, what="samples after activate")
        with client.lock:
            assert client.batches[n_batches].steps[0] == held + 1, "the step count moved"
        steps = _steps(client)
        assert np.array_equal(steps, np.arange(1, steps.size + 1)), "samples lost or repeated"

        assert lc.transition(DEACTIVATE) and lc.transition(CLEANUP)
        assert lc.state() == UNCONFIGURED
        assert lc.transition(DEACTIVATE) is False and proc.poll() is None
        # configure again builds anew: time starts at 0
        assert lc.transition(CONFIGURE, timeout=CONFIGURE_TIMEOUT_S)
        assert _held(client) == 0
        assert lc.transition(CLEANUP)
        lc.transition(UNCONFIGURED_SHUTDOWN)   # its answer may be lost as the process ends
        code = proc.wait(timeout=60.0)
    finally:
        client.close()
        code, out = stop_node(proc)
    assert code == 0 and "Traceback" not in out, out
    assert "shut down" in out, out


@pytest.mark.parametrize("how", ["transition", "signal"])
def test_shutdown_while_active_ends_cleanly(how):
    """From active, the shutdown transition (or SIGINT, as for the plain node) ends the process
    with exit code 0."""
    ns = private_namespace("lcs")
    proc, client, lc = _start(ns)
    try:
        assert lc.transition(CONFIGURE, timeout=CONFIGURE_TIMEOUT_S) and lc.transition(ACTIVATE)
        client.wait_for(lambda: client.last_step() > 0, timeout=60.0, what="samples")
        if how == "transition":
            req = lc.ChangeState.Request()
            req.transition.id = ACTIVE_SHUTDOWN
            lc.change.call_async(req)          # the answer may be lost as the process ends
            proc.wait(timeout=60.0)
    finally:
        client.close()
        code, out = stop_node(proc, signal.SIGINT)
    assert code == 0 and "Traceback" not in out, out


def test_plain_track_node_is_not_managed(exe):
    """The default executable stays the plain node: stepping at once, no lifecycle services."""
    ns = private_namespace("lcp")
    proc = start_node(exe("track_node"), "-p", "real_time_factor:=0.0", ns=ns)
    client = Client(ns, clock_topic=ns + "/clock")
    try:
        client.wait_connected(timeout=120.0)

        def names():
            return {s for s, _ in client.node.get_service_names_and_types()}
        client.wait_for(lambda: f"{ns}/track_node/reset" in names(), what="its services")
        assert f"{ns}/track_node/change_state" not in names()
    finally:
        client.close()
        code, out = stop_node(proc)
    assert code == 0 and "Traceback" not in out, out


def test_outputs_made_while_active_are_enabled():
    """In process, no executor: a publisher the node makes while active (publish.visualization
    set at run time) is enabled at once, and disabled with the others at deactivate; cleanup
    destroys what configure made and leaves the lifecycle services."""
    import rclpy
    from rclpy.lifecycle import TransitionCallbackReturn
    from rclpy.parameter import Parameter

    from railpad_sim.ros.track_lifecycle import TrackLifecycleNode
    context = rclpy.Context()      # its own: this process's test clients hold the default one
    with rclpy.init(context=context, args=["--ros-args", "-r",
                                           f"__ns:={private_namespace('lci')}"]):
        node = TrackLifecycleNode(context=context)
        try:
            services = {s.srv_name for s in node.services}
            assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
            assert node.trigger_activate() == TransitionCallbackReturn.SUCCESS and node.active
            assert node.pub_view is None and node.pub_samples.is_activated
            node.set_parameters([Parameter("publish.visualization", value=True)])
            assert node.pub_view is not None
            assert all(p.is_activated for p in node.pub_view)
            node.trigger_deactivate()
            assert not node.active and not any(p.is_activated for p in node.pub_view)
            node.trigger_cleanup()
            assert node.runner is None and {s.srv_name for s in node.services} == services
            assert not any(p.topic_name.endswith("rail/markers") for p in node.publishers)
        finally:
            node.stepping.stop()
            node.destroy_node()


def test_a_model_that_cannot_be_built_fails_configure_and_the_node_lives_on():
    """In process: configure with a missing features file, then with a load that lifts the
    rail off, fails (FAILURE: still unconfigured, the reason logged); corrected parameters,
    set while unconfigured, configure."""
    import rclpy
    from rclpy.lifecycle import TransitionCallbackReturn
    from rclpy.parameter import Parameter

    from railpad_sim.ros.track_lifecycle import TrackLifecycleNode
    context = rclpy.Context()
    with rclpy.init(context=context, args=[
            "--ros-args", "-r", f"__ns:={private_namespace('lcf')}",
            "-p", "track.features_file:=/nonexistent/features.yaml"]):
        node = TrackLifecycleNode(context=context)
        try:
            assert node.trigger_configure() == TransitionCallbackReturn.FAILURE
            assert node.runner is None
            (bad,) = node.set_parameters([Parameter("track.bays", value=7)])
            assert not bad.successful and "track.bays" in bad.reason     # checked unconfigured
            assert all(r.successful for r in node.set_parameters([
                Parameter("track.features_file", value=""),
                Parameter("load.static_N", value=-1e6)]))
            assert node.trigger_configure() == TransitionCallbackReturn.FAILURE  # lifts off
            node.set_parameters([Parameter("load.static_N", value=50e3)])
            assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
            assert node.sim.command.static_load_N == 50e3 and node.sim.step == 0
        finally:
            node.stepping.stop()
            node.destroy_node()
