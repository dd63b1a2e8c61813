"""``railpad-sim analyze``: sweep recordings analysed from their raw samples.

Recordings are made here the way sweep_node makes them (TrackSimulation stepped directly, topics
written with McapRecorder), copied by a second writer (rosbags), cut short, or made by the real
sweep_node when it is installed.
"""
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from railpad_sim.analysis import compare, points, recorded, records
from railpad_sim.analysis import text as analysis_text
from railpad_sim.cli import analyze
from railpad_sim.io.config import load_track_config
from railpad_sim.io.recording import McapRecorder
from railpad_sim.io.recording_reader import read_recording
from railpad_sim.io.report import CSV_COLUMNS, read_csv
from railpad_sim.io.wire.results import LABEL as RESULTS_LABEL
from railpad_sim.io.wire.samples import SampleBatch
from railpad_sim.solve.frequency import fe_receptance
from railpad_sim.solve.linear import linearise
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.steady import fit_harmonic
from railpad_sim.solve.track_config import TrackConfig
from railpad_sim.sweep.simulation import LoadCommand, TrackSimulation

REPO = Path(__file__).resolve().parents[1]
DT = 2.5e-5
LOADS = (0.0, 100e3)
# samples per period at DT: 400, 173.9 (not an integer), 85.1 (not an integer)
FREQS = (100.0, 230.0, 470.0)
P1 = 1000.0

RELIABLE = {"reliability": "reliable", "depth": 10}
QOS = {"load_command": RELIABLE,
       "load_point/samples": {"reliability": "reliable", "depth": 1000},
       "rail/displacement": {"reliability": "best_effort", "depth": 5},
       "pads/force": {"reliability": "best_effort", "depth": 5},
       "rail/node_positions": {"reliability": "reliable", "durability": "transient_local",
                               "depth": 1},
       "pads/positions": {"reliability": "reliable", "durability": "transient_local",
                          "depth": 1}}
F64MA = "std_msgs/msg/Float64MultiArray"
TYPES = {"load_command": "geometry_msgs/msg/Vector3", "load_point/samples": F64MA,
         "rail/displacement": F64MA, "pads/force": F64MA, "rail/node_positions": F64MA,
         "pads/positions": F64MA}


def array(label, values):
    values = np.asarray(values, dtype=float)
    return {"layout": {"dim": [{"label": label, "size": values.size, "stride": values.size}],
                       "data_offset": 0}, "data": values}


def batch(first, start, cmd, y, version=2):
    """A sample batch as a dict, in layout version 2 (or the old version 1)."""
    n = y.size
    head = [first, DT, start, cmd.static_load_N, cmd.amplitude_N, cmd.frequency_Hz]
    if version == 1:
        layout = {"dim": [{"label": "meta", "size": 6, "stride": 6 + n},
                          {"label": "displacement_m", "size": n, "stride": n}],
                  "data_offset": 0}
    else:
        layout = {"dim": [{"label": "displacement_m", "size": n, "stride": n}],
                  "data_offset": 6}
    return {"layout": layout, "data": np.concatenate([head, y])}


class FakeSweep:
    """What sweep_node + track_node would put in a recording, stepped without ROS."""

    def __init__(self, rec, config, ns, chunk=700, window=2, tolerance=1e-4):
        self.rec, self.ns, self.chunk = rec, ns, chunk
        self.window, self.tolerance = window, tolerance
        self.sim = TrackSimulation(config, DT)
        for suffix, msg_type in TYPES.items():
            rec.add_topic(f"{ns}/{suffix}", msg_type, QOS[suffix])
        rec.add_topic("/clock", "rosgraph_msgs/msg/Clock", RELIABLE)
        rec.add_topic("/sweep/results", F64MA, RELIABLE)
        self.write("rail/node_positions", array("node_x_m", self.sim.model.node_x_m))
        self.write("pads/positions", array("pad_x_m", self.sim.model.pad_x_m))

    def now(self):
        return round(self.sim.step * DT * 1e9) + 1_000_000_000

    def write(self, suffix, msg):
        topic = suffix if suffix.startswith("/") else f"{self.ns}/{suffix}"
        self.rec.write(topic, msg, self.now())

    def command(self, cmd):
        self.write("load_command", {"x": cmd.static_load_N, "y": cmd.amplitude_N,
                                    "z": cmd.frequency_Hz})
        self.sim.apply(cmd)

    def advance(self, n):
        """Step n steps, publishing batches, the clock and snapshots; return (steps, y)."""
        steps, ys = [], []
        while n > 0:
            k = min(self.chunk, n)
            first = self.sim.step + 1
            y = self.sim.advance(k)
            self.write("load_point/samples", batch(first, self.sim.load_start_step,
                                                   self.sim.command, y))
            steps.append(first + np.arange(k))
            ys.append(y)
            sec, nsec = divmod(round(self.sim.step * DT * 1e9), 10**9)
            self.write("/clock", {"clock": {"sec": sec, "nanosec": nsec}})
            n -= k
        self.write("rail/displacement", array("node_displacement_m",
                                              self.sim.node_displacement_m()))
        self.write("pads/force", array("pad_force_N", self.sim.pad_force_N()))
        return np.concatenate(steps), np.concatenate(ys)

    def point(self, p0, f0, max_periods=60):
        """Drive (p0, P1, f0) until two fits one period apart agree; write the result."""
        cmd = LoadCommand(p0, P1, f0)
        self.command(cmd)
        start = self.sim.load_start_step
        period = 1 / f0
        steps, ys = [], []
        for _ in range(max_periods):
            target = start + math.ceil((len(steps) + 1) * period / DT)
            s, y = self.advance(target - self.sim.step)
            steps.append(s)
            ys.append(y)
            if len(steps) < self.window + 1:
                continue
            t = (np.concatenate(steps) - start) * DT
            yy = np.concatenate(ys)
            end = t[-1]
            last = t > end - self.window * period + 1e-12
            prev = (t > end - (self.window + 1) * period + 1e-12) & (t <= end - period + 1e-12)
            z1, _ = fit_harmonic(t[last], yy[last], f0)
            z0, _ = fit_harmonic(t[prev], yy[prev], f0)
            change = abs(z1 - z0) / abs(z1)
            if change <= self.tolerance:
                break
        h = z1 / P1
        self.write("/sweep/results", array(RESULTS_LABEL, [
            p0, f0, P1, abs(h), math.degrees(np.angle(h)), len(steps), change,
            float(change <= self.tolerance)]))
        # a little more runs under this command before the next one lands, as over DDS
        self.advance(37)
        return h

    def run(self, loads, freqs):
        out = {}
        for p0 in loads:
            self.command(LoadCommand(p0, 0.0, 0.0))
            self.advance(4000)
            for f0 in freqs:
                out[(p0, f0)] = self.point(p0, f0)
        return out


def metadata(config, window=2, tolerance=1e-4):
    return {"track": config.to_flat(), "track_node": {"integration.dt_s": DT},
            "sweep": {"settling.window_periods": window, "settling.min_periods": 3,
                      "settling.tolerance": tolerance, "amplitude_N": P1}}


def make_recording(path, config=None, loads=LOADS, freqs=FREQS, namespaces=("/track",),
                   with_metadata=True):
    config = config or load_track_config()
    online = {}
    with McapRecorder(path, metadata(config) if with_metadata else None) as rec:
        for ns in namespaces:
            online[ns] = FakeSweep(rec, config, ns).run(loads, freqs)
    return online


def fe(config, p0, freqs):
    model = config.model()
    lin = linearise(model, solve_static(model, p0, config.newton))
    return fe_receptance(lin.system, lin.load_dof, freqs)


def run_cli(exe, *args):
    return subprocess.run([exe("railpad-sim"), *map(str, args)], capture_output=True,
                          text=True, timeout=300)


def one_line_error(p):
    assert p.returncode == 2, (p.returncode, p.stdout, p.stderr)
    assert "Traceback" not in p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("railpad-sim: error: "), p.stderr
    return lines[0]


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    path = tmp_path_factory.mktemp("runs") / "sweep.mcap"
    online = make_recording(path)
    return path, online


# --------------------------------------------------------------------------- core


def test_recording_matches_frequency_domain(default_run):
    path, online = default_run
    run = recorded.analyze_recording(path)
    cfg = load_track_config()
    assert run.namespaces == ["/track"] and not run.truncated
    assert run.config_source == "the recording's railpad_sim metadata" and not run.notes
    assert [(p.static_load_N, p.frequency_Hz) for p in run.points] == \
        [(p0, f) for p0 in LOADS for f in FREQS]
    for p0 in LOADS:
        ref = fe(cfg, p0, FREQS)
        got = np.array([p.receptance_m_per_N for p in run.points if p.static_load_N == p0])
        np.testing.assert_allclose(np.abs(got), np.abs(ref), rtol=0.01)
        assert np.all(np.abs(np.degrees(np.angle(got / ref))) < 0.6)
    # settledness: change against the window one period earlier, judged by the stored tolerance
    assert all(p.change < 1e-3 and p.settled == (p.change <= 1e-4) for p in run.points)
    assert sum(p.settled for p in run.points) >= 3
    assert run.max_fe_deviation()["amplitude_rel"] < 0.01
    # non-integer samples per period were handled
    assert {round(p.samples_per_period, 1) for p in run.points} == {400.0, 173.9, 85.1}
    # the online results were matched and agree (same samples, windows a few steps apart)
    assert len(run.online_results) == 6
    assert all(p.online is not None for p in run.points)
    assert run.online_differences() == []
    # static tables for the run's loads, paper Table 1 at the load
    (table,) = run.static_tables
    assert table.static_loads_N == list(LOADS)
    assert table.x_m[:2] == pytest.approx([0.0, 0.6])
    assert table.preload_N[0][1] == pytest.approx(62.57e3, rel=0.01)
    assert table.stiffness_N_per_m[0][0] == pytest.approx(20e6, rel=1e-3)


def rewrite(src, path, edit):
    """A copy of the recording ``src`` at ``path``, each message replaced by ``edit(message)``
    where that is not None (a dict written through the recorder)."""
    rec = read_recording(src, decode=True)
    with McapRecorder(path, rec.metadata) as out:
        for info in rec.topics.values():
            out.add_topic(info.topic, info.msg_type, info.qos_profiles)
        for m in rec.messages:
            msg = edit(m)
            if msg is None:
                out.write_raw(m.topic, m.data, m.log_time_ns, m.publish_time_ns)
            else:
                out.write(m.topic, msg, m.log_time_ns)
    return path


def test_a_recording_in_the_old_layout_gives_the_same_points(tmp_path, default_run):
    """Message layout 1 (contracts 1 and 2: [meta, displacement_m] samples, results labelled
    'result') is still read: the same points as the file in layout 2."""
    from railpad_sim.io.wire import results as wire_results
    from railpad_sim.io.wire import samples as wire_samples
    src, _ = default_run

    def old_layout(m):
        if m.topic.endswith("/load_point/samples"):
            b = wire_samples.from_cdr(m.data)
            return batch(b.first_step, b.load_start_step, b.command,
                         np.asarray(b.displacement_m), version=1)
        if m.topic == "/sweep/results":
            r = wire_results.from_cdr(m.data)
            return array("result", [r[k] for k in wire_results.FIELDS])
        return None

    path = rewrite(src, tmp_path / "v1.mcap", old_layout)
    new, old = recorded.analyze_recording(src), recorded.analyze_recording(path)
    assert len(old.points) == len(new.points) == len(LOADS) * len(FREQS)
    for a, b in zip(new.points, old.points):
        assert (a.static_load_N, a.frequency_Hz, a.settled, a.periods) == \
            (b.static_load_N, b.frequency_Hz, b.settled, b.periods)
        assert a.receptance_m_per_N == b.receptance_m_per_N
        assert b.online is not None and b.online == a.online
    assert old.online_differences() == [] and not any("skipped" in w for w in old.warnings)


def test_fit_uses_whole_periods_with_non_integer_samples_per_period():
    # a pure harmonic on top of a constant, 173.9 samples per period, any window phase
    f0, p1 = 230.0, 2.0
    steps = np.arange(10, 5000)
    t = (steps - 10) * DT
    h = 3e-9 * np.exp(-0.7j)
    y = 1e-3 + p1 * (h.real * np.sin(2 * np.pi * f0 * t) + h.imag * np.cos(2 * np.pi * f0 * t))
    cmd = LoadCommand(5.0, p1, f0)
    b = SampleBatch(10, DT, 10, cmd, y[:1])
    rest = SampleBatch(11, DT, 10, cmd, y[1:])
    point, why = points.steady_point("/x", [rest, b], window_periods=2)
    assert why is None
    assert point.receptance_m_per_N == pytest.approx(h, rel=1e-9)
    assert point.change < 1e-9 and point.settled
    assert point.periods == pytest.approx(4989 * DT * f0)
    # too short: fewer than window_periods periods
    point, why = points.steady_point("/x", [SampleBatch(11, DT, 10, cmd, y[1:200])])
    assert point is None and "load periods" in why


def test_reports_online_results_that_differ(tmp_path, default_run):
    # rewrite the recording with one online result off by 5 %
    src, _ = default_run
    edited = []

    def one_result_off(m):
        if m.topic == "/sweep/results" and not edited:
            data = list(m.message.data)
            data[3] *= 1.05
            edited.extend(data)
            return array("result", data)
        return None

    path = rewrite(src, tmp_path / "edited.mcap", one_result_off)
    run = recorded.analyze_recording(path)
    (bad,) = run.online_differences()
    assert (bad.static_load_N, bad.frequency_Hz) == (edited[0], edited[1])
    assert bad.online_difference()["amplitude_rel"] == pytest.approx(-0.05 / 1.05, rel=0.01)
    text = analysis_text.format_run(run)
    assert "1 differ by more than 0.001" in text


def test_several_namespaces_and_unsettled_points(tmp_path):
    cfg = TrackConfig.from_flat({"track.bays": 60})   # not the default: must be used
    path = tmp_path / "two.mcap"
    make_recording(path, cfg, loads=(50e3,), freqs=(300.0,), namespaces=("", "/b"))
    run = recorded.analyze_recording(path)
    assert run.namespaces == ["", "/b"]
    assert len(run.points) == 2 and all(p.online is not None for p in run.points)
    ref = fe(cfg, 50e3, [300.0])[0]
    for p in run.points:
        assert abs(p.receptance_m_per_N / ref - 1) < 0.01
    assert run.configs[""].geometry.bays == 60


# --------------------------------------------------------------------------- command line


def test_cli_csv_plot_and_report(exe, tmp_path, default_run):
    path, _ = default_run
    csv, png = tmp_path / "a.csv", tmp_path / "a.png"
    p = run_cli(exe, "analyze", path, "--csv", csv, "--plot", png)
    assert p.returncode == 0, p.stderr
    assert "Traceback" not in p.stderr
    assert csv.read_text().splitlines()[0] == ",".join(CSV_COLUMNS)
    data = read_csv(str(csv))
    assert data["frequency_Hz"].size == len(LOADS) * len(FREQS)
    cfg = load_track_config()
    for p0 in LOADS:
        sel = data["static_load_N"] == p0
        np.testing.assert_allclose(data["amplitude_m_per_N"][sel], np.abs(fe(cfg, p0, FREQS)),
                                   rtol=0.01)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    out = p.stdout
    assert "frequency-domain comparison" in out and "largest deviations" in out
    assert "Table 1: pad preload (kN)" in out and "Table 2: pad stiffness k_t (MN/m)" in out
    assert "online results: 6 recorded, 6 matched" in out


def test_cli_analyze_prints_the_api_objects_report_and_json(exe, tmp_path, default_run):
    # railpad-sim analyze goes through rs.analyze_recording: its text, JSON and CSV are the
    # RecordingAnalysis object's, and so are --compare's (RecordingComparison)
    import railpad_sim as rs
    path, _ = default_run
    a = rs.analyze_recording(path)
    p = run_cli(exe, "analyze", path, "--top", "2", "--csv", tmp_path / "cli.csv")
    assert p.returncode == 0, p.stderr
    assert p.stdout == a.report(top=2) + "\n"
    a.write_csv(tmp_path / "api.csv")
    assert (tmp_path / "cli.csv").read_bytes() == (tmp_path / "api.csv").read_bytes()
    p = run_cli(exe, "analyze", path, "--json", "--tolerance", "1e-9")
    assert json.loads(p.stdout) == json.loads(json.dumps(a.to_json(1e-9)))
    assert len(a.points) == a.receptance.frequency_Hz.size == len(LOADS) * len(FREQS)
    assert a.static and a.max_fe_deviation is not None and not a.passes
    cmp = a.compare(rs.read_recording(path).analyze())
    p = run_cli(exe, "analyze", "--compare", path, path)
    assert p.stdout == cmp.report() + "\n"
    assert all(r["difference_dB"] == 0.0 for r in cmp.rows)
    import inspect
    for method, name in ((a.to_json, "online_tolerance"), (a.report, "online_tolerance"),
                         (a.online_differences, "tolerance")):
        assert inspect.signature(method).parameters[name].default == \
            records.DEFAULT_ONLINE_TOLERANCE


def test_cli_json_static_tables(exe, default_run):
    path, _ = default_run
    p = run_cli(exe, "analyze", path, "--json", "--pads", "3")
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    (table,) = out["static"]
    assert table["static_loads_N"] == list(LOADS)
    assert table["x_m"] == pytest.approx([0.0, 0.6, 1.2])
    # paper Tables 1 and 2 at 100 kN: 62.57, 41.75, 28.73 kN; 102.16, 36.53, 21.85 MN/m
    np.testing.assert_allclose([r[1] / 1e3 for r in table["preload_N"]], [62.57, 41.75, 28.73],
                               rtol=0.01)
    np.testing.assert_allclose([r[1] / 1e6 for r in table["stiffness_N_per_m"]],
                               [102.16, 36.53, 21.85], rtol=0.03)
    assert len(out["points"]) == 6
    assert out["max_fe_deviation"]["amplitude_rel"] < 0.01
    assert out["online_differences"] == []


def rosbags_copy(src, bag_dir, drop_topics=()):
    """Copy every message of ``src`` into a rosbag2 bag written by rosbags (MCAP storage)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    rec = read_recording(src, decode=False)
    with Writer(bag_dir, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {t: writer.add_connection(t, info.msg_type, typestore=store)
                 for t, info in rec.topics.items() if t not in drop_topics}
        for m in rec.messages:
            if m.topic in conns:
                writer.write(conns[m.topic], m.log_time_ns, m.data)
    return rec


def test_file_written_by_rosbags_without_metadata(exe, tmp_path, default_run):
    src, _ = default_run
    bag = tmp_path / "bag"
    rosbags_copy(src, bag)
    mcaps = list(bag.glob("*.mcap"))
    assert len(mcaps) == 1
    ours = recorded.analyze_recording(src)
    for target in (bag, mcaps[0]):     # the bag directory and the .mcap inside are both read
        p = run_cli(exe, "analyze", target, "--csv", tmp_path / "b.csv")
        assert p.returncode == 0, p.stderr
        assert "Traceback" not in p.stderr
        assert "no railpad_sim track configuration" in p.stdout
        assert "packaged default config" in p.stdout
        data = read_csv(str(tmp_path / "b.csv"))
        np.testing.assert_allclose(data["amplitude_m_per_N"],
                                   [q.amplitude_m_per_N for q in ours.points], rtol=1e-12)
        np.testing.assert_allclose(data["phase_deg"], [q.phase_deg for q in ours.points],
                                   atol=1e-9)
    theirs = recorded.analyze_recording(bag)
    assert theirs.max_fe_deviation()["amplitude_rel"] < 0.01   # fixture used the default config


def _summary_start(data: bytes) -> int:
    """Offset of the summary section, from the MCAP footer (opcode, length, summary_start...)."""
    import struct
    footer = data[-8 - 29:-8]
    assert footer[0] == 0x02
    return struct.unpack("<Q", footer[9:17])[0]


@pytest.mark.parametrize("where", ["mid-record", "no summary"])
def test_truncated_file_is_read_up_to_its_last_complete_record(exe, tmp_path, default_run,
                                                               where):
    src, _ = default_run
    data = Path(src).read_bytes()
    cut = tmp_path / "crashed.mcap"
    # a crash in the middle of a chunk, or after the data section before summary and footer
    end = int(len(data) * 0.7) if where == "mid-record" else _summary_start(data)
    cut.write_bytes(data[:end])
    p = run_cli(exe, "analyze", cut, "--csv", tmp_path / "c.csv")
    assert p.returncode == 0, p.stderr
    assert "Traceback" not in p.stderr
    assert "truncated" in p.stderr and "warning" in p.stderr
    rows = read_csv(str(tmp_path / "c.csv"))
    assert 1 <= rows["frequency_Hz"].size <= len(LOADS) * len(FREQS)
    run = recorded.analyze_recording(cut)
    assert run.truncated
    complete = [p for p in run.points if p.online is not None]
    assert complete and all(abs(p.online_difference()["complex_rel"]) < 1e-3 for p in complete)
    if where == "no summary":      # every message is there: same analysis as the whole file
        whole = recorded.analyze_recording(src)
        assert [p.receptance_m_per_N for p in run.points] == \
            [p.receptance_m_per_N for p in whole.points]


def test_repeated_command_counts_once(tmp_path):
    cfg = TrackConfig.from_flat({"track.bays": 40})
    path = tmp_path / "resent.mcap"
    with McapRecorder(path, metadata(cfg)) as rec:
        sweep = FakeSweep(rec, cfg, "/t")
        cmd = LoadCommand(0.0, P1, 200.0)
        sweep.command(cmd)
        sweep.advance(2000)            # 10 periods, then the same command arrives again
        sweep.point(0.0, 200.0)
    run = recorded.analyze_recording(path)
    (point,) = run.points
    assert point.load_start_step == 2000 and point.online is not None
    assert any("same command sent again" in n for n in run.notes)


def test_point_redone_after_a_track_node_restart_counts_once(tmp_path):
    # a restarted track_node counts steps from 0 again: the redo has the smaller load_start_step
    cfg = TrackConfig.from_flat({"track.bays": 40})
    path = tmp_path / "restart.mcap"
    with McapRecorder(path, metadata(cfg)) as rec:
        sweep = FakeSweep(rec, cfg, "/t")
        sweep.command(LoadCommand(0.0, 0.0, 0.0))
        sweep.advance(5000)
        sweep.command(LoadCommand(0.0, P1, 200.0))
        sweep.advance(1500)                          # cut short by the crash
        before = sweep.now()
        sweep.sim = TrackSimulation(cfg, DT)         # the new process
        sweep.now = lambda: before + 10**9 + round(sweep.sim.step * DT * 1e9)
        h = sweep.point(0.0, 200.0)
    run = recorded.analyze_recording(path)
    (point,) = run.points
    assert point.load_start_step == 0
    assert point.receptance_m_per_N == pytest.approx(h, rel=1e-9)


def test_an_interrupted_point_is_not_run_not_unsettled(tmp_path):
    """A sweep interrupted 3 periods into a point (the sweep's criteria in the recording, no
    decision reached): that point is "not run" in the table and its own warning, not counted
    as not settled; the point run to its end is unchanged."""
    cfg = TrackConfig.from_flat({"track.bays": 40})
    path = tmp_path / "interrupted.mcap"
    with McapRecorder(path, metadata(cfg)) as rec:
        sweep = FakeSweep(rec, cfg, "/t")
        sweep.command(LoadCommand(0.0, 0.0, 0.0))
        sweep.advance(5000)
        sweep.point(0.0, 200.0)
        sweep.command(LoadCommand(0.0, P1, 300.0))
        sweep.advance(math.ceil(3 / 300.0 / DT))     # then Ctrl-C
    run = recorded.analyze_recording(path)
    done, cut = sorted(run.points, key=lambda p: p.frequency_Hz)
    assert (done.cut_short, cut.cut_short) == (False, True)
    assert done.settled and not cut.settled
    assert not any("not settled" in w for w in run.warnings), run.warnings
    assert any("1 of 2 point(s) not run to their end" in w for w in run.warnings)
    table = analysis_text.format_run(run)
    (row,) = [line for line in table.splitlines() if line.split()[:3] == ["/t", "0", "300"]]
    assert "not run" in row and " NO " not in row, row
    assert "not settled" not in table
    assert cut.to_json()["cut_short"] is True


def test_zero_response_is_reported_not_a_traceback(exe, tmp_path):
    cfg = TrackConfig.from_flat({"track.bays": 40})
    path = tmp_path / "zero.mcap"
    with McapRecorder(path, metadata(cfg)) as rec:
        for suffix, msg_type in TYPES.items():
            rec.add_topic(f"/z/{suffix}", msg_type, QOS[suffix])
        cmd = LoadCommand(0.0, P1, 200.0)
        rec.write("/z/load_point/samples", batch(1, 0, cmd, np.zeros(2000)), 10**9)
    p = run_cli(exe, "analyze", str(path))
    assert "Traceback" not in p.stderr, p.stderr
    assert p.returncode in (0, 2)


@pytest.mark.parametrize("content, what", [
    (b"this is a text file, not a recording\n", "not an MCAP file"),
    (b"", "not an MCAP file"),
    (None, "no such recording file"),
])
def test_not_an_mcap_is_a_one_line_error(exe, tmp_path, content, what):
    path = tmp_path / "x.mcap"
    if content is not None:
        path.write_bytes(content)
    line = one_line_error(run_cli(exe, "analyze", path))
    assert what in line


def test_mcap_without_expected_topics_is_a_one_line_error(exe, tmp_path):
    path = tmp_path / "chatter.mcap"
    with McapRecorder(path) as rec:
        rec.add_topic("/chatter", "std_msgs/msg/String")
        rec.write("/chatter", {"data": "hello"}, 1)
    line = one_line_error(run_cli(exe, "analyze", path))
    assert "none of the railpad_sim topics" in line and "/chatter" in line


@pytest.mark.parametrize("args, what", [
    ([], "RUN.mcap"),
    (["a.mcap", "--compare", "b.mcap", "c.mcap"], "--compare"),
    (["--compare", "b.mcap"], "--compare"),
    (["a.mcap", "--tolerance", "0"], "--tolerance"),
    (["a.mcap", "--pads", "0"], "--pads"),
])
def test_bad_arguments(exe, args, what):
    assert what in one_line_error(run_cli(exe, "analyze", *args))


def test_compare_two_pad_laws(exe, tmp_path, default_run):
    a, _ = default_run
    stiff = TrackConfig.from_flat({"pad.a1_kN_per_mm": 30.0})
    b = tmp_path / "stiff.mcap"
    make_recording(b, stiff, loads=(0.0, 100e3), freqs=(230.0, 470.0, 600.0))
    csv, png = tmp_path / "d.csv", tmp_path / "d.png"
    p = run_cli(exe, "analyze", "--compare", a, b, "--plot", png, "--csv", csv, "--json")
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    rows = out["differences"]
    assert [(r["static_load_N"], r["frequency_Hz"]) for r in rows] == \
        [(p0, f) for p0 in (0.0, 100e3) for f in (230.0, 470.0)]
    default = load_track_config()
    for r in rows:
        ha = fe(default, r["static_load_N"], [r["frequency_Hz"]])[0]
        hb = fe(stiff, r["static_load_N"], [r["frequency_Hz"]])[0]
        assert r["difference_dB"] == pytest.approx(20 * np.log10(abs(hb / ha)), abs=0.1)
        assert r["difference_deg"] == pytest.approx(np.degrees(np.angle(hb / ha)), abs=0.6)
    assert any(abs(r["difference_dB"]) > 1 for r in rows)   # the pad laws do differ
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert csv.read_text().splitlines()[0] == ",".join(compare.COMPARE_COLUMNS)
    # the text form: per-point differences and both runs' static tables
    p = run_cli(exe, "analyze", "--compare", a, b)
    assert p.returncode == 0, p.stderr
    assert "differences B - A at 4 common point(s)" in p.stdout
    assert "in only one of the runs" in p.stdout
    assert p.stdout.count("Table 1: pad preload") == 2


# --------------------------------------------------------------------------- real sweep_node


def _sweep_node_available():
    return (REPO / "railpad_sim" / "ros" / "sweep_node.py").exists() and \
        shutil.which("sweep_node", path=os.path.dirname(sys.executable) + os.pathsep +
                     os.environ.get("PATH", "")) is not None


@pytest.fixture(scope="module")
def sweep_recording(tmp_path_factory):
    """A real sweep: track_node (namespace /sw, as fast as possible) driven by sweep_node."""
    if not _sweep_node_available():
        pytest.skip("sweep_node is not there yet (railpad_sim/ros/sweep_node.py / executable)")
    from conftest import executable
    from railpad_sim.io.config import default_config_path
    from ros_helpers import start_node, stop_node
    path = tmp_path_factory.mktemp("sweep") / "real.mcap"
    track = start_node(executable("track_node"), "--params-file", default_config_path(),
                       "-p", "real_time_factor:=0.0", ns="/sw")
    try:
        p = subprocess.run(
            [executable("sweep_node"), "--ros-args", "-p", "track_namespaces:=['/sw']",
             "-p", "static_loads_N:=[0.0, 100000.0]", "-p", "frequency.list_Hz:=[100.0, 230.0]",
             "-p", "amplitude_N:=1000.0", "-p", f"output.mcap_path:={path}"],
            capture_output=True, text=True, timeout=180)
    finally:
        code, out = stop_node(track)
    assert p.returncode == 0, p.stdout + p.stderr
    assert code == 0, out
    return path


def test_real_sweep_recording_matches_frequency_domain(exe, tmp_path, sweep_recording):
    csv = tmp_path / "sweep.csv"
    p = run_cli(exe, "analyze", sweep_recording, "--csv", csv, "--json")
    assert p.returncode == 0, p.stderr
    assert "Traceback" not in p.stderr
    out = json.loads(p.stdout)
    assert out["namespaces"] == ["/sw"] and not out["truncated"]
    assert out["config_source"] == "the recording's railpad_sim metadata"
    assert [(q["static_load_N"], q["frequency_Hz"]) for q in out["points"]] == \
        [(0.0, 100.0), (0.0, 230.0), (100e3, 100.0), (100e3, 230.0)]
    # recomputed from the raw samples: within 1 % of the frequency-domain solution
    cfg = load_track_config()
    data = read_csv(str(csv))
    for p0 in (0.0, 100e3):
        sel = data["static_load_N"] == p0
        ref = fe(cfg, p0, data["frequency_Hz"][sel])
        np.testing.assert_allclose(data["amplitude_m_per_N"][sel], np.abs(ref), rtol=0.01)
        np.testing.assert_allclose(data["phase_deg"][sel], np.degrees(np.angle(ref)), atol=0.6)
    assert out["max_fe_deviation"]["amplitude_rel"] < 0.01
    # the sweep's online results agree with the recomputation
    assert out["online_results"] == 4 and out["online_differences"] == []
    assert all("online" in q for q in out["points"])
    (table,) = out["static"]
    assert table["preload_N"][0][1] == pytest.approx(62.57e3, rel=0.01)


def test_real_sweep_over_two_track_nodes(exe, tmp_path):
    """``railpad-sim sweep --nodes 2``: two namespaces in one recording, analysed together."""
    if not _sweep_node_available() or run_cli(exe, "sweep", "--help").returncode != 0:
        pytest.skip("railpad-sim sweep / sweep_node is not there yet")
    p = run_cli(exe, "sweep", "--out", tmp_path, "--load", "0", "100e3", "--freq", "100", "230",
                "--amplitude", "1000", "--nodes", "2")
    assert p.returncode == 0, p.stdout + p.stderr
    run = recorded.analyze_recording(tmp_path / "sweep.mcap")
    assert set(run.namespaces) <= {"/track_1", "/track_2"} and len(run.points) == 4
    assert sorted((q.static_load_N, q.frequency_Hz) for q in run.points) == \
        [(0.0, 100.0), (0.0, 230.0), (100e3, 100.0), (100e3, 230.0)]
    assert all(q.online is not None for q in run.points) and not run.online_differences()
    assert run.max_fe_deviation()["amplitude_rel"] < 0.01
    assert len(run.static_tables) == 1     # both track_nodes model the same track
    # the sweep's own CSV (online results) and the analysis agree
    online = read_csv(str(tmp_path / "receptance.csv"))
    cols = run.columns()
    order = np.lexsort((cols[1], cols[0]))
    np.testing.assert_allclose(cols[2][order], online["amplitude_m_per_N"], rtol=1e-3)


def test_a_damaged_chunk_is_named_its_points_excluded_and_exit_non_zero(exe, tmp_path,
                                                                         default_run):
    """16 flipped bytes inside a sample batch used to be analysed with exit 0 and no warning,
    one amplitude wrong by 1e9: the chunk CRCs are now checked on read."""
    from conftest import record_fault
    src, _ = default_run
    data = bytearray(Path(src).read_bytes())
    rec = read_recording(src)
    samples = [m for m in rec.messages if m.topic.endswith("/load_point/samples")]
    victim = samples[len(samples) // 2].data
    at = bytes(data).find(victim) + len(victim) // 2
    assert at > len(victim) // 2
    for i in range(16):
        data[at + i] ^= 0xFF
    bad = tmp_path / "flipped.mcap"
    bad.write_bytes(bytes(data))
    p = run_cli(exe, "analyze", bad, "--csv", tmp_path / "c.csv")
    assert p.returncode == analyze.EXIT_DAMAGED != 0, p.stderr
    assert "Traceback" not in p.stderr and "damaged (CRC mismatch)" in p.stderr, p.stderr
    assert "excluded" in p.stderr
    run = recorded.analyze_recording(bad)
    whole = recorded.analyze_recording(src)
    assert run.damaged and 0 < len(run.points) < len(whole.points)
    good = {(q.namespace, q.static_load_N, q.frequency_Hz): q.receptance_m_per_N
            for q in whole.points}
    for q in run.points:         # what is left is exactly what the intact file gives
        assert q.receptance_m_per_N == good[(q.namespace, q.static_load_N, q.frequency_Hz)]
    record_fault("analyze of a recording with 16 flipped bytes", True,
                 f"{len(whole.points) - len(run.points)} point(s) excluded, named")
