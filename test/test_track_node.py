"""track_node as a separate process on an isolated ROS domain, driven by a client process."""
import os
import signal

import numpy as np
import pytest

from railpad_sim.io.config import default_config_path, load_track_config
from railpad_sim.model.track import Geometry, TrackModel
from railpad_sim.solve.frequency import fe_receptance
from railpad_sim.solve.linear import linearise
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.steady import fit_harmonic
from railpad_sim.sweep.simulation import LoadCommand
from ros_helpers import (
    Client,
    private_namespace,
    running_track_node,
    start_node,
    stop_node,
    udp_bound_addresses,
    wait_future,
)

DT = 2.5e-5
NS = private_namespace()


@pytest.fixture(scope="module")
def node(request):
    from conftest import executable
    def only_relinearising_at_info(out):
        # dozens of commands were sent: at INFO only those that re-linearised (a new P0)
        commands = [line for line in out.splitlines() if "load P0" in line]
        assert all("re-linearised" in line for line in commands), commands
    yield from running_track_node(executable("track_node"), NS, "--params-file",
                                  default_config_path(), "-p", "real_time_factor:=0.0",
                                  "-p", "step.count:=50", check_output=only_relinearising_at_info)


def measure(client, cmd, periods_settle=12, periods_fit=4):
    """Send ``cmd`` and fit the load-point samples after ``periods_settle`` periods."""
    client.send(cmd)
    spp = round(1.0 / (cmd.frequency_Hz * DT))
    need = (periods_settle + periods_fit) * spp
    client.wait_for(lambda: client.samples_for(cmd)[0].size >= need, timeout=120,
                    what=f"{need} samples under {cmd}")
    steps, y, first = client.samples_for(cmd)
    assert np.all(np.diff(steps) == 1), "samples lost or out of order"
    rel = (steps - first.load_start_step)
    sel = (rel > periods_settle * spp) & (rel <= (periods_settle + periods_fit) * spp)
    z, _ = fit_harmonic(rel[sel] * DT, y[sel], cmd.frequency_Hz)
    return z / cmd.amplitude_N


def test_under_localhost_every_udp_socket_is_on_loopback(monkeypatch):
    """Issue 31 item 11: ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (conftest) confined discovery
    but the node bound UDP on 0.0.0.0 and the external address, so a participant on that
    interface could read ~/status. With the packaged Fast DDS profile every UDP socket the node
    holds is bound to 127.0.0.1 (or ::1), and it still answers a client on this machine."""
    from conftest import executable
    from railpad_sim.ros import FASTDDS_RMWS
    if os.environ.get("RMW_IMPLEMENTATION", "") not in FASTDDS_RMWS:
        pytest.skip("the loopback profile is Fast DDS's; another RMW is left alone")
    for name in ("FASTDDS_DEFAULT_PROFILES_FILE", "FASTRTPS_DEFAULT_PROFILES_FILE",
                 "SKIP_DEFAULT_XML_FILE", "ROS_STATIC_PEERS"):
        monkeypatch.delenv(name, raising=False)
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    ns = private_namespace("loopback")
    proc = start_node(executable("track_node"), "-p", "real_time_factor:=0.0", ns=ns)
    client = Client(ns, clock_topic=ns + "/clock")
    try:
        client.wait_connected(timeout=300)
        client.status_after(what="~/status")            # it answers on this machine
        bound = udp_bound_addresses(proc.pid)
    finally:
        client.close()
        code, out = stop_node(proc)
    assert code == 0, out
    assert bound, "no UDP socket found: the listing itself is broken"
    outside = sorted(b for b in bound if b[0] not in ("127.0.0.1", "::1"))
    assert not outside, f"UDP bound off loopback: {outside} (all: {sorted(bound)})"


def test_loopback_profile_only_for_localhost_and_fast_dds_and_no_profile_of_the_users():
    from railpad_sim.ros import confine_transports
    base = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    env = dict(base)
    profile = confine_transports(env)
    assert profile and os.path.isfile(profile) and profile.endswith("fastdds_localhost.xml")
    assert env == {"FASTDDS_DEFAULT_PROFILES_FILE": profile,
                   "ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT"}
    for extra in ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"},
                  {"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"},
                  {"FASTDDS_DEFAULT_PROFILES_FILE": "/mine.xml"},
                  {"FASTRTPS_DEFAULT_PROFILES_FILE": "/mine.xml"},
                  {"ROS_STATIC_PEERS": "192.0.2.7"}):
        env = {**base, **extra}
        assert confine_transports(env) is None and env == {**base, **extra}, extra
    env = {**base, "RMW_IMPLEMENTATION": "rmw_fastrtps_cpp"}
    assert confine_transports(env) == profile


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signals_end_the_node_cleanly(sig):
    from conftest import executable
    ns = private_namespace("sig")
    proc = start_node(executable("track_node"), "-p", "real_time_factor:=0.0", ns=ns)
    # signalled once it steps (a fixed sleep could land inside a slow start-up's imports)
    client = Client(ns, clock_topic=ns + "/clock")
    try:
        client.wait_connected(timeout=90.0)
    finally:
        client.close()
    code, out = stop_node(proc, sig)
    assert code == 0 and "Traceback" not in out, out


def _set_params(client, ns=NS, messages=(), **values):
    """SetParameters of ``values`` (Python values) and ``messages`` (rcl_interfaces
    Parameter messages, as ``ros2 param load`` sends them)."""
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    cli = client.node.create_client(SetParameters, ns + "/track_node/set_parameters")
    assert cli.wait_for_service(timeout_sec=10)
    req = SetParameters.Request(parameters=list(messages))
    for name, v in values.items():
        pv = ParameterValue()
        if isinstance(v, bool):
            pv.type, pv.bool_value = ParameterType.PARAMETER_BOOL, v
        elif isinstance(v, str):
            pv.type, pv.string_value = ParameterType.PARAMETER_STRING, v
        elif isinstance(v, int):
            pv.type, pv.integer_value = ParameterType.PARAMETER_INTEGER, v
        else:
            pv.type, pv.double_value = ParameterType.PARAMETER_DOUBLE, float(v)
        req.parameters.append(Parameter(name=name, value=pv))
    fut = cli.call_async(req)
    assert wait_future(fut, 20), "set_parameters did not answer"
    return fut.result().results


def _get_params(client, names, ns=NS):
    from rcl_interfaces.srv import GetParameters
    from rclpy.parameter import parameter_value_to_python
    cli = client.node.create_client(GetParameters, ns + "/track_node/get_parameters")
    assert cli.wait_for_service(timeout_sec=10)
    fut = cli.call_async(GetParameters.Request(names=list(names)))
    assert wait_future(fut, 20), "get_parameters did not answer"
    return dict(zip(names, (parameter_value_to_python(v) for v in fut.result().values)))


@pytest.mark.parametrize("arg, field", [
    ("command.restart_from_rest:=3", "command.restart_from_rest = 3 is not allowed: true or false"),
    ("track.elements_per_bay:=1.5", "track.elements_per_bay = 1.5 is not allowed: an integer"),
    ("real_time_factor:=-1.0", "real_time_factor = -1.0 is not allowed: a finite number >= 0"),
    ("publish.end_batch_when_settled:=3",
     "publish.end_batch_when_settled = 3 is not allowed: true or false"),
    ("settling.tolerance:=-1.0", "settling.tolerance = -1.0 is not allowed:"),
    ("command.hold_when_settled_s:=-0.5",
     "command.hold_when_settled_s = -0.5 is not allowed: a finite number >= 0"),
])
def test_bad_start_up_parameter_is_one_line_naming_the_field(arg, field):
    from conftest import one_line_error
    line = one_line_error("track_node", arg, 1)
    assert line.startswith(f"track_node: error: {field}"), line


def test_a_namespaced_node_reads_the_parameters_file(tmp_path):
    # the file's /**/track_node section applies in any namespace (as sweeps with several nodes
    # need); a custom file changes the model
    from conftest import executable
    text = open(default_config_path()).read().replace("bays: 200", "bays: 40")
    assert "bays: 40" in text
    cfg = tmp_path / "track40.yaml"
    cfg.write_text(text)
    ns = private_namespace("cfg")
    proc = start_node(executable("track_node"), "--params-file", str(cfg),
                      "-p", "real_time_factor:=0.0", ns=ns)
    client = Client(ns, clock_topic=ns + "/clock")
    try:
        client.wait_for(lambda: "pads/positions" in client.arrays, timeout=90.0,
                        what="latched positions")
        assert client.arrays["pads/positions"].size == 41
        client.wait_connected(timeout=300)      # stopped once it steps, not mid-compile
    finally:
        client.close()
        code, out = stop_node(proc)
    assert code == 0, out


def _paced_node(ns: str, real_time_factor: float, status_rate_Hz: float):
    """A track_node at ``real_time_factor`` in namespace ``ns`` (a name: made private), a
    client, and the list its status/real_time_factor messages are appended to."""
    from std_msgs.msg import Float64

    from conftest import executable
    from railpad_sim.ros import qos
    ns = ns if ns.startswith("/") else private_namespace(ns)
    proc = start_node(executable("track_node"), "-p", f"real_time_factor:={real_time_factor}",
                      "-p", f"publish.status_rate_Hz:={status_rate_Hz}", ns=ns)
    client = Client(ns, clock_topic=ns + "/clock")
    factors: list = []
    client.node.create_subscription(Float64, ns + "/status/real_time_factor",
                                    lambda m: factors.append(m.data), qos.STATUS)
    return proc, client, factors


def test_paced_node_reports_its_real_time_factor():
    """real_time_factor 0.5: the node steps and publishes the achieved factor on
    status/real_time_factor and in ~/status (the pacing itself, against a fake clock:
    test_track_runner; its speed: make bench)."""
    proc, client, factors = _paced_node("rtf", 0.5, 2.0)
    try:
        client.wait_for(lambda: len(client.batches) > 0, what="first samples")
        client.wait_for(lambda: len(factors) >= 2 and factors[-1] > 0, what="a measured factor")
        st = client.status_after(lambda st: float(st["real_time_factor"]) > 0, what="~/status")
        assert st["real_time_factor_wanted"] == "0.5"
    finally:
        client.close()
        code, out = stop_node(proc)
    assert code == 0, out


def _start_with_cache(cache_dir, tag: str) -> str:
    """A track_node with numba's cache in ``cache_dir``, stopped once it steps: its output."""
    import subprocess

    from conftest import executable
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    ns = private_namespace(tag)
    proc = subprocess.Popen([executable("track_node"), "--ros-args", "-p",
                             "real_time_factor:=0.0", "-r", f"__ns:={ns}", "-r",
                             f"/clock:={ns}/clock"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)
    client = Client(ns, clock_topic=ns + "/clock")
    try:
        client.wait_connected(timeout=300)     # a cold compile of one kernel, under load
    finally:
        client.close()
        code, out = stop_node(proc)
    assert code == 0, out
    return out


def test_cold_compile_happens_before_ready_and_says_so_first(tmp_path):
    """With an empty numba cache the fixed load's kernel compiles before "ready", announced
    before it compiles and timed after; nothing of the wheel passes compiles at start-up (they
    compile at the first wheel command: test_track_runner, test_wheel_node). A second start on
    that cache loads the kernel and says nothing of compiling."""
    from railpad_sim.solve.backends import fast
    if not fast.AVAILABLE:
        pytest.skip(f"no compiled stepper: {fast.REASON}")
    out = _start_with_cache(tmp_path / "numba", "cold")
    lines = out.splitlines()        # (stdout, then stderr: rclpy logs to stderr)
    compiling = [i for i, line in enumerate(lines) if "compiling numba kernels for the track "
                 "stepper" in line and "first start only" in line]
    built = [i for i, line in enumerate(lines) if "compiled stepper built in" in line]
    ready = [i for i, line in enumerate(lines) if "track_node ready" in line]
    assert compiling and built and ready and compiling[0] < built[0] < ready[0], out
    assert "wheel" not in out, out
    warm = _start_with_cache(tmp_path / "numba", "warm")
    assert "track_node ready" in warm, warm
    assert "compiling numba" not in warm and "cached on disk from now on" not in warm, warm


def test_pieces_are_short_only_where_the_settle_watch_decides():
    """The steps of one stepper call in a chunk: 100 while the settle watch runs (a batch ends,
    a hold starts within 100 steps of the deciding step: the tests below), 400 otherwise (a
    command then takes effect within 400 steps), never more than a sample batch."""
    from railpad_sim.ros.track_node import PIECE_STEPS, WATCH_PIECE_STEPS, piece_steps
    assert (WATCH_PIECE_STEPS, PIECE_STEPS) == (100, 400)
    assert piece_steps(True, 2000) == 100 and piece_steps(False, 2000) == 400
    assert piece_steps(True, 60) == piece_steps(False, 60) == 60


@pytest.mark.parametrize("per_message", [100000, 350])
def test_batch_ends_where_the_point_settles(per_message):
    """publish.end_batch_when_settled: under a harmonic command the batch that holds the step
    where the settling.* checks decide (here those of the core's batched run from rest, which
    the node's from-rest samples equal) ends within 100 steps after it, whether batches are
    otherwise huge or fill every 350 steps; the samples stay gap-free."""
    from conftest import executable
    from railpad_sim.solve.steady import SettlingCriteria, batched_steady_state
    ns = private_namespace("settle")
    proc = start_node(executable("track_node"), "--params-file", default_config_path(),
                      "-p", "real_time_factor:=0.0",
                      "-p", f"publish.samples_per_message:={per_message}",
                      "-p", "publish.end_batch_when_settled:=true",
                      "-p", "command.restart_from_rest:=true", "-p", "settling.tolerance:=1e-5",
                      ns=ns)
    client = Client(ns, clock_topic=ns + "/clock")
    cfg = load_track_config()
    model = cfg.model()
    crit = SettlingCriteria(tolerance=1e-5)
    cmds = [LoadCommand(50e3, 1.0, 400.0), LoadCommand(0.0, 1.0, 230.0),
            LoadCommand(50e3, 1.0, 870.0)]
    try:
        client.wait_connected()
        for cmd in cmds:
            (core,) = batched_steady_state(
                linearise(model, solve_static(model, cmd.static_load_N)), [cmd.frequency_Hz],
                DT, crit)
            client.send(cmd)
            after = int(np.rint(core.periods / (cmd.frequency_Hz * DT))) + 200
            client.wait_for(lambda cmd=cmd, after=after: client.samples_for(cmd)[0].size > after,
                            timeout=60, what=f"{after} samples under {cmd}")
            with client.lock:
                under = [b for b in client.batches if b.command == cmd]
            decided = under[0].load_start_step + int(np.rint(core.periods /
                                                             (cmd.frequency_Hz * DT)))
            ends = [b.first_step + b.displacement_m.size - 1 for b in under]
            assert all(b.first_step == e + 1 for b, e in zip(under[1:], ends)), "gap"
            holding = next(e for e in ends if e >= decided)
            assert holding < decided + 100, (cmd, decided, holding)
        # reset (the same command again from step 0), twice: each run is watched afresh
        cmd = cmds[-1]
        for _ in range(2):
            with client.lock:
                seen = len(client.batches)
            assert client.call("reset").success

            def since_reset(seen=seen):     # from the batch that starts again at step 1 on
                new = client.batches[seen:]
                starts = [i for i, b in enumerate(new) if b.first_step == 1]
                return new[starts[-1]:] if starts else []
            client.wait_for(lambda: sum(b.displacement_m.size for b in since_reset()) > after,
                            timeout=60, what="samples after the reset")
            with client.lock:
                fresh = since_reset()
            assert all(b.load_start_step == 0 for b in fresh)
            ends = [b.first_step + b.displacement_m.size - 1 for b in fresh]
            holding = next(e for e in ends if e >= decided - under[0].load_start_step)
            assert holding < decided - under[0].load_start_step + 100, ("after reset", holding)
    finally:
        client.close()
        code, out = stop_node(proc)
    assert code == 0, out


def test_stepping_holds_after_a_settled_point_until_the_next_command():
    """command.hold_when_settled_s over DDS: once the settling.* checks find a harmonic
    command's response steady, stepping stops (~/status says holding, no samples, /clock stands
    still); the next command, or a load.* parameter change, takes effect where the hold stands
    (gap-free), so it ended the hold; a static command never holds. (The hold's timing, its end
    by time and pacing after it: test_track_runner, against a fake clock.)"""
    from conftest import executable
    from railpad_sim.solve.steady import SettlingCriteria, batched_steady_state
    hold_s = 60.0            # longer than any wait below: only a command ends these holds
    ns = private_namespace("hold")
    proc = start_node(executable("track_node"), "--params-file", default_config_path(),
                      "-p", "real_time_factor:=0.0", "-p", "publish.samples_per_message:=100000",
                      "-p", f"command.hold_when_settled_s:={hold_s}",
                      "-p", "command.restart_from_rest:=true", "-p", "settling.tolerance:=1e-5",
                      "-p", "publish.status_rate_Hz:=5.0", ns=ns)
    client = Client(ns, clock_topic=ns + "/clock")
    model = load_track_config().model()
    crit = SettlingCriteria(tolerance=1e-5)

    def decided_step(cmd, start):
        (core,) = batched_steady_state(
            linearise(model, solve_static(model, cmd.static_load_N)), [cmd.frequency_Hz], DT,
            crit)
        return start + int(np.rint(core.periods / (cmd.frequency_Hz * DT)))

    def held(cmd):
        """The step where the node holds under ``cmd``: two ~/status messages in a row say
        holding at the same step, and every sample up to it has arrived."""
        st = client.status_after(lambda st: st["holding"] == "true" and
                                 st["frequency_Hz"] == repr(cmd.frequency_Hz), timeout=60,
                                 what=f"holding under {cmd}")
        again = client.status_after(lambda s: True, what="the next status")
        assert again["holding"] == "true" and again["step"] == st["step"], (st, again)
        step = int(st["step"])
        client.wait_for(lambda: client.last_step() == step, what="the samples up to the hold")
        with client.lock:
            assert client.clocks[-1] == round(step * DT * 1e9)
        return step

    try:
        client.wait_connected()
        a, b = LoadCommand(50e3, 1.0, 700.0), LoadCommand(0.0, 1.0, 450.0)
        client.send(a)
        client.wait_for(lambda: client.samples_for(a)[0].size > 0, timeout=30,
                        what="samples under the first command")
        end_a = decided_step(a, client.samples_for(a)[2].load_start_step)
        held_at = held(a)
        assert end_a <= held_at < end_a + 100, (end_a, held_at)
        client.send(b)
        client.wait_for(lambda: client.samples_for(b)[0].size > 0, timeout=30,
                        what="samples under the next command")
        steps_b, _, first_b = client.samples_for(b)
        assert first_b.load_start_step == held_at and steps_b[0] == held_at + 1   # gap-free
        end_b = decided_step(b, held_at)
        held_b = held(b)
        assert end_b <= held_b < end_b + 100
        steps_b, _, _ = client.samples_for(b)
        assert np.array_equal(steps_b, np.arange(held_at + 1, held_b + 1))
        # a load.* parameter change acts as a command: it ends a hold too
        d = LoadCommand(0.0, 1.0, 330.0)
        assert all(r.successful for r in _set_params(
            client, ns, **{"load.static_N": 0.0, "load.amplitude_N": 1.0,
                           "load.frequency_Hz": 330.0}))
        client.wait_for(lambda: client.samples_for(d)[0].size > 0, timeout=30,
                        what="samples under the load.* parameters")
        assert client.samples_for(d)[2].load_start_step == held_b
        static = LoadCommand(20e3, 0.0, 0.0)
        client.send(static)
        client.wait_for(lambda: client.samples_for(static)[0].size > 200000, timeout=60,
                        what="a static load stepping on")
    finally:
        client.close()
        code, out = stop_node(proc)
    assert code == 0 and "Traceback" not in out, out


def test_use_sim_time_does_not_freeze_the_node():
    """-p use_sim_time:=true (launch files often set it for every node): the node owns
    simulated time, so its ROS clock follows its own /clock; stepping is paced on the wall
    clock and goes on, at real time (the config's real_time_factor 1) as without it."""
    from conftest import executable
    ns = private_namespace("simtime")
    proc = start_node(executable("track_node"), "--params-file", default_config_path(),
                      "-p", "use_sim_time:=true", ns=ns)
    client = Client(ns, clock_topic=ns + "/clock")
    try:
        client.wait_for(lambda: len(client.batches) > 0, timeout=30, what="samples")
        client.wait_for(lambda: client.clocks and client.clocks[-1] > 0.5e9, timeout=30,
                        what="/clock past 0.5 s simulated")
        sent = LoadCommand(0.0, 1.0, 200.0)
        client.send(sent)
        client.wait_for(lambda: client.samples_for(sent)[0].size > 1000, timeout=30,
                        what="samples under a command")
    finally:
        client.close()
        code, out = stop_node(proc)
    assert code == 0 and "Traceback" not in out, out
    assert "use_sim_time is true" in out, out


def test_services_are_private_and_two_clocks_on_one_topic_are_warned_about():
    """Two track nodes in their own namespaces: their services are <ns>/track_node/pause ...
    (no global /pause), each logs what its services do; not remapped, both publish /clock, and
    they say so."""
    from conftest import executable
    nss = [private_namespace("twoa"), private_namespace("twob")]
    procs = [start_node(executable("track_node"), "-p", "real_time_factor:=0.0",
                        "-r", f"__ns:={ns}") for ns in nss]
    client = Client(nss[0], clock_topic="/clock")
    try:
        client.wait_connected()

        def names():
            return {n for n, _ in client.node.get_service_names_and_types()}
        client.wait_for(lambda: all(f"{ns}/track_node/{s}" in names() for ns in nss
                                    for s in ("pause", "resume", "step", "reset")),
                        timeout=20, what="both nodes' services")
        names = names()
        assert all(f"{ns}/track_node/{s}" in names for ns in nss
                   for s in ("pause", "resume", "step", "reset")), sorted(names)
        assert not any(n.endswith(("/pause", "/reset")) and "/track_node/" not in n
                       for n in names), sorted(names)
        assert client.call("pause").success and client.call("step").success
        assert client.call("resume").success and client.call("reset").success
        # the status timer (1 Hz) counts the /clock publishers: two windows after this
        # client sees both, each node has counted them at least once since
        client.wait_for(lambda: client.node.count_publishers("/clock") == 2, what="2 clocks")
        client.status_after(count=2, what="two status windows")
    finally:
        client.close()
        results = [stop_node(p) for p in procs]
    for code, out in results:
        assert code == 0 and "Traceback" not in out, out
        assert "2 publishers on /clock" in out, out
    out = results[0][1]
    for line in ("paused at step", "stepping 100 from step", "resumed at step", "reset: "):
        assert line in out, out


def test_achieved_factor_over_a_rebuild_is_not_negative():
    """A model rebuild restarts time at step 0: the status window that spans it must not
    report a negative real-time factor (steps now minus steps before) nor warn about it."""
    ns = private_namespace("rebuild_rtf")
    proc, client, factors = _paced_node(ns, 1.0, 4.0)
    try:
        client.wait_for(lambda: client.last_step() > 40000, what="1 s simulated before the "
                        "rebuild")
        (ok,) = _set_params(client, ns=ns, **{"track.bays": 100})
        assert ok.successful, ok.reason
        n = len(factors)
        client.wait_for(lambda: len(factors) > n + 3, what="status windows after the rebuild")
        assert factors and min(factors) >= 0, factors
    finally:
        client.close()
        code, out = stop_node(proc)
    assert code == 0, out
    assert "achieved -" not in out, out


@pytest.mark.parametrize("load_N", [0.0, 100e3])
def test_steady_state_matches_frequency_domain(node, load_N):
    _, client = node
    cfg = load_track_config()
    model = cfg.model()
    lin = linearise(model, solve_static(model, load_N))
    f0 = 250.0
    # settle first under the new static load with no harmonic part, then drive
    static = LoadCommand(load_N, 0.0, 0.0)
    client.send(static)
    client.wait_for(lambda: client.samples_for(static)[0].size > 0, what="the static load")
    H = measure(client, LoadCommand(load_N, 1000.0, f0))
    Hf = fe_receptance(lin.system, lin.load_dof, [f0])[0]
    assert abs(H) == pytest.approx(abs(Hf), rel=0.01)
    assert abs(np.degrees(np.angle(H / Hf))) < 1.0


@pytest.mark.parametrize("bad, why", [
    (LoadCommand(float("nan"), 1.0, 100.0), "NaN"),
    (LoadCommand(0.0, float("inf"), 100.0), "infinite amplitude"),
    (LoadCommand(0.0, 1.0, -5.0), "negative frequency"),
    (LoadCommand(0.0, 1.0, 5000.0), "fewer than 20 steps per period"),
    (LoadCommand(-1e6, 1.0, 100.0), "pad lift-off"),
    (LoadCommand(1e9, 1.0, 100.0), "beyond the 10 MN bound"),
])
def test_bad_command_is_rejected_and_node_answers_next(node, bad, why):
    proc, client = node
    good = LoadCommand(20e3, 500.0, 120.0 + len(why))
    client.send(good)
    client.wait_for(lambda: client.samples_for(good)[0].size > 0, what="good command")
    received = int(client.status_after(what="~/status")["commands_received"])
    client.send(bad)
    # a command takes effect within 400 steps of its arrival: the samples past that, under
    # the good command still, show it was rejected
    st = client.status_after(lambda st: int(st["commands_received"]) > received,
                             what="the bad command received")
    after_step = int(st["step"]) + 400
    client.wait_for(lambda: client.last_step() > after_step, what="samples past the command")
    assert proc.poll() is None, "node died"
    assert client.samples_for(bad)[0].size == 0, f"{why} was accepted"
    with client.lock:
        assert client.batches[-1].command == good, "previous load not kept"
    after = LoadCommand(10e3, 400.0, 90.0 + len(why))
    client.send(after)
    client.wait_for(lambda: client.samples_for(after)[0].size > 0, what="next good command")


def test_pause_step_reset_and_clock(node):
    _, client = node
    r = client.call("pause")
    assert r.success
    last = int(r.message.split()[-1])       # "paused at step N"
    # every sample up to the pause arrives, and /clock there, exactly in nanoseconds
    client.wait_for(lambda: client.last_step() == last, what="the samples up to the pause")
    client.wait_for(lambda: client.clocks[-1] == round(last * DT * 1e9), what="/clock")
    with client.lock:
        n_batches = len(client.batches)
    r = client.call("step")
    assert r.success, r.message
    client.wait_for(lambda: client.batches[-1].steps[-1] == last + 50, what="50 steps")
    client.wait_for(lambda: client.clocks[-1] == round((last + 50) * DT * 1e9), what="clock")
    with client.lock:
        new = [b for b in client.batches[n_batches:]]
    assert sum(b.displacement_m.size for b in new) == 50 and new[0].steps[0] == last + 1
    with client.lock:
        p0 = client.batches[-1].command.static_load_N
        client.arrays.pop("pads/force", None)
        client.arrays.pop("rail/displacement", None)
    r = client.call("reset")
    assert r.success
    client.wait_for(lambda: client.clocks[-1] == 0, what="clock at 0 after reset")
    # at the static equilibrium the pads carry the clip preload plus, in all, the wheel load
    client.wait_for(lambda: "pads/force" in client.arrays and "rail/displacement" in client.arrays,
                    what="arrays after reset")
    model = TrackModel()
    with client.lock:
        force, disp = client.arrays["pads/force"], client.arrays["rail/displacement"]
    assert force.size == model.n_pads and disp.size == model.n_nodes
    assert np.sum(force - 20.36e3) == pytest.approx(p0, rel=1e-6, abs=1e-3)
    assert disp[0] == 0.0 and disp[-1] == 0.0
    assert client.call("resume").success
    client.wait_for(lambda: client.batches[-1].steps[0] == 1 or client.batches[-1].steps[-1]
                    < last, what="steps restarting from 0")
    # positions were published once, latched
    client.wait_for(lambda: "pads/positions" in client.arrays, what="latched pad positions")
    assert client.arrays["pads/positions"][1] == pytest.approx(0.6)


def test_step_refused_while_running(node):
    _, client = node
    r = client.call("step")
    assert not r.success and "paused" in r.message


def test_parameter_changes_are_validated_and_rebuild_the_model(node):
    proc, client = node
    (bad,) = _set_params(client, **{"track.bays": 7})
    assert not bad.successful and "track.bays" in bad.reason and "even" in bad.reason
    (bad,) = _set_params(client, **{"pad.a1_kN_per_mm": -1.0})
    assert not bad.successful and "pad.a1_kN_per_mm" in bad.reason
    (bad,) = _set_params(client, **{"load.static_N": -1e6})
    assert not bad.successful and "lifts the rail off" in bad.reason
    assert proc.poll() is None
    # a valid model change rebuilds under the load in force: new pad positions are latched,
    # time restarts at 0 from the static equilibrium of that load
    held = LoadCommand(100e3, 0.0, 0.0)
    client.send(held)
    client.wait_for(lambda: client.samples_for(held)[0].size > 0, what="100 kN in force")
    with client.lock:
        client.arrays.pop("pads/positions", None)
        client.batches.clear()
    (ok,) = _set_params(client, **{"track.bays": 100})
    assert ok.successful, ok.reason
    client.wait_for(lambda: client.arrays.get("pads/positions", np.zeros(0)).size == 101,
                    what="rebuilt model's pad positions")
    restarted = lambda: [b for b in client.batches if b.steps[0] == 1]  # noqa: E731
    client.wait_for(lambda: restarted(), what="samples of the rebuilt model from step 1")
    with client.lock:
        first = restarted()[0]
    assert first.command == held
    model = TrackModel(geometry=Geometry(bays=100))
    u0 = solve_static(model, 100e3).u_m[model.load_dof]
    assert first.displacement_m[0] == pytest.approx(u0, rel=1e-9)
    (bad,) = _set_params(client, **{"publish.qos_depth": 5})
    assert not bad.successful and "read-only" in bad.reason
    with client.lock:
        client.batches.clear()
    (ok,) = _set_params(client, **{"track.bays": 200})
    assert ok.successful, ok.reason
    # the next tests start on the rebuilt model: its first samples (and so every one of the
    # old model's, sent before them on the same topic) have arrived
    client.wait_for(lambda: any(b.steps[0] == 1 for b in client.batches),
                    what="samples of the model rebuilt at 200 bays")


def test_setting_parameters_to_their_values_rebuilds_nothing(node):
    """``ros2 param load`` of an unchanged dump sets every parameter to the value it has: the
    model is not rebuilt, time runs on (no sample batch starts again at step 1)."""
    import dataclasses

    from railpad_sim.io.config import load_section
    from railpad_sim.sweep.track_settings import MODEL_GROUPS
    _, client = node
    names = [g.qualified(f.name) for g in MODEL_GROUPS for f in dataclasses.fields(g)
             if "description" in f.metadata]
    current = _get_params(client, names)
    assert len(current) == len(names) >= 18
    assert current["track.bays"] == load_section(default_config_path(), "track_node")[
        "track.bays"]
    client.wait_connected()
    with client.lock:
        before = client.batches[-1].steps[-1]
        seen = len(client.batches)
    results = _set_params(client, **current)
    assert all(r.successful for r in results), [r.reason for r in results]
    client.wait_for(lambda: client.batches[-1].steps[-1] > before + 4000, timeout=30,
                    what="stepping on")
    with client.lock:
        assert all(b.first_step > before for b in client.batches[seen:]), "time restarted"
    assert _get_params(client, names) == current


def test_load_parameters_follow_the_load_in_force(node):
    """After a load_command the load.* parameters read the load in force; setting one of them
    changes that part of the load only."""
    _, client = node
    cmd = LoadCommand(20e3, 500.0, 150.0)
    client.send(cmd)
    client.wait_for(lambda: client.samples_for(cmd)[0].size > 0, what="the command in force")
    names = ["load.static_N", "load.amplitude_N", "load.frequency_Hz"]
    # mirrored as the command takes effect, before its first samples go out
    assert list(_get_params(client, names).values()) == [20e3, 500.0, 150.0]
    (ok,) = _set_params(client, **{"load.frequency_Hz": 170.0})
    assert ok.successful, ok.reason
    changed = LoadCommand(20e3, 500.0, 170.0)
    client.wait_for(lambda: client.samples_for(changed)[0].size > 0, what="P0, P1 kept")
    (bad,) = _set_params(client, **{"load.frequency_Hz": -1.0})
    assert not bad.successful and "load.frequency_Hz" in bad.reason
    assert _get_params(client, names)["load.frequency_Hz"] == 170.0


def test_restart_from_rest_over_dds(node):
    """command.restart_from_rest (a runtime parameter): each accepted command then starts from
    rest in its P0's static equilibrium; the node's samples are those of a fresh simulation."""
    from railpad_sim.sweep.simulation import TrackSimulation
    proc, client = node
    (bad,) = _set_params(client, **{"command.restart_from_rest": 1.0})
    assert not bad.successful
    (ok,) = _set_params(client, **{"command.restart_from_rest": True})
    assert ok.successful, ok.reason
    try:
        before = LoadCommand(100e3, 2000.0, 170.0)
        client.send(before)
        client.wait_for(lambda: client.samples_for(before)[0].size > 3000, what="samples")
        target = LoadCommand(50e3, 1000.0, 260.0)
        client.send(target)
        client.wait_for(lambda: client.samples_for(target)[0].size >= 2000, what="samples")
        steps, y, first = client.samples_for(target)
        assert steps[0] == first.load_start_step + 1 and np.all(np.diff(steps) == 1)
        fresh = TrackSimulation(load_track_config(), DT, restart_from_rest=True)
        fresh.apply(target)
        expected = fresh.advance(2000)
        dyn = expected - fresh.linear.static.u_m[fresh.linear.load_dof]
        np.testing.assert_allclose(y[:2000], expected, rtol=0, atol=1e-9 * np.abs(dyn).max())
    finally:
        (ok,) = _set_params(client, **{"command.restart_from_rest": False})
        assert ok.successful, ok.reason


def _types(client, names, ns=NS):
    from rcl_interfaces.srv import GetParameters
    cli = client.node.create_client(GetParameters, ns + "/track_node/get_parameters")
    assert cli.wait_for_service(timeout_sec=10)
    fut = cli.call_async(GetParameters.Request(names=list(names)))
    client.wait_for(fut.done, timeout=20, what="get_parameters answered")
    return [v.type for v in fut.result().values]


def test_integer_literals_and_dumped_numbers_keep_doubles_double(node, tmp_path):
    """``ros2 param set /track_node load.frequency_Hz 300`` sends an INTEGER; ``ros2 param
    load`` of a dump sends ``1e-06`` as a STRING (PyYAML, YAML 1.1): both arrive as DOUBLE.
    A real string for a number is refused in one line that says so."""
    from rcl_interfaces.msg import ParameterType
    from rclpy.parameter import parameter_dict_from_yaml_file
    _, client = node
    (ok,) = _set_params(client, **{"load.frequency_Hz": 300})
    assert ok.successful, ok.reason
    assert _types(client, ["load.frequency_Hz"]) == [ParameterType.PARAMETER_DOUBLE]
    assert _get_params(client, ["load.frequency_Hz"]) == {"load.frequency_Hz": 300.0}
    dump = tmp_path / "dump.yaml"        # ros2 param dump's layout, a number as 1e-06
    dump.write_text(f"{NS}/track_node:\n  ros__parameters:\n    integration:\n"
                    "      residual_tolerance_N: 1e-06\n    load:\n      frequency_Hz: 250\n")
    values = parameter_dict_from_yaml_file(str(dump), False, target_nodes=[
        f"{NS}/track_node"])           # what ros2 param load sends
    assert values["integration.residual_tolerance_N"].value.type == \
        ParameterType.PARAMETER_STRING
    results = _set_params(client, messages=values.values())
    assert len(results) == 2
    assert all(r.successful for r in results), [r.reason for r in results]
    assert _types(client, ["integration.residual_tolerance_N", "load.frequency_Hz"]) == \
        [ParameterType.PARAMETER_DOUBLE] * 2
    (bad,) = _set_params(client, **{"load.frequency_Hz": "fast"})
    assert not bad.successful
    assert "load.frequency_Hz = 'fast' is not allowed" in bad.reason
    assert "a string arrived; write the number without quotes" in bad.reason
    assert _types(client, ["load.frequency_Hz"]) == [ParameterType.PARAMETER_DOUBLE]


def test_one_node_in_the_graph_owning_its_subscriptions_and_transfer_only_when_asked(node):
    """No helper node (/track_node_listener): load_command is /track_node's own subscription;
    transfer/samples is advertised only while publish.decay_positions is true."""
    _, client = node
    g = client.node

    def published():
        return {n for n, _ in g.get_publisher_names_and_types_by_node("track_node", NS)}
    client.wait_for(lambda: NS + "/load_point/samples" in published(), what="the node's topics")
    nodes = g.get_node_names_and_namespaces()
    assert ("track_node", NS) in nodes and not any("listener" in n for n, _ in nodes), nodes
    subscribed = {n for n, _ in g.get_subscriber_names_and_types_by_node("track_node", NS)}
    assert NS + "/load_command" in subscribed, subscribed
    assert NS + "/transfer/samples" not in published()
    try:
        (ok,) = _set_params(client, **{"publish.decay_positions": True})
        assert ok.successful, ok.reason
        client.wait_for(lambda: NS + "/transfer/samples" in published(), what="transfer")
    finally:
        (ok,) = _set_params(client, **{"publish.decay_positions": False})
    assert ok.successful, ok.reason
    client.wait_for(lambda: NS + "/transfer/samples" not in published(), what="no transfer")
