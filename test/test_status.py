"""track_node's health and state: the ROS-free status builder (railpad_sim.sweep.track_status)
and, over DDS, ``~/status`` and ``/diagnostics`` of a running track_node."""
import threading

import pytest

from railpad_sim.model.pad_dynamics import PadDynamics
from railpad_sim.model.track import Geometry
from railpad_sim.solve.track_config import TrackConfig
from railpad_sim.sweep import track_status as status
from railpad_sim.sweep.simulation import LoadCommand, TrackSimulation
from ros_helpers import private_namespace, running_track_node

DT = 2e-5


def nonlinear_sim(bays=20, tau=5e-3, command=LoadCommand(50e3, 0.0, 0.0)):
    return TrackSimulation(TrackConfig(geometry=Geometry(bays=bays), pad_dynamics=PadDynamics(
        dynamic_model="nonlinear", relaxation_time_s=tau)), DT, command=command)


def test_linearised_status_has_the_common_keys_only():
    sim = TrackSimulation(TrackConfig(geometry=Geometry(bays=20)), DT,
                          command=LoadCommand(50e3, 1e3, 100.0))
    sim.advance(100)
    st = status.StatusTracker().update(sim, paused=False, holding=False, real_time_factor=1.0,
                                       wanted_real_time_factor=1.0)
    v = st.as_dict()
    assert tuple(v) == status.COMMON_KEYS
    assert st.level == status.OK and st.message == "running"
    assert float(v["sim_time_s"]) == pytest.approx(100 * DT) and v["step"] == "100"
    assert (float(v["static_load_N"]), float(v["amplitude_N"]), float(v["frequency_Hz"])) == \
        (50e3, 1e3, 100.0)
    assert v["pad_model"] == "linearised" and v["paused"] == "false"
    assert v["last_convergence_failure"] == ""


def test_real_time_factor_warns_only_when_measured_and_running():
    sim = TrackSimulation(TrackConfig(geometry=Geometry(bays=20)), DT)
    tr = status.StatusTracker()
    kw = dict(real_time_factor=0.5, wanted_real_time_factor=1.0)
    st = tr.update(sim, paused=False, holding=False, **kw)
    assert st.level == status.WARN and "cannot reach real_time_factor 1" in st.message
    assert tr.update(sim, paused=False, holding=False, rtf_measured=False, **kw).level == \
        status.OK
    assert tr.update(sim, paused=False, holding=True, **kw).message == "holding (settled)"
    st = tr.update(sim, paused=True, holding=False, **kw)
    assert st.level == status.OK and st.message == "paused"
    # as fast as possible (0): nothing to reach
    assert tr.update(sim, paused=False, holding=False, real_time_factor=3.0,
                     wanted_real_time_factor=0.0).level == status.OK


def test_convergence_failure_is_an_error():
    sim = TrackSimulation(TrackConfig(geometry=Geometry(bays=20)), DT)
    failure = "time step 7 (t = 1.4e-4 s, sub-step 1 of 2) did not converge"
    st = status.StatusTracker().update(sim, paused=True, holding=False, real_time_factor=0.0,
                                       wanted_real_time_factor=1.0, failure=failure,
                                       failed=True)
    assert st.level == status.ERROR and failure in st.message and "\n" not in st.message
    assert st.as_dict()["last_convergence_failure"] == failure
    # after a reset / resume the failure is still reported, the level is not an error
    st = status.StatusTracker().update(sim, paused=False, holding=False, real_time_factor=1.0,
                                       wanted_real_time_factor=1.0, failure=failure)
    assert st.level == status.OK and st.as_dict()["last_convergence_failure"] == failure


def test_nonlinear_newton_counters_over_the_window():
    sim = nonlinear_sim()
    tr = status.StatusTracker()
    v = tr.update(sim, paused=False, holding=False, real_time_factor=1.0,
                  wanted_real_time_factor=1.0).as_dict()
    assert tuple(v) == status.KEYS and v["pad_model"] == "nonlinear"
    assert v["newton_iterations_per_substep"] == "0.0"     # no step yet
    st = sim.stepper
    sim.apply(LoadCommand(60e3, 0.0, 0.0))
    it0, n0 = st.n_iterations, st.n_steps
    sim.advance(200)
    v = tr.update(sim, paused=False, holding=False, real_time_factor=1.0,
                  wanted_real_time_factor=1.0).as_dict()
    assert sim.stepper is st
    per = (st.n_iterations - it0) / (2 * (st.n_steps - n0))
    assert float(v["newton_iterations_per_substep"]) == pytest.approx(per) and per >= 1
    assert int(v["newton_max_substep_iterations"]) == st.max_substep_iterations >= 1
    assert float(v["newton_last_residual_N"]) == st.last_residual_N
    assert int(v["refactorizations"]) == st.n_factorizations >= 1
    assert v["pad_separations"] == "0" and v["pads_separated_now"] == "0"
    assert v["pad_law_extrapolation"] == ""


def test_lift_off_is_reported_as_separations():
    # 20 bays, 50 kN + 120 kN at 50 Hz (the verification's "damped large harmonic"): the
    # middle pads lift off once a cycle; the status counts the separations and, while pads are
    # off, warns; the law is also used beyond its fitted preloads (up to ~110 kN)
    sim = nonlinear_sim()
    sim.apply(LoadCommand(50e3, 120e3, 50.0))
    tr = status.StatusTracker()
    seen_separated = None
    for _ in range(200):
        sim.advance(10)
        if sim.pads.separated and seen_separated is None:
            seen_separated = tr.update(sim, paused=False, holding=False, real_time_factor=1.0,
                                       wanted_real_time_factor=1.0)
    assert seen_separated is not None
    assert seen_separated.level == status.WARN and "pad(s) separated" in seen_separated.message
    assert int(seen_separated.as_dict()["pads_separated_now"]) >= 1
    v = tr.update(sim, paused=False, holding=False, real_time_factor=1.0,
                  wanted_real_time_factor=1.0).as_dict()
    assert int(v["pad_separations"]) == sim.pads.separations > 0
    assert "fitted" in v["pad_law_extrapolation"]


# -- over DDS -------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def status_node():
    from conftest import executable
    yield from running_track_node(executable("track_node"), private_namespace("st"),
                                  "-p", "real_time_factor:=0.0", "-p", "track.bays:=20",
                                  "-p", "pad.dynamic_model:=nonlinear",
                                  "-p", "publish.status_rate_Hz:=10.0",
                                  "-p", "load.static_N:=40000.0")


def test_track_node_publishes_status_and_diagnostics(status_node):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    from railpad_sim.ros import qos
    proc, client = status_node
    ns = client.pub.topic_name.rsplit("/", 1)[0]
    name = ns + "/track_node"
    got = {"status": [], "diagnostics": []}
    lock = threading.Lock()

    def on_status(msg):
        with lock:
            got["status"].append(msg)

    def on_diag(msg):
        with lock:
            got["diagnostics"] += [s for s in msg.status if s.name == name]

    client.node.create_subscription(DiagnosticStatus, name + "/status", on_status, qos.STATUS)
    client.node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, qos.STATUS)
    cmd = LoadCommand(60e3, 0.0, 0.0)
    client.send(cmd)

    def latest(kind):
        with lock:
            return {kv.key: kv.value for kv in got[kind][-1].values} if got[kind] else {}

    for kind in ("status", "diagnostics"):
        client.wait_for(lambda kind=kind: latest(kind).get("static_load_N") == "60000.0", 60,
                        f"{kind} with the new load")
    for kind in ("status", "diagnostics"):
        v = latest(kind)
        assert tuple(v) == status.KEYS + status.COMMAND_KEYS
        assert v["pad_model"] == "nonlinear" and v["paused"] == "false"
        assert float(v["sim_time_s"]) == pytest.approx(int(v["step"]) * 2.5e-5)
        assert int(v["step"]) > 0 and float(v["real_time_factor"]) >= 0
        assert float(v["newton_iterations_per_substep"]) >= 0
        assert v["real_time_factor_wanted"] == "0.0"
    with lock:
        msg = got["diagnostics"][-1]
    assert msg.level in (DiagnosticStatus.OK, DiagnosticStatus.WARN) and msg.message
    assert client.call("pause").success
    client.wait_for(lambda: latest("status").get("paused") == "true", 30, "paused status")
    with lock:
        assert got["status"][-1].message == "paused"
    assert client.call("resume").success
