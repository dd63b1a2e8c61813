"""Fault cases of issue 31 at the command line and a track_node's doors: garbage and
in-range values that allocate gigabytes refused on one line, write paths tried before the
work, no traceback after it. Each case logged with conftest.record_fault (test_faults.py)."""
import threading

import pytest

from conftest import executable, record_fault
from railpad_sim.io.config import default_config_path
from ros_helpers import private_namespace, running_track_node
from test_faults import _alive_and_obeying, _one_line

NS = private_namespace("fault31")


@pytest.fixture(scope="module")
def node():
    yield from running_track_node(executable("track_node"), NS, "--params-file",
                                  default_config_path(), "-p", "real_time_factor:=0.0")


def _set_params(client, **values):
    from test_track_node import _set_params as set_params
    return set_params(client, NS, **values)


class Rosout:
    """The /rosout lines of the track_node of ``NS``: wait for one containing a text."""

    def __init__(self, client):
        from rcl_interfaces.msg import Log
        from rclpy.qos import QoSDurabilityPolicy, QoSProfile
        self.client, self.lines, self.lock = client, [], threading.Lock()
        qos = QoSProfile(depth=1000, durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
        self.sub = client.node.create_subscription(Log, "/rosout", self._on_log, qos)

    def _on_log(self, msg):
        if msg.name.endswith("track_node"):
            with self.lock:
                self.lines.append(msg.msg)

    def wait_for(self, text, timeout=60.0):
        def seen():
            with self.lock:
                return [m for m in self.lines if text in m]
        self.client.wait_for(lambda: bool(seen()), timeout, f"a log line with {text!r}")
        return seen()[0]


# =============================================================================== item 6, 8


@pytest.mark.parametrize("args, names", [
    # 0.4 steps a period, exit 0
    (["response", "--load-history", "harmonic", "--load", "0", "--amplitude", "1",
      "--frequency", "1e5"], "--frequency"),
    # a 1.25e17 kN peak, exit 0
    (["pass", "--load", "5e4", "--speed", "30", "--roughness", "flat:1e20:1:50"],
     "flat depth_m"),
    # LinAlgError traceback
    (["pass", "--load", "5e4", "--speed", "30", "--roughness", "sine:0.1:1e308"],
     "sine amplitude_m"),
    (["pass", "--load", "5e4", "--speed", "30", "--roughness", "dip:1e308:0.1:50"],
     "dip depth_m"),
    (["pass", "--load", "5e4", "--speed", "30", "--roughness", "random:iso3095:0:150"],
     "level_dB"),
    (["pass", "--load", "5e4", "--speed", "30", "--roughness", "sine:1e-9:1e-5"],
     "sine wavelength_m"),
    # ValueError traceback: the wheels ran off the rail
    (["pass", "--load", "5e4", "--speed", "30", "--dt", "0.01"], "--dt"),
])
def test_garbage_is_refused_on_one_line(tmp_path, args, names):
    line = _one_line(["railpad-sim", *args], cwd=tmp_path)
    assert line.startswith("railpad-sim: error:") and names in line, line
    record_fault(f"railpad-sim {' '.join(args)}", True)


def test_a_fast_pass_near_the_rail_end_runs(tmp_path):
    """150 m/s with one bay of margin: the steppers' look-ahead past the planned end used to
    leave the rail (ValueError, 'rail position 120.001875 m')."""
    import subprocess
    p = subprocess.run([executable("railpad-sim"), "pass", "--load", "5e4", "--speed", "150",
                        "--margin-bays", "1", "--wheel-model", "force", "--pad-model",
                        "linearised"], capture_output=True, text=True, timeout=300,
                       cwd=tmp_path)
    assert p.returncode == 0 and "Traceback" not in p.stderr, p.stderr[-2000:]
    record_fault("railpad-sim pass --speed 150 --margin-bays 1", True)


def test_a_huge_roughness_parameter_is_refused(node):
    """wheel.roughness = flat:1e308:1:50 was taken; the next wheel command killed the node
    (LinAlgError)."""
    proc, client = node
    (res,) = _set_params(client, **{"wheel.roughness": "flat:1e308:1:50"})
    assert not res.successful and "wheel.roughness" in res.reason, res.reason
    assert "\n" not in res.reason
    _alive_and_obeying(proc, client, 0.125)
    record_fault("track_node set_parameters wheel.roughness = 'flat:1e308:1:50'", True)


def test_a_wheel_pass_at_a_coarse_dt_is_rejected(node):
    """integration.dt_s = 0.01, then a wheel command: ValueError, the node dead."""
    from railpad_sim.io.wire.wheels import WheelCommand
    from ros_helpers import WheelChannel
    proc, client = node
    log = Rosout(client)
    wheels = WheelChannel(client, NS)
    # no harmonic part: 100 Hz has one step a period at 0.01 s
    res = _set_params(client, **{"load.amplitude_N": 0.0, "load.frequency_Hz": 0.0,
                                 "integration.dt_s": 0.01})
    assert all(r.successful for r in res), [r.reason for r in res]
    try:
        client.wait_for(lambda: wheels.pub.get_subscription_count() > 0, 60,
                        "the wheel command publisher matched")
        wheels.send(WheelCommand(80e3, 30.0, 0.0))
        line = log.wait_for("wheel command rejected")
        assert "integration.dt_s = 0.01 is not allowed" in line, line
        assert proc.poll() is None, "track_node died"
        assert not wheels.batches()
    finally:
        (ok,) = _set_params(client, **{"integration.dt_s": 2.5e-5})
    assert ok.successful, ok.reason
    _alive_and_obeying(proc, client, 0.375)
    record_fault("track_node integration.dt_s = 0.01, then a wheel command", True)


# =============================================================================== item 9


@pytest.mark.parametrize("args, names", [
    # 15 GiB
    (["response", "--load-history", "step", "--load", "1e3", "--duration", "250",
      "--output-every", "1"], "output_every = 1"),
    # 7.5 GB
    (["pass", "--load", "5e4", "--speed", "0.1", "--output-every", "1"], "--output-every = 1"),
    # 2.1 GB
    (["pass", "--load", "5e4", "--speed", "30", "--wheels",
      *[f"{0.1 * j:.1f}" for j in range(1001)]], "--wheels = 1001"),
])
def test_an_allocation_beyond_the_memory_budget_is_refused(tmp_path, args, names):
    line = _one_line(["railpad-sim", *args], cwd=tmp_path)
    assert names in line and "(the memory budget)" in line, line
    record_fault(f"railpad-sim {' '.join(args[:8])}{' ...' if len(args) > 8 else ''}", True)


def test_a_sweep_prepares_no_window_for_a_frequency_the_node_refuses(monkeypatch):
    """The sweep_node took 1 GB for the window projection of a 0.01 Hz point its track_node
    refuses (it needs 4e6 steps a period at 25 us)."""
    from railpad_sim.io.config import load_section
    from railpad_sim.solve import streaming
    from railpad_sim.sweep import scheduler as sc
    from test_scheduler import FakeClock, FakePort, config
    prepared = []
    monkeypatch.setattr(streaming, "prepare", lambda freqs, dt, criteria: prepared.extend(freqs))
    sweep = sc.Sweep(config(freqs=(0.01, 200.0)), FakePort(), FakeClock())
    values = dict(load_section(default_config_path(), "track_node"))
    sweep.describe_tracks({"/a": values}, default_config_path())
    assert prepared == [200.0]
    record_fault("a sweep with a 0.01 Hz point its track_node refuses (no window made)", True)


# =============================================================================== item 12

_RESPONSE = ["response", "--load-history", "step", "--load", "1e3", "--duration", "0.001"]
_PASS = ["pass", "--load", "5e4", "--speed", "30", "--distance", "0.1"]


@pytest.mark.parametrize("args, names", [
    # tracebacks after the work was done
    ([*_RESPONSE, "--csv", "{tmp}"], "--csv"),
    ([*_RESPONSE, "--csv", "{tmp}/no/such/dir/r.csv"], "--csv"),
    ([*_RESPONSE, "--plot", "{tmp}/r.xyz"], "--plot"),
    ([*_RESPONSE, "--csv", "/proc/x.csv"], "--csv"),
    ([*_RESPONSE, "--csv", "/dev/full"], "--csv"),
    (["decay", "--load", "0", "--bands", "100", "200", "--csv", "{tmp}"], "--csv"),
    (["decay", "--load", "0", "--bands", "100", "200", "--plot", "{tmp}/d.xyz"], "--plot"),
    ([*_PASS, "--csv", "{tmp}"], "--csv"),
    ([*_PASS, "--csv", "/dev/full"], "--csv"),
    ([*_PASS, "--plot", "{tmp}/p.xyz"], "--plot"),
    ([*_PASS, "--plot", "{tmp}/p.pgf"], "--plot"),          # matplotlib's pgf needs LaTeX
    # the envelope CSV beside the history: a folder of that name
    ([*_PASS, "--csv", "{tmp}/h.csv"], "h_envelope.csv"),
    # os.access says root may write anything
    (["receptance", "--freq", "100", "--csv", "/proc/r.csv"], "--csv"),
    (["verify", "--out", "/etc/passwd", "--size", "tiny", "--page", "static"], "--out"),
    (["verify", "--out", "/proc/v", "--size", "tiny", "--page", "static"], "--out"),
    (["sweep", "--mcap", "/dev/full", "--force"], "--mcap"),
])
def test_an_output_is_tried_before_the_work(tmp_path, args, names):
    (tmp_path / "h_envelope.csv").mkdir()
    args = [a.format(tmp=tmp_path) for a in args]
    line = _one_line(["railpad-sim", *args], cwd=tmp_path)
    assert line.startswith("railpad-sim: error:") and names in line, line
    record_fault(f"railpad-sim {' '.join(args)}", True)


def test_sweep_node_refuses_a_device_as_its_recording():
    import subprocess
    p = subprocess.run([executable("sweep_node"), "--ros-args", "-p",
                        "output.mcap_path:=/dev/full", "-p", "output.overwrite:=true"],
                       capture_output=True, text=True, timeout=60)
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    assert p.returncode == 2 and len(lines) == 1, p.stderr
    assert "output.mcap_path = '/dev/full'" in lines[0]
    record_fault("sweep_node -p output.mcap_path:=/dev/full", True)


def test_a_full_disk_at_the_end_is_one_line(tmp_path, monkeypatch, capsys):
    """ENOSPC while the CSV is written (the path was fine before the work). The frequency-domain
    receptance: the same CSV writer and error path as ``response --csv``, without compiling a
    time-stepping kernel for it (that took 2 minutes of a cold CI)."""
    import errno

    from railpad_sim.cli import main as cli
    from railpad_sim.io import report

    def full(path, *_):
        raise OSError(errno.ENOSPC, "No space left on device", path)
    monkeypatch.setattr(report, "write_columns", full)
    code = cli.main(["receptance", "--freq", "100", "--load", "0", "--csv",
                     str(tmp_path / "r.csv")])
    err = [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    assert code == 1 and err == [f"railpad-sim: error: {tmp_path / 'r.csv'}: No space left "
                                 "on device"], err
    record_fault("railpad-sim receptance --csv on a disk that fills up at the end", True)


# =============================================================================== item 13


def test_a_killed_sweep_node_is_named_by_the_launcher(tmp_path):
    """SIGKILL of the sweep_node: the launcher used to exit 247 without a word."""
    import os
    import re
    import signal
    import subprocess

    from test_faults import _children
    p = subprocess.Popen([executable("railpad-sim"), "sweep", "--mcap", str(tmp_path / "k.mcap"),
                          "--load", "0", "--freq", "10:1000:10", "--timeout", "10"],
                         cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                         text=True)
    err = []
    try:
        assert p.stderr is not None
        for line in p.stderr:
            err.append(line)
            if re.search(r"\[([2-9]|[1-9][0-9])/100\]", line):
                break
        (sweep,) = [k for k in _children(p.pid)
                    if b"sweep_node" in open(f"/proc/{k}/cmdline", "rb").read()]
        os.kill(sweep, signal.SIGKILL)
        err += p.stderr.readlines()
        code = p.wait(60)
    finally:
        if p.poll() is None:
            p.kill()
        p.stderr.close()
    text = "".join(err)
    assert code == 128 + signal.SIGKILL, (code, text[-2000:])
    assert "sweep_node was killed by SIGKILL (signal 9)" in text, text[-2000:]
    record_fault("SIGKILL of the sweep_node under railpad-sim sweep (named, rc 137)", True)


def test_analyze_says_a_sweep_is_partial(tmp_path):
    import subprocess

    from railpad_sim.io.config import load_track_config
    from railpad_sim.io.recording import McapRecorder
    from test_analysis import FREQS, LOADS, FakeSweep, metadata
    path = tmp_path / "partial.mcap"
    config = load_track_config()
    md = metadata(config)
    planned = len(LOADS) * len(FREQS) + 7
    md["sweep"]["points"] = planned
    with McapRecorder(path, md) as rec:
        FakeSweep(rec, config, "/track").run(LOADS, FREQS)
    p = subprocess.run([executable("railpad-sim"), "analyze", str(path)], capture_output=True,
                       text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert f"PARTIAL sweep: {planned - 7} of {planned} planned points recorded" in p.stdout, \
        p.stdout[:2000]
    record_fault("railpad-sim analyze of a sweep with 7 points not recorded (said)", True)


def test_repair_of_nothing_readable_refuses(tmp_path):
    from railpad_sim.io.recording import McapRecorder
    good = tmp_path / "good.mcap"
    with McapRecorder(good, {"sweep": {}}):
        pass
    data = good.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[:40])              # the magic and part of the header
    line = _one_line(["railpad-sim", "repair", str(cut)])
    assert "no readable message" in line, line
    assert cut.read_bytes() == data[:40] and not (tmp_path / "cut.mcap.orig").exists()
    record_fault("railpad-sim repair of a file with nothing readable (refused, rc 2)", True)


@pytest.mark.parametrize("args, names", [
    # parsed as an option: "expected at least one argument"
    (["static", "--load", "-1e7"], "lifts the rail off"),
    # "every wheel between 90 and 30 m"
    (["pass", "--load", "5e4", "--speed", "30", "--margin-bays", "150"], "1 to 99 bays"),
    # an infinite step count: OverflowError traceback, with or without a vehicle
    (["pass", "--load", "5e4", "--speed", "5e-324"], "1 to 1e8 time steps"),
    (["pass", "--vehicle", "manchester_passenger", "--speed", "5e-324"], "1 to 1e8 time steps"),
])
def test_odd_messages_say_what_is_wrong(tmp_path, args, names):
    line = _one_line(["railpad-sim", *args], cwd=tmp_path)
    assert names in line and "np.float64" not in line, line
    record_fault(f"railpad-sim {' '.join(args)}", True)


def test_a_vanishing_real_time_factor_is_refused(node):
    """real_time_factor = 5e-324 was taken ('cannot reach real_time_factor 4.9e-324')."""
    proc, client = node
    (res,) = _set_params(client, real_time_factor=5e-324)
    try:
        assert not res.successful and "real_time_factor" in res.reason, res.reason
    finally:
        if res.successful:
            _set_params(client, real_time_factor=0.0)
    _alive_and_obeying(proc, client, 0.625)
    record_fault("track_node set_parameters real_time_factor = 5e-324", True)
