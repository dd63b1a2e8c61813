"""sweep_node over live track_node processes, its MCAP recording and ``railpad-sim sweep``.

Every node is a separate process started from the installed executables on this test run's own
ROS domain (conftest). Each test uses namespaces of its own, so a straggling process of one test
cannot answer another's sweep.
"""
import math
import os
import re
import signal
import subprocess
import sys
import threading
import time
import types
from pathlib import Path

import numpy as np
import pytest

from railpad_sim.io.config import default_config_path, load_track_config
from railpad_sim.io.recording_reader import read_recording
from railpad_sim.io.report import CSV_COLUMNS, read_csv
from railpad_sim.io.wire import samples
from railpad_sim.solve.frequency import fe_receptance
from railpad_sim.solve.linear import linearise
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.steady import SettlingCriteria

REPO = Path(__file__).resolve().parents[1]
DT = 2.5e-5
LOADS = (0.0, 100e3)
# around the cut-on (~218 Hz at 0 kN, higher under load); 1/(f dt) is not an integer for most
FREQS = (170.0, 200.0, 215.0, 230.0, 260.0, 330.0)
CONFIG = default_config_path()
RESTART = "command.restart_from_rest:=true"


# =============================================================================== helpers
class Proc:
    """A node process whose merged output is collected line by line as it comes."""

    def __init__(self, args, env=None, cwd=None):
        self.args = args
        self.p = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                  text=True, env=env or dict(os.environ), cwd=cwd)
        self.lines = []
        self.lock = threading.Lock()
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self):
        for line in self.p.stdout:
            with self.lock:
                self.lines.append(line.rstrip("\n"))

    @property
    def text(self):
        with self.lock:
            return "\n".join(self.lines)

    def wait_for(self, pattern, timeout=60.0):
        """Seconds until a line matches ``pattern`` (regex)."""
        start = time.monotonic()
        rx = re.compile(pattern)
        while time.monotonic() - start < timeout:
            with self.lock:
                if any(rx.search(line) for line in self.lines):
                    return time.monotonic() - start
            if self.p.poll() is not None:
                self.thread.join(2)
                with self.lock:
                    if any(rx.search(line) for line in self.lines):
                        return time.monotonic() - start
                raise AssertionError(f"process ended ({self.p.returncode}) before "
                                     f"{pattern!r}:\n{self.text}")
            time.sleep(0.02)
        raise AssertionError(f"no {pattern!r} within {timeout} s:\n{self.text}")

    def wait(self, timeout=120.0):
        try:
            code = self.p.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.p.kill()
            self.p.wait()
            raise AssertionError(f"{self.args[0]} did not end within {timeout} s:\n{self.text}") \
                from None
        self.thread.join(5)
        return code

    def stop(self, sig=signal.SIGINT, timeout=20.0):
        if self.p.poll() is None:
            self.p.send_signal(sig)
        try:
            return self.wait(timeout)
        except AssertionError:
            return None


def track_node(ns=None, *params):
    from conftest import executable
    args = [executable("track_node"), "--ros-args", "--params-file", CONFIG,
            "-p", "real_time_factor:=0.0"]
    for p in params:
        args += ["-p", p]
    if ns:
        args += ["-r", f"__ns:={ns}"]
    proc = Proc(args)
    proc.ns = ns
    return proc


def ros_list(values):
    return "[" + ", ".join(repr(v) if not isinstance(v, str) else f"'{v}'" for v in values) + "]"


def sweep_node(mcap, namespaces, loads=LOADS, freqs=FREQS, timeout=10.0, *params, plot="",
               csv=""):
    from conftest import executable
    args = [executable("sweep_node"), "--ros-args", "--params-file", CONFIG,
            "-p", f"static_loads_N:={ros_list([float(x) for x in loads])}",
            "-p", f"frequency.list_Hz:={ros_list([float(x) for x in freqs])}",
            "-p", f"track_namespaces:={ros_list(list(namespaces))}",
            "-p", f"point_timeout_s:={float(timeout)}",
            "-p", f"output.mcap_path:={mcap}",
            "-p", f"output.plot_path:='{plot}'", "-p", f"output.csv_path:='{csv}'"]
    for p in params:
        args += ["-p", p]
    # every point's progress line (at INFO they come at most every PROGRESS_EVERY_S): the tests
    # wait for "[k/n]"
    return Proc(args + ["--log-level", "sweep_node:=debug"])


def stop_all(*procs):
    for p in procs:
        if p is not None:
            p.stop()


def fe(p0, freqs):
    cfg = load_track_config()
    model = cfg.model()
    lin = linearise(model, solve_static(model, p0, cfg.newton))
    return fe_receptance(lin.system, lin.load_dof, freqs)


def results_of(rec, topic="/sweep/results"):
    from railpad_sim.io.wire import results
    return [results.from_msg(m.message) for m in rec.messages_on(topic)]


def by_point(results):
    return {(r["static_load_N"], r["frequency_Hz"]): r for r in results}


def published_counts(text):
    """``{topic: n}`` from the sweep's final 'published by the sweep:' line."""
    line = [line for line in text.splitlines() if "published by the sweep:" in line][-1]
    tail = line.split("published by the sweep:")[1]
    return {t: int(n) for t, n in re.findall(r"(/\S+) (\d+)", tail)}


def batches_by_ns(rec):
    """namespace -> list of (first_step, load_start_step, (P0, P1, f0), n samples)."""
    out = {}
    for m in rec.messages:
        if not m.topic.endswith("/load_point/samples"):
            continue
        ns = m.topic[:-len("/load_point/samples")]
        b = samples.from_msg(m.message)
        c = b.command
        out.setdefault(ns, []).append((b.first_step, b.load_start_step,
                                       (c.static_load_N, c.amplitude_N, c.frequency_Hz),
                                       int(b.displacement_m.size)))
    return out


def assert_contiguous(batches, where):
    """Steps continue from batch to batch: no gap anywhere. A break is allowed only where a
    (re)started track_node shows up, under its start-up load (0, 0, 0) from step 0. The steps
    covered (per life, last - first + 1) equal the samples recorded. Returns the lives seen."""
    lives = [[batches[0]]]
    for prev, b in zip(batches, batches[1:]):
        if b[0] == prev[0] + prev[3]:
            lives[-1].append(b)
        else:
            assert b[1] == 0 and b[2] == (0.0, 0.0, 0.0), \
                f"{where}: samples lost between steps {prev[0] + prev[3] - 1} and {b[0]}"
            lives.append([b])
    covered = sum(life[-1][0] + life[-1][3] - life[0][0] for life in lives)
    assert covered == sum(b[3] for b in batches), where
    return len(lives)


# =============================================================================== pure parts
def test_static_settler_waits_for_the_ringing_of_a_load_step():
    from railpad_sim.sweep.static_settle import StaticSettler
    start, step_N, y0, y1 = 500, 50e3, 4e-4, 7e-4       # secant compliance 6e-9 m/N
    steps = start + 1 + np.arange(int(2.0 / DT))
    t = (steps - start) * DT
    y = y1 + 1e-7 * np.exp(-t / 0.066) * np.sin(2 * np.pi * 1420 * t)
    scale = 1e-4 * 1.0 * 0.02                           # tolerance x P1 x margin
    st = StaticSettler(DT, start, step_N, y0, scale, 0.02, 5.0)
    for k in range(0, steps.size, 2000):
        if st.add(steps[k:k + 2000], y[k:k + 2000]):
            break
    assert st.done and st.settled
    assert st.threshold_m == pytest.approx(scale * 6e-9, rel=1e-6)
    # the ringing is below the threshold when it stops, and was not one window earlier
    expected = 0.066 * math.log(1e-7 / st.threshold_m)
    assert expected - 0.05 < st.t_s < expected + 0.05
    # a cap on the simulated time ends it, unsettled
    st = StaticSettler(DT, start, step_N, y0, scale, 0.02, 0.1)
    assert st.add(steps, y) and not st.settled and st.t_s == pytest.approx(0.1, abs=0.021)


def test_lost_samples_are_counted_and_reported(tmp_path, capfd):
    """The sweep_node in this process, fed sample batches with a gap and a restart."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    from railpad_sim.io.wire.samples import SampleBatch, to_cdr
    from railpad_sim.ros.sweep_node import SweepNode
    from railpad_sim.sweep.simulation import LoadCommand
    ctx = rclpy.Context()
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)  # leave pytest's
    path = tmp_path / "gap.mcap"
    node = SweepNode(context=ctx, parameter_overrides=[
        Parameter("track_namespaces", value=["/gaptest"]),
        Parameter("point_timeout_s", value=0.3),
        Parameter("static_loads_N", value=[0.0]), Parameter("frequency.list_Hz", value=[200.0]),
        Parameter("output.mcap_path", value=str(path))])
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    try:
        node.start(executor)
        track = node.sweep.tracks[0]
        cmd = LoadCommand(0.0, 0.0, 0.0)
        for first, n in ((1, 100), (101, 100), (206, 95), (301, 50), (1, 30)):
            batch = SampleBatch(first, DT, 0, cmd, np.full(n, 1e-3))
            node._on_samples(track, to_cdr(batch))
        assert node.sweep.lost_samples == 5 and track.restarts == 1
        code = node.finish()
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    err = capfd.readouterr().err
    assert "5 sample(s) lost (steps 201..205 never arrived)" in err
    assert "recording is incomplete: 5 sample(s) (load point, wheel passes) never arrived" in err
    assert code == 1                                    # the point was never measured
    rec = read_recording(path)
    assert rec.has_summary and rec.topics["/gaptest/load_point/samples"].message_count == 5


def test_packaged_yaml_default_sweep_is_the_papers():
    from railpad_sim.io.config import load_section
    from railpad_sim.sweep.config import SweepConfig
    cfg = SweepConfig.from_flat(load_section(CONFIG, "sweep_node"))
    assert cfg.static_loads_N == (0.0, 25e3, 50e3, 75e3, 100e3)
    assert cfg.frequencies_Hz[0] == 10.0 and cfg.frequencies_Hz[-1] == 1000.0
    assert len(cfg.frequencies_Hz) == 100
    assert cfg.settings.amplitude_N == 1.0
    assert cfg.namespaces == ("",) and cfg.mcap_path and cfg.plot_path
    assert len(cfg.points()) == 500


@pytest.mark.parametrize("flat, field", [
    ({"static_loads_N": ["x"]}, "static_loads_N"),
    ({"static_loads_N": [float("nan")]}, "static_loads_N"),
    ({"frequency.list_Hz": [100.0, -5.0]}, "frequency.list_Hz"),
    ({"frequency.start_Hz": 500.0, "frequency.stop_Hz": 100.0}, "frequency.stop_Hz"),
    ({"frequency.step_Hz": 0.0}, "frequency.step_Hz"),
    ({"point_timeout_s": 0.0}, "point_timeout_s"),
    ({"amplitude_N": -1.0}, "amplitude_N"),
    ({"settling.window_periods": 0}, "settling.window_periods"),
    ({"settling.tolerance": 2.0}, "settling.tolerance"),
    ({"track_namespaces": []}, "track_namespaces"),
    ({"track_namespaces": ["/a", "a"]}, "track_namespaces"),
    ({"output.mcap_path": ""}, "output.mcap_path"),
    ({"frequency.bogus": 1.0}, "frequency.bogus"),
])
def test_bad_sweep_parameters_name_field_and_range(flat, field):
    from railpad_sim.errors import ConfigError
    from railpad_sim.sweep.config import SweepConfig
    with pytest.raises(ConfigError) as info:
        SweepConfig.from_flat(flat)
    assert info.value.field == field
    assert "is not allowed:" in str(info.value) and info.value.allowed


@pytest.mark.parametrize("arg, field", [
    ("point_timeout_s:=-5.0", "point_timeout_s"),
    ("settling.window_periods:=0", "settling.window_periods"),
    ("static_loads_N:=['a']", "static_loads_N"),
    ("frequency.list_Hz:=[100.0, 0.0]", "frequency.list_Hz"),
])
def test_sweep_node_refuses_bad_parameters_in_one_line(arg, field):
    from conftest import one_line_error
    line = one_line_error("sweep_node", arg, 2)
    assert line.startswith(f"sweep_node: error: {field} = "), line
    assert "is not allowed:" in line


def test_fast_log_lines_look_like_rclpy_ones_and_respect_the_level():
    script = r"""
import rclpy
from rclpy.logging import LoggingSeverity
from railpad_sim.ros import logs
rclpy.init()
node = rclpy.create_node("log_probe")
logger = node.get_logger()
logs.log(logger, logs.INFO, "fast info 1")
logger.info("rclpy info 2")
logger.set_level(LoggingSeverity.WARN)
logs.log(logger, logs.INFO, "hidden info 3")
logs.log(logger, logs.ERROR, "fast error 4")
assert logs._direct
logs._direct = False                 # the logger fallback: one call site per severity
logger.set_level(LoggingSeverity.INFO)
for sev, text in ((logs.INFO, "fb info 5"), (logs.WARN, "fb warn 6"), (logs.ERROR, "fb error 7"),
                  (logs.INFO, "fb info 8")):
    logs.log(logger, sev, text)
node.destroy_node()
rclpy.shutdown()
"""
    env = dict(os.environ, RCUTILS_CONSOLE_OUTPUT_FORMAT="[{severity}] [{name}]: {message}")
    p = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env,
                       timeout=60)
    assert p.returncode == 0, p.stderr
    lines = [line for line in (p.stdout + p.stderr).splitlines() if "log_probe" in line]
    assert lines == ["[INFO] [log_probe]: fast info 1", "[INFO] [log_probe]: rclpy info 2",
                     "[ERROR] [log_probe]: fast error 4", "[INFO] [log_probe]: fb info 5",
                     "[WARN] [log_probe]: fb warn 6", "[ERROR] [log_probe]: fb error 7",
                     "[INFO] [log_probe]: fb info 8"], lines


def test_progress_lines_at_info_at_most_every_half_second():
    """A finished point's line is at INFO for the first point, then at most every
    PROGRESS_EVERY_S, and always for an unsettled or failed point and the last one; at DEBUG
    otherwise (the scheduler on a fake clock)."""
    from railpad_sim.sweep import scheduler as sc
    from test_scheduler import FakeClock, FakePort, config
    clock, port = FakeClock(), FakePort()
    sweep = sc.Sweep(config(freqs=tuple(100.0 + 10 * k for k in range(8))), port, clock)
    for k in range(8):
        sweep.results[k] = ({}, "/")
        sweep.progress(f"point {k + 1}", always=(k == 3))
        clock.t += 0.01
        if k == 5:
            clock.t += sc.PROGRESS_EVERY_S
    seen = [(sev, re.match(r"\[(\d)/8\]", text).group(1)) for sev, text in port.lines
            if "] point" in text]
    info, debug = sc.INFO, sc.DEBUG
    # 1: first; 4: always (unsettled/failed); 7: 0.5 s after the last INFO one; 8: the last
    assert seen == [(info, "1"), (debug, "2"), (debug, "3"), (info, "4"), (debug, "5"),
                    (debug, "6"), (info, "7"), (info, "8")], seen


class _LaunchConfiguration:
    values: dict = {}

    def __init__(self, name):
        self.name = name

    def perform(self, context):
        return self.values[self.name]


def _load_launch_file(monkeypatch, name: str, values: dict):
    """``launch/<name>`` against stand-ins of launch / launch_ros (not installed here): its
    scope and its launch description (actions record their arguments)."""
    class Action:
        def __init__(self, *args, **kwargs):
            self.args, self.kwargs = args, kwargs

    class LaunchConfiguration(_LaunchConfiguration):
        pass
    LaunchConfiguration.values = dict(values)
    mods = {
        "launch": types.SimpleNamespace(LaunchDescription=Action),
        "launch.actions": types.SimpleNamespace(
            DeclareLaunchArgument=Action, EmitEvent=Action, OpaqueFunction=Action,
            RegisterEventHandler=Action),
        "launch.event_handlers": types.SimpleNamespace(OnProcessExit=Action),
        "launch.events": types.SimpleNamespace(Shutdown=Action),
        "launch.substitutions": types.SimpleNamespace(LaunchConfiguration=LaunchConfiguration),
        "launch_ros": types.SimpleNamespace(),
        "launch_ros.actions": types.SimpleNamespace(Node=Action),
        "ament_index_python.packages": types.SimpleNamespace(
            get_package_share_directory=lambda pkg: f"/share/{pkg}"),
    }
    for mod_name, mod in mods.items():
        monkeypatch.setitem(sys.modules, mod_name, mod)
    source = (REPO / "launch" / name).read_text()
    scope = {"__name__": name.replace(".", "_")}
    exec(compile(source, name, "exec"), scope)
    ld = scope["generate_launch_description"]()
    declared = {a.args[0]: a.kwargs.get("default_value") for a in ld.args[0]
                if a.args and isinstance(a.args[0], str)}
    assert set(declared) == set(values), (sorted(declared), sorted(values))
    opaque = [a for a in ld.args[0] if "function" in a.kwargs][0]
    return scope, declared, opaque, LaunchConfiguration


def test_track_launch_file(monkeypatch):
    """track.launch.py: one track_node with namespace, use_sim_time, params_file and
    real_time_factor (empty: the file's) and its /clock topic."""
    values = {"namespace": "/t1", "use_sim_time": "true", "params_file": "/x/track.yaml",
              "real_time_factor": "", "clock_topic": "/t1/clock"}
    scope, declared, opaque, lc = _load_launch_file(monkeypatch, "track.launch.py", values)
    assert declared["params_file"] == "/share/railpad_sim/config/track.yaml"
    (node,) = opaque.kwargs["function"](None)
    assert node.kwargs["executable"] == "track_node" and node.kwargs["namespace"] == "/t1"
    assert node.kwargs["parameters"] == ["/x/track.yaml", {"use_sim_time": True}]
    assert node.kwargs["remappings"] == [("/clock", "/t1/clock")]
    lc.values.update(namespace="", use_sim_time="false", real_time_factor="0",
                     clock_topic="/clock")
    (node,) = opaque.kwargs["function"](None)
    assert node.kwargs["namespace"] is None and node.kwargs["remappings"] == []
    # the default clock topic: /clock at the root, <ns>/clock under a namespace
    for ns, want in (("", []), ("/t2", [("/clock", "/t2/clock")]),
                     ("t3/", [("/clock", "/t3/clock")])):
        lc.values.update(namespace=ns, clock_topic="")
        (node,) = opaque.kwargs["function"](None)
        assert node.kwargs["remappings"] == want, ns
    lc.values.update(namespace="/t2", clock_topic="/clock")
    (node,) = opaque.kwargs["function"](None)
    assert node.kwargs["remappings"] == [] and node.kwargs["namespace"] == "/t2"
    lc.values.update(namespace="", clock_topic="/clock")
    assert node.kwargs["parameters"][1] == {"use_sim_time": False, "real_time_factor": 0.0}
    lc.values["use_sim_time"] = "yes"
    with pytest.raises(ValueError, match="use_sim_time = 'yes' is not allowed: true or false"):
        opaque.kwargs["function"](None)


def test_launch_file_builds_both_nodes(monkeypatch):
    """sweep.launch.py against stand-ins of launch / launch_ros (not installed here)."""
    values = {"config": "/x/track.yaml", "nodes": "2", "mcap": "out.mcap", "plot": "",
              "csv": "", "out": "res", "loads": "0, 50e3", "frequencies": "100:300:100 450",
              "speeds": "", "decay": "", "pad_model": "", "amplitude": "", "pass_distance": ""}
    scope, declared, opaque, LaunchConfiguration = _load_launch_file(
        monkeypatch, "sweep.launch.py", values)
    assert declared["config"] == "/share/railpad_sim/config/track.yaml"
    read = []
    scope["load_section"] = lambda path, node: read.append((path, node)) or {
        "settling.tolerance": 1e-5, "static_loads_N": [0.0]}
    actions = opaque.kwargs["function"](None)
    assert read == [("/x/track.yaml", "sweep_node")]
    nodes = [a for a in actions if a.kwargs.get("package") == "railpad_sim"]
    tracks = [n for n in nodes if n.kwargs["executable"] == "track_node"]
    sweeps = [n for n in nodes if n.kwargs["executable"] == "sweep_node"]
    assert [t.kwargs["namespace"] for t in tracks] == ["/track_1", "/track_2"]
    from railpad_sim.cli.sweep import TRACK_NODE_OVERRIDES
    # the sweep's settings, and the sweep_node's settling.* for ending batches where it settles
    assert all(t.kwargs["parameters"][1] == {**TRACK_NODE_OVERRIDES, "settling.tolerance": 1e-5}
               for t in tracks)
    assert TRACK_NODE_OVERRIDES["command.restart_from_rest"] is True
    assert TRACK_NODE_OVERRIDES["publish.end_batch_when_settled"] is True
    assert TRACK_NODE_OVERRIDES["command.hold_when_settled_s"] > 0
    params = sweeps[0].kwargs["parameters"]
    assert params[0] == "/x/track.yaml"
    assert params[1]["track_namespaces"] == ["/track_1", "/track_2"]
    assert params[1]["output.mcap_path"] == os.path.abspath("out.mcap")
    # out:=DIR names the rest as railpad-sim sweep --out DIR does
    assert params[1]["output.plot_path"] == os.path.abspath("res/receptance.png")
    assert params[1]["output.csv_path"] == os.path.abspath("res/receptance.csv")
    assert params[1]["static_loads_N"] == [0.0, 50e3]
    assert params[1]["frequency.list_Hz"] == [100.0, 200.0, 300.0, 450.0]
    LaunchConfiguration.values.update(loads="", frequencies="", out="")
    params = [a for a in opaque.kwargs["function"](None)
              if a.kwargs.get("executable") == "sweep_node"][0].kwargs["parameters"]
    assert not {"static_loads_N", "frequency.list_Hz", "output.plot_path"} & set(params[1])
    LaunchConfiguration.values.update(speeds="20, 40", loads="50e3", out="res")
    params = [a for a in opaque.kwargs["function"](None)
              if a.kwargs.get("executable") == "sweep_node"][0].kwargs["parameters"]
    assert params[1]["speeds_m_s"] == [20.0, 40.0] and params[1]["static_loads_N"] == [50e3]
    assert params[1]["output.plot_path"] == os.path.abspath("res/speed_sweep.png")
    LaunchConfiguration.values.update(speeds="", out="")
    LaunchConfiguration.values["loads"] = "0 heavy"
    with pytest.raises(ValueError, match="loads = '0 heavy' is not allowed"):
        opaque.kwargs["function"](None)


def test_launch_file_takes_the_sweep_commands_options(monkeypatch):
    """sweep.launch.py's decay, pad_model, amplitude and pass_distance: the parameters that
    railpad-sim sweep's --decay, --pad-model, --amplitude and --pass-distance set."""
    from railpad_sim.cli.sweep import decay_track_overrides
    from railpad_sim.io.config import default_config_path
    from railpad_sim.solve.transfer import band_frequencies, third_octave_bands
    config = default_config_path()
    values = {"config": config, "nodes": "1", "mcap": "", "plot": "", "csv": "", "out": "",
              "loads": "", "frequencies": "", "speeds": "", "decay": "100 400",
              "pad_model": "nonlinear", "amplitude": "2e3", "pass_distance": "12.5"}
    scope, _, opaque, lc = _load_launch_file(monkeypatch, "sweep.launch.py", values)

    def nodes():
        actions = opaque.kwargs["function"](None)
        track = [a for a in actions if a.kwargs.get("executable") == "track_node"]
        sweep = [a for a in actions if a.kwargs.get("executable") == "sweep_node"]
        return track[0].kwargs["parameters"][1], sweep[0].kwargs["parameters"][1]
    track, sweep = nodes()
    freqs = [float(f) for f in band_frequencies(third_octave_bands(100.0, 400.0)).ravel()]
    assert sweep["frequency.list_Hz"] == freqs and sweep["amplitude_N"] == 2e3
    assert track["pad.dynamic_model"] == "nonlinear" and track["wheel.distance_m"] == 12.5
    decay = decay_track_overrides(config, freqs)
    assert decay["publish.decay_positions"] is True
    assert {k: track[k] for k in decay} == decay
    lc.values.update(decay="", pad_model="", amplitude="", pass_distance="")
    track, sweep = nodes()
    assert not {"pad.dynamic_model", "wheel.distance_m", "publish.decay_positions"} & set(track)
    assert not {"amplitude_N", "frequency.list_Hz"} & set(sweep)
    for arg, text, match in (("pad_model", "linear", "pad_model = 'linear' is not allowed"),
                             ("pass_distance", "0", "pass_distance = .* is not allowed"),
                             ("amplitude", "1 2", "amplitude = .* is not allowed"),
                             ("decay", "400", "decay = .* is not allowed")):
        lc.values[arg] = text
        with pytest.raises(ValueError, match=match):
            nodes()
        lc.values[arg] = ""
    lc.values.update(decay="100 400", frequencies="1000")      # no frequency in the bands
    with pytest.raises(ValueError, match="no frequency in the one-third-octave band"):
        nodes()


def test_launcher_stops_the_track_nodes_once_the_points_are_done():
    """railpad-sim sweep stops its track_nodes at the sweep_node's 'sweep finished' line, not
    after the plot: they would step on, competing for the cores."""
    from railpad_sim.cli import sweep as sweep_launch
    script = ("import sys, time; print('[INFO] [sweep_node]: other line', file=sys.stderr); "
              f"print('[INFO] [sweep_node]: {sweep_launch.FINISHED_MARK} 3 of 3', "
              "file=sys.stderr, flush=True); time.sleep(3)")
    sweep = subprocess.Popen([sys.executable, "-c", script], stderr=subprocess.PIPE, text=True)
    track = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    finished = threading.Event()
    relay = threading.Thread(target=sweep_launch._relay, args=(sweep.stderr, finished))
    relay.start()
    try:
        code = sweep_launch._wait(sweep, [("/", None, track)], finished)
        relay.join(5)
        assert code == 0 and finished.is_set()
        assert track.poll() is not None       # SIGINTed while the sweep was still writing
    finally:
        track.kill()
        track.wait()


# =============================================================================== one track_node
@pytest.fixture(scope="module")
def one_node_sweep(tmp_path_factory):
    """Two static loads x six frequencies around the cut-on, one track_node in /one, every
    point from rest (as ``railpad-sim sweep`` runs them)."""
    path = tmp_path_factory.mktemp("sweep") / "one.mcap"
    tn = track_node("/one", RESTART)
    sw = None
    try:
        sw = sweep_node(path, ["/one"], LOADS, FREQS, 10.0, csv=path.with_suffix(".csv"),
                        plot=path.with_suffix(".png"))
        code = sw.wait(120)
    finally:
        stop_all(sw, tn)
    assert code == 0, sw.text
    return path, sw.text


def test_results_agree_with_frequency_domain(one_node_sweep):
    path, log = one_node_sweep
    rec = read_recording(path)
    assert not rec.truncated and rec.has_summary, rec.warnings
    res = by_point(results_of(rec))
    assert set(res) == {(p0, f) for p0 in LOADS for f in FREQS}
    # rosbags reads the same results
    from rosbags.highlevel import AnyReader
    with AnyReader([path]) as reader:
        conns = [c for c in reader.connections if c.topic == "/sweep/results"]
        rb = [reader.deserialize(raw, c.msgtype).data for c, _, raw in reader.messages(conns)]
    assert len(rb) == len(res)
    for row in rb:
        assert res[(row[0], row[1])]["amplitude_m_per_N"] == row[3]
    for p0 in LOADS:
        H = fe(p0, FREQS)
        for f, h in zip(FREQS, H):
            r = res[(p0, f)]
            assert r["settled"] and r["amplitude_N"] == 1.0
            assert r["amplitude_m_per_N"] == pytest.approx(abs(h), rel=0.01), (p0, f)
            assert abs(r["phase_deg"] - math.degrees(np.angle(h))) < 1.0, (p0, f)
    # the CSV and plot written after the sweep carry the same numbers
    table = read_csv(str(path.with_suffix(".csv")))
    assert path.with_suffix(".csv").read_text().splitlines()[0] == ",".join(CSV_COLUMNS)
    assert table["frequency_Hz"].size == len(res)
    for p0, f, a in zip(table["static_load_N"], table["frequency_Hz"],
                        table["amplitude_m_per_N"]):
        assert res[(p0, f)]["amplitude_m_per_N"] == a
    assert path.with_suffix(".png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert re.search(r"\[12/12\].*ETA", log)


def test_analyze_decides_every_point_as_the_sweep_did(one_node_sweep):
    """railpad-sim analyze recomputes each point from the raw samples by the sweep's own
    decision (the one settling engine, fed batch by batch as the sweep fed it): the same
    "settled" and the same numbers (rounding only), though the track node's batches run on
    up to 100 steps past the deciding step (a fit of the batch's last periods would differ)."""
    import json

    from conftest import executable
    path, _ = one_node_sweep
    p = subprocess.run([executable("railpad-sim"), "analyze", str(path), "--json"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert len(out["points"]) == len(LOADS) * len(FREQS)
    assert out["online_differences"] == [], out["online_differences"]
    for point in out["points"]:
        online = point["online"]
        assert point["settled"] == bool(online["settled"]), point
        assert point["amplitude_m_per_N"] == pytest.approx(online["amplitude_m_per_N"],
                                                           rel=1e-12)
        assert point["phase_deg"] == pytest.approx(online["phase_deg"], abs=1e-9)
        assert point["change"] == pytest.approx(online["change"], rel=1e-9)
        assert point["periods"] == online["periods"]
    assert "not settled" not in p.stderr


def test_sweep_numbers_are_the_core_batched_runs(one_node_sweep):
    """Over DDS, from rest, the sweep's points are exactly the ROS-free batched time-domain run
    at the track_node's step (same checks, windows and fits; rounding only): the ROS layer adds
    nothing to the numbers."""
    from railpad_sim.solve.steady import batched_steady_state
    res = by_point(results_of(read_recording(one_node_sweep[0])))
    cfg = load_track_config()
    model = cfg.model()
    for p0 in LOADS:
        lin = linearise(model, solve_static(model, p0, cfg.newton))
        core = batched_steady_state(lin, FREQS, DT, SettlingCriteria())
        for f, ss in zip(FREQS, core):
            r = res[(p0, f)]
            assert r["periods"] == ss.periods and r["settled"] == ss.settled, (p0, f)
            assert r["amplitude_m_per_N"] == pytest.approx(ss.amplitude_m_per_N, rel=1e-8)
            assert r["phase_deg"] == pytest.approx(ss.phase_deg, abs=1e-7), (p0, f)
            assert r["change"] == pytest.approx(ss.change, rel=1e-6), (p0, f)
    assert "carries its motion over" not in one_node_sweep[1]


def test_recording_counts_qos_and_metadata(one_node_sweep):
    path, log = one_node_sweep
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader
    from rosbags.interfaces import QosDurability, QosReliability
    expected_topics = {"/one/load_command", "/one/load_point/samples", "/one/rail/displacement",
                       "/one/pads/force", "/one/rail/node_positions", "/one/pads/positions",
                       "/clock", "/sweep/results"}
    # mcap_ros2 decodes every message; its counts agree with the summary's statistics
    counts = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        stats = reader.get_summary().statistics
        channels = reader.get_summary().channels
        for _, channel, _, _msg in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    assert {channels[c].topic: n for c, n in stats.channel_message_counts.items() if n} == counts
    assert expected_topics <= set(counts), counts
    with AnyReader([path]) as reader:
        rb_counts = {c.topic: c.msgcount for c in reader.connections if c.msgcount}
        qos = {c.topic: c.ext.offered_qos_profiles[0] for c in reader.connections}
        n = 0
        for c, _, raw in reader.messages():
            reader.deserialize(raw, c.msgtype)
            n += 1
    assert rb_counts == counts and n == sum(counts.values())
    # what the sweep itself published is all there, exactly
    pub = published_counts(log)
    assert pub == {"/one/load_command": counts["/one/load_command"],
                   "/sweep/results": counts["/sweep/results"]}
    assert counts["/sweep/results"] == len(LOADS) * len(FREQS)
    assert counts["/one/load_command"] >= len(LOADS) * len(FREQS)
    assert "recording complete: no samples lost" in log
    # the track_node's sample stream: no gaps, and every point's command is covered
    rec = read_recording(path)
    batches = batches_by_ns(rec)["/one"]
    assert assert_contiguous(batches, "/one") == 1          # one life, no break
    for r in results_of(rec):
        cmd = (r["static_load_N"], 1.0, r["frequency_Hz"])
        mine = [b for b in batches if b[2] == cmd]
        starts = {b[1] for b in mine}
        spp = 1 / (r["frequency_Hz"] * DT)
        assert sum(b[3] for b in mine) >= r["periods"] * spp - 1
        assert len(starts) >= 1
    # recorded QoS is the publishers'
    assert qos["/one/load_point/samples"].reliability == QosReliability.RELIABLE
    assert qos["/one/load_point/samples"].depth == 1000
    assert qos["/one/rail/displacement"].reliability == QosReliability.BEST_EFFORT
    assert qos["/one/pads/positions"].durability == QosDurability.TRANSIENT_LOCAL
    # the metadata explains the file: live track parameters, track_node settings, sweep
    meta = rec.metadata
    assert meta["track"] == load_track_config().to_flat()
    assert meta["track_node"]["integration.dt_s"] == DT
    assert meta["track_node"]["source"] == "live"
    assert meta["track_node"]["real_time_factor"] == 0.0
    assert meta["sweep"]["static_loads_N"] == list(LOADS)
    assert meta["sweep"]["frequencies_Hz"] == list(FREQS)
    assert meta["sweep"]["settling.tolerance"] == 1e-4
    assert meta["sweep"]["track_namespaces"] == ["/one"]


# =============================================================================== interruptions
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_mid_sweep_leaves_a_valid_file(tmp_path, sig):
    ns = f"/int{sig}"
    path = tmp_path / "cut.mcap"
    tn = track_node(ns, "real_time_factor:=0.3")
    sw = None
    try:
        sw = sweep_node(path, [ns], [0.0], np.arange(100.0, 400.0, 15.0), 10.0)
        sw.wait_for(r"\[3/20\]", timeout=60)
        sw.p.send_signal(sig)
        code = sw.wait(30)
    finally:
        stop_all(sw, tn)
    assert code == 130, sw.text
    m = re.search(r"sweep interrupted: (\d+) of 20 points done", sw.text)
    assert m, sw.text
    done = int(m.group(1))
    assert 3 <= done < 20
    rec = read_recording(path)
    assert not rec.truncated and rec.has_summary, rec.warnings
    assert len(results_of(rec)) == done
    assert rec.topics[f"{ns}/load_point/samples"].message_count > 0
    assert "Traceback" not in sw.text


def test_track_node_absent_fails_within_the_timeout(tmp_path):
    # when it fails (the wait, then point_attempts timeouts) is the scheduler's, on a fake
    # clock: test_scheduler.test_no_node_at_all_fails_after_attempts_times_timeout
    path = tmp_path / "none.mcap"
    sw = sweep_node(path, ["/nobody"], [0.0], [200.0, 300.0], 2.0)
    code = sw.wait(120)
    assert code == 1, sw.text
    assert "no track_node answered within 2 s" in sw.text
    assert "2 point(s) failed" in sw.text and "P0 0 kN, 300 Hz" in sw.text
    rec = read_recording(path)
    assert rec.has_summary and rec.metadata["track_node"]["source"] == "yaml"


def test_track_node_stopped_then_restarted(tmp_path):
    ns = "/restart"
    path = tmp_path / "restart.mcap"
    freqs = np.arange(100.0, 400.0, 25.0)
    timeout = 4.0
    tn = track_node(ns, "real_time_factor:=0.3")
    tn2 = sw = None
    try:
        # attempts enough for a slow restart: each 4 s with no node answering takes one from
        # every waiting point, and a track_node's start-up on a loaded machine takes >12 s
        sw = sweep_node(path, [ns], [0.0], freqs, timeout, "point_attempts:=30")
        sw.wait_for(r"\[2/12\]", timeout=60)
        tn.stop()
        # how soon a silent node is noticed is the scheduler's (fake clock:
        # test_scheduler.test_silent_node_hands_its_point_over_and_answers_again)
        sw.wait_for(r"track_node /restart is not answering", timeout=120)
        assert sw.p.poll() is None
        tn2 = track_node(ns, "real_time_factor:=0.3")
        code = sw.wait(90)
    finally:
        stop_all(sw, tn, tn2)
    assert code == 0, sw.text
    assert "goes back to the queue" in sw.text
    assert "restarted or reset" in sw.text
    assert "sample(s) lost" not in sw.text and "recording complete: no samples lost" in sw.text
    rec = read_recording(path)
    res = by_point(results_of(rec))
    assert set(res) == {(0.0, f) for f in freqs}
    H = fe(0.0, freqs)
    for f, h in zip(freqs, H):
        assert res[(0.0, f)]["amplitude_m_per_N"] == pytest.approx(abs(h), rel=0.01)
    # both lives of the track_node are in the file, each without gaps
    assert assert_contiguous(batches_by_ns(rec)[ns], ns) == 2


def test_refused_points_fail_and_the_rest_completes(tmp_path):
    """A load the track_node refuses (pad lift-off) and a frequency above its limit."""
    path = tmp_path / "refused.mcap"
    tn = track_node("/refuse")
    sw = None
    try:
        sw = sweep_node(path, ["/refuse"], [-1e6, 0.0], [200.0, 2500.0], 3.0)
        code = sw.wait(60)
    finally:
        stop_all(sw, tn)
    assert code == 1, sw.text
    # refused on the node's own model before any command: no resends, no retries (issue 16)
    assert "would reject it: static_load_N = -1000000.0 is not allowed" in sw.text
    assert "ignores the command" not in sw.text and "goes back to the queue" not in sw.text
    assert "3 point(s) failed" in sw.text
    for label in ("P0 -1000 kN, 200 Hz", "P0 -1000 kN, 2500 Hz", "P0 0 kN, 2500 Hz"):
        assert label in sw.text.split("3 point(s) failed")[1]
    assert "would reject it: frequency_Hz = 2500.0 is not allowed" in sw.text
    res = by_point(results_of(read_recording(path)))
    assert set(res) == {(0.0, 200.0)}


# ======================================================================== several track_nodes
def sweep_like_one_node(path, one_node_sweep, *tracks):
    """The one-node sweep's points over the (started) track_node ``tracks``; asserts that it
    completes with the one-node numbers, to rounding (the stepper's absolute times differ
    between nodes). Returns the sweep_node's process, the recording and its results."""
    sw = None
    try:
        sw = sweep_node(path, [t.ns for t in tracks], LOADS, FREQS, 10.0)
        code = sw.wait(120)
    finally:
        stop_all(sw, *tracks)
    assert code == 0, sw.text
    one = by_point(results_of(read_recording(one_node_sweep[0])))
    rec = read_recording(path)
    got = by_point(results_of(rec))
    assert set(got) == set(one)
    for key in one:
        for field in ("amplitude_m_per_N", "change"):
            assert got[key][field] == pytest.approx(one[key][field], rel=1e-8), (key, field)
        assert got[key]["phase_deg"] == pytest.approx(one[key]["phase_deg"], abs=1e-8), key
        assert got[key]["periods"] == one[key]["periods"], key
    return sw, rec, got


def test_two_track_nodes_give_the_one_node_results(tmp_path, one_node_sweep):
    """Points from rest depend on nothing but their command: the two-node sweep's numbers are
    the one-node sweep's, to rounding (the stepper's absolute times differ between nodes)."""
    sw, rec, two = sweep_like_one_node(tmp_path / "two.mcap", one_node_sweep,
                                       track_node("/pa", RESTART), track_node("/pb", RESTART))
    # both worked; each kept its static load while frequencies remained (few re-linearisings)
    cmds = {ns: [m.message.x for m in rec.messages_on(f"{ns}/load_command")]
            for ns in ("/pa", "/pb")}
    assert cmds["/pa"] and cmds["/pb"], cmds
    for ns, p0s in cmds.items():
        changes = sum(1 for x, y in zip(p0s, p0s[1:]) if x != y)
        assert changes <= 2, (ns, p0s)
    assert "static load 100 kN after" not in sw.text     # from rest: nothing rings
    assert "carries its motion over" not in sw.text
    m = re.search(r"points per track_node: /pa: (\d+), /pb: (\d+)", sw.text)
    assert m and int(m.group(1)) > 0 and int(m.group(2)) > 0, sw.text
    for ns in ("/pa", "/pb"):
        assert_contiguous(batches_by_ns(rec)[ns], ns)


HOLD = ("publish.end_batch_when_settled:=true", "command.hold_when_settled_s:=0.3")


def test_holding_track_nodes_give_the_one_node_results(tmp_path, one_node_sweep):
    """Track nodes that stop stepping where a point has settled (as railpad-sim sweep runs
    them) give the one-node numbers; one whose settling.* are looser than the sweep's holds
    before the sweep has decided: warned at start-up, its points hand over late (after the
    hold) but with the same numbers; every stream stays gap-free."""
    sw, rec, two = sweep_like_one_node(
        tmp_path / "hold.mcap", one_node_sweep, track_node("/ha", RESTART, *HOLD),
        track_node("/hb", RESTART, *HOLD, "settling.tolerance:=1e-2"))
    assert "track_node /hb ends its batches or holds where ITS settling.*" in sw.text
    assert "track_node /ha ends its batches" not in sw.text
    m = re.search(r"points per track_node: /ha: (\d+), /hb: (\d+)", sw.text)
    assert m and int(m.group(1)) > 0 and int(m.group(2)) > 0, sw.text
    for ns in ("/ha", "/hb"):
        assert_contiguous(batches_by_ns(rec)[ns], ns)
    # /ha stopped within 100 steps of each point's deciding sample: no steps under a point
    # after its result beyond that, where without the hold ~150 or more follow
    batches = batches_by_ns(rec)["/ha"]
    ran = 0
    for (p0, f0), r in two.items():
        under = [bt for bt in batches if bt[2] == (p0, 1.0, f0)]
        if not under:
            continue                     # a point /hb ran
        ran += 1
        last_run = [bt for bt in under if bt[1] == under[-1][1]]
        steps = sum(bt[3] for bt in last_run)
        deciding = int(np.rint(r["periods"] / (f0 * DT)))
        assert deciding <= steps < deciding + 100, ((p0, f0), deciding, steps)
    assert ran > 0


def test_sweep_with_use_sim_time_on_every_node(tmp_path):
    """use_sim_time:=true on every node, as launch files often set it: the track node paces on
    the wall clock (it owns simulated time), and the sweep_node's timeouts and supervision run
    on the wall clock too, through holds in which /clock stands still."""
    path = tmp_path / "simtime.mcap"
    tn = track_node("/simtime", RESTART, "use_sim_time:=true", *HOLD)
    sw = None
    try:
        sw = sweep_node(path, ["/simtime"], [0.0, 50e3], [200.0, 330.0], 10.0,
                        "use_sim_time:=true")
        code = sw.wait(120)
    finally:
        stop_all(sw, tn)
    assert code == 0, sw.text
    assert "sweep finished: 4 of 4 points" in sw.text, sw.text
    assert len(results_of(read_recording(path))) == 4


def test_killed_track_node_hands_its_points_to_the_other(tmp_path):
    path = tmp_path / "kill.mcap"
    freqs = np.arange(100.0, 400.0, 50.0)
    # /ka, which takes over, also stops where a point has settled (real-time paced)
    a = track_node("/ka", "real_time_factor:=0.3", *HOLD)
    b = track_node("/kb", "real_time_factor:=0.3")
    sw = None
    try:
        sw = sweep_node(path, ["/ka", "/kb"], LOADS, freqs, 3.0)
        sw.wait_for(r"\] P0 .* on /kb;", timeout=60)
        b.p.kill()
        code = sw.wait(120)
    finally:
        stop_all(sw, a, b)
    assert code == 0, sw.text
    # these nodes carry their motion over (the default): the sweep says what that means and
    # waits out the ringing of a static load step before measuring
    assert "track_node /ka carries its motion over" in sw.text
    assert re.search(r"track_node /k[ab]: static load 100 kN after .* \(< ", sw.text), sw.text
    assert "track_node /kb is not answering" in sw.text
    assert "goes back to the queue" in sw.text
    res = by_point(results_of(read_recording(path)))
    assert set(res) == {(p0, f) for p0 in LOADS for f in freqs}
    m = re.search(r"points per track_node: /ka: (\d+), /kb: (\d+)", sw.text)
    assert m and int(m.group(1)) > int(m.group(2)) >= 1, sw.text
    for p0 in LOADS:
        for f, h in zip(freqs, fe(p0, freqs)):
            assert res[(p0, f)]["amplitude_m_per_N"] == pytest.approx(abs(h), rel=0.01)


# =============================================================================== railpad-sim sweep
def test_cli_sweep_writes_mcap_plot_csv(tmp_path):
    from conftest import executable
    env = dict(os.environ)
    env.pop("ROS_DOMAIN_ID")                    # the launcher picks a private one
    out = tmp_path / "out"
    p = subprocess.run([executable("railpad-sim"), "sweep", "--out", str(out), "--load", "0",
                        "50e3", "--freq", "200:240:20", "--timeout", "10"],
                       capture_output=True, text=True, timeout=120, env=env, cwd=tmp_path)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "ROS_DOMAIN_ID=" in p.stderr and "[6/6]" in p.stderr
    table = read_csv(str(out / "receptance.csv"))
    assert sorted(zip(table["static_load_N"], table["frequency_Hz"])) == [
        (p0, f) for p0 in (0.0, 50e3) for f in (200.0, 220.0, 240.0)]
    assert (out / "receptance.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rec = read_recording(out / "sweep.mcap")
    assert rec.has_summary and len(results_of(rec)) == 6
    assert rec.metadata["track_node"]["source"] == "live"


def test_cli_sweep_ctrl_c_stops_both_and_leaves_a_valid_file(tmp_path):
    from conftest import executable
    mcap = tmp_path / "c.mcap"
    p = Proc([executable("railpad-sim"), "sweep", "--mcap", str(mcap), "--load", "0",
              "--freq", "10:1000:10", "--timeout", "10"], cwd=tmp_path)
    try:
        # progress comes at INFO at most every 0.5 s: any point from the second on will do
        p.wait_for(r"\[([2-9]|[1-9][0-9])/100\]", timeout=60)
        p.p.send_signal(signal.SIGINT)
        code = p.wait(60)
    finally:
        p.stop(signal.SIGKILL)
    assert code == 130, p.text
    assert "Traceback" not in p.text
    # the closing report after the signal: on stderr, not through a shut-down context
    assert "Failed to publish log message" not in p.text, p.text
    assert re.search(r"\[INFO\] \[sweep_node\]: sweep interrupted: \d+ of 100 points", p.text)
    rec = read_recording(mcap)
    assert rec.has_summary and not rec.truncated
    assert 2 <= len(results_of(rec)) < 100
    # the YAML's relative plot / CSV paths: the partial results, in the working directory
    assert len(read_csv(str(tmp_path / "receptance.csv"))["frequency_Hz"]) == \
        len(results_of(rec))


@pytest.mark.parametrize("args, what", [
    (["--freq", "0:10:1"], "--freq"),
    (["--freq", "abc"], "--freq"),
    (["--load", "nan"], "--load"),
    (["--timeout", "0"], "--timeout"),
    (["--nodes", "0"], "--nodes"),
    (["--amplitude", "-1"], "--amplitude"),
    (["--bogus"], "unrecognized"),
    (["--speeds", "10,x"], "--speeds = '10,x' is not allowed"),
    (["--speeds", "10", "200", "--load", "5e4"], "speeds_m_s = [10.0, 200.0] is not allowed"),
    (["--speeds", "20"], "static_loads_N = [0.0, 25000.0"),      # 0 N: no wheel load
    (["--speeds", "20", "--load", "5e4", "--pass-distance", "0"], "--pass-distance"),
    (["--speeds", "20", "--load", "5e4", "--pass-distance", "5e-324"], "--pass-distance"),
])
def test_cli_sweep_bad_args_exit_2_one_line(args, what, tmp_path):
    from conftest import executable
    p = subprocess.run([executable("railpad-sim"), "sweep", *args], capture_output=True,
                       text=True, timeout=60, cwd=tmp_path)
    assert p.returncode == 2, (p.stdout, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("railpad-sim: error:") and what in lines[0], \
        p.stderr


def test_cli_sweep_two_nodes_keep_their_own_clocks(tmp_path):
    # with several track nodes each simulated time goes to <ns>/clock, never interleaved
    from conftest import executable
    env = dict(os.environ)
    env.pop("ROS_DOMAIN_ID")
    out = tmp_path / "out2"
    p = subprocess.run([executable("railpad-sim"), "sweep", "--out", str(out), "--nodes", "2",
                        "--load", "0", "50e3", "--freq", "200:240:20", "--timeout", "10"],
                       capture_output=True, text=True, timeout=180, env=env, cwd=tmp_path)
    assert p.returncode == 0, p.stdout + p.stderr
    rec = read_recording(out / "sweep.mcap")
    assert len(results_of(rec)) == 6
    counts = {t: info.message_count for t, info in rec.topics.items()}
    assert "/clock" not in counts, counts        # no empty channel either
    for ns in ("/track_1", "/track_2"):
        ticks = [m.message.clock.sec * 10**9 + m.message.clock.nanosec
                 for m in rec.messages_on(f"{ns}/clock")]
        assert len(ticks) > 0 and all(b >= a for a, b in zip(ticks, ticks[1:])), ns



def test_parameter_overrides_are_numbers_to_rcl():
    """``-p name:=value`` is YAML 1.1 to rcl: an exponent without a '.' (1e-05) is a string
    there, which the node refuses as not a number."""
    from railpad_sim.cli.sweep import _yaml_value
    assert [_yaml_value(v) for v in (1e-05, 2.5, 1e20, 3.0, -4e-7)] == \
        ["1.0e-05", "2.5", "1.0e+20", "3.0", "-4.0e-07"]
    import yaml
    assert all(isinstance(yaml.safe_load(_yaml_value(v)), float) for v in (1e-05, 1e20, -4e-7))
