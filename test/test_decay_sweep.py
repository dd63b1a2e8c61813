"""The EN 15461 decay rate from a sweep's recorded transfer responses.

ROS-free: the transfer-sample layout, the one band summation (``band_decay_rates``), the
extraction at the load point's deciding check (``TransferFollower``) on exact sines, the
scheduler with transfer batches, the time-domain transfer responses of the track against the
frequency domain, and ``recorded_decay`` of a recording written as the nodes write one.
DDS: ``railpad-sim sweep --decay --nodes 2`` (installed executables, real processes, the points
shared by two track nodes) analysed by ``railpad-sim analyze`` against ``railpad-sim decay`` on
the same track and grid and against one simulation stepping every point.

Tolerances. Exact sines are fitted to rounding (1e-9: sums of a few hundred float64 samples).
Time domain against frequency domain on one track and mesh differ by the Bathe step's
dispersion and the settling remainder only: at dt = 2.5e-5 s in the 400 Hz band (90-100 steps
per period, w dt = 0.06) the load-point receptance differs by 4e-4 and the transfer ones within
4 spans (which carry the sum: |A|^2 falls 2.1 dB/m) by at most 1e-3; a ratio of sums of |H|^2
moves by at most about twice the largest of those relative errors, so 2e-3 (measured 1.4e-4
at 0 kN and 1.7e-4 at 50 kN). Recording and sweep against the same core computation: the same
samples through the same fits, 1e-9.
"""
import dataclasses
import json
import math
import os
import subprocess

import numpy as np
import pytest

from railpad_sim.io.config import load_track_config
from railpad_sim.io.wire import cdr
from railpad_sim.io.wire import transfer as wire_transfer
from railpad_sim.io.wire.samples import SampleBatch
from railpad_sim.solve import transfer as T
from railpad_sim.solve.steady import SettlingCriteria
from railpad_sim.solve.streaming import PointEstimator, TransferFollower
from railpad_sim.sweep.simulation import LoadCommand, TrackSimulation

DT = 2.5e-5
BAND = 400.0
LOADS = (0.0, 50e3)
#: time domain vs frequency domain decay rate (see the module docstring)
TD_RTOL = 2e-3


def decay_track():
    """The track of ``railpad-sim decay --bands 400 400`` (absorbing ends, mid-span load)."""
    fb = T.band_frequencies(T.third_octave_bands(BAND, BAND))
    return T.decay_config(load_track_config(), float(fb.max())), fb[0]


# ------------------------------------------------------------------------------ layout, sum
def test_transfer_batch_layout_round_trips_and_reads_generically():
    x = np.array([0.0, 0.15, 0.3])
    y = np.arange(12.0).reshape(4, 3) * 1e-9
    b = wire_transfer.TransferBatch(11, DT, 7, LoadCommand(5e3, 1.0, 300.0), x, y)
    raw = wire_transfer.to_cdr(b)
    got = wire_transfer.from_cdr(raw)
    assert (got.first_step, got.dt_s, got.load_start_step, got.command) == \
        (11, DT, 7, LoadCommand(5e3, 1.0, 300.0))
    np.testing.assert_array_equal(got.x_m, x)
    np.testing.assert_array_equal(got.displacement_m, y)
    assert got.last_step == 14 and got.steps.tolist() == [11, 12, 13, 14]
    arr = cdr.multiarray_from_cdr(raw)
    assert arr.data_offset == 6 + 3 and [d.label for d in arr.dims] == ["step", "position"]
    assert [(d.size, d.stride) for d in arr.dims] == [(4, 12), (3, 3)]
    np.testing.assert_array_equal(cdr.reshape(arr), y)          # the std_msgs reading
    # the header is the load-point batch's, field for field
    assert b.header() == SampleBatch(11, DT, 7, b.command, y[:, 0]).header()
    as_dict = {"layout": {"dim": [d._asdict() for d in arr.dims],
                          "data_offset": arr.data_offset}, "data": arr.data.tolist()}
    np.testing.assert_array_equal(wire_transfer.from_msg(as_dict).displacement_m, y)
    with pytest.raises(ValueError, match="not a transfer sample batch"):
        wire_transfer.from_cdr(cdr.multiarray_to_cdr(arr.dims[:1], arr.data, arr.data_offset))


def test_band_sum_is_the_en15461_formula_over_the_frequencies_in_each_band():
    x = T.decay_positions_m(0.6)
    assert x[0] == 0.0 and x[-1] == pytest.approx(66 * 0.6)
    fc = T.third_octave_bands(400, 500)                          # 400, 500 Hz
    f = np.array([370.0, 390.0, 420.0, 445.0, 460.0, 600.0])     # 2 in 400, 1 in 500, 1 off
    beta = 0.3 + 0.001 * f                                      # Np/m, per frequency
    H = np.exp(-(beta[:, None] + 2j) * x[None, :]) * 1e-9
    rates, counts = T.band_decay_rates(f, H, x, fc)
    assert counts.tolist() == [4, 1]        # 370..445 in [356.4, 448.7); 460 in the 500 band
    A2 = (2 * np.pi * f[:, None]) ** 4 * np.abs(H) ** 2
    np.testing.assert_allclose(rates, [T.decay_rate_dB_per_m(A2[:4].mean(axis=0), x),
                                       T.decay_rate_dB_per_m(A2[4], x)], rtol=1e-12)
    # one wave: the sum over the standard's positions is 1 / (2 beta) to its discretisation
    assert rates[1] == pytest.approx(8.686 * beta[4], rel=0.03)
    empty, n = T.band_decay_rates(f[:1], H[:1], x, [1000.0])
    assert n.tolist() == [0] and math.isnan(empty[0])


# ------------------------------------------------------------------------------ extraction
AMP = 2e-9
WAVE = 0.7 + 1.3j            # per m: amplitude exp(-0.7 x), phase -1.3 x at the positions


def sines(f0, steps, start, x):
    """Load point and transfer samples: exact sines, y0 + Re-part of the wave along x."""
    t = (steps - start) * DT
    h = AMP * np.exp(-WAVE * x) * np.exp(1j * math.radians(-40.0))    # per N, complex
    Y = 1e-4 + np.abs(h)[None, :] * np.sin(2 * np.pi * f0 * t[:, None] + np.angle(h)[None, :])
    return Y[:, 0], Y, h


def test_follower_fits_each_position_at_the_load_points_deciding_check():
    f0, start = 230.0, 17
    x = np.array([0.0, 0.3, 0.6, 1.2, 3.0])
    crit = SettlingCriteria()
    est = PointEstimator(f0, 1.0, DT, start, crit)
    fol = TransferFollower(est.schedule, start, 1.0)
    ss, step = None, start
    rng = np.random.default_rng(3)
    while ss is None:
        n = int(rng.integers(50, 900))                 # batches of any size
        steps = step + 1 + np.arange(n)
        y, Y, h = sines(f0, steps, start, x)
        fol.add(steps, Y, x)
        ss = est.add(steps, y)
        if ss is None:
            fol.trim(est.next)
        step += n
    # the buffer holds no more than the windows need (trimmed)
    assert fol.r.size <= step - start - est.schedule.check_step(ss.periods - 1) \
        + est.schedule.window + est.schedule.shift + 1
    xs, H, change = fol.at(ss.periods)
    np.testing.assert_allclose(H, h, rtol=1e-9)
    assert abs(H[0] - ss.receptance_m_per_N) <= 1e-12 * abs(H[0])     # the load point's number
    assert np.all(change < 1e-9)
    # a missing stretch inside the window: fitted from the samples there are
    e = est.schedule.check_step(ss.periods) + start
    steps = np.arange(start + 1, e + 1)
    steps = steps[(steps < e - 40) | (steps > e - 20)]
    _, Y, _ = sines(f0, steps, start, x)
    gappy = TransferFollower(est.schedule, start, 1.0)
    gappy.add(steps, Y, x)
    np.testing.assert_allclose(gappy.at(ss.periods)[1], h, rtol=1e-9)


# ------------------------------------------------------------------------------ scheduler
class TransferPort:
    def __init__(self):
        self.sent, self.results, self.transfers, self.lines = [], [], [], []
        self.delivered = 0

    def send(self, track, command):
        self.sent.append((track.name, command))

    def result(self, track, point, result):
        self.results.append((point.index, result))

    def transfer(self, track, point, rows):
        self.transfers.append((point.index, rows))

    def log(self, severity, text):
        self.lines.append((severity, text))

    def subscribed(self, track):
        return True


X = np.array([0.0, 0.15, 0.3, 0.6, 1.2])


def run_sweep(order="load first", transfer=True, freqs=(200.0, 260.0)):
    from railpad_sim.io.config import default_config_path, load_section
    from railpad_sim.sweep import scheduler as sc
    from railpad_sim.sweep.config import SweepConfig
    clock = [100.0]
    port = TransferPort()
    cfg = SweepConfig.from_flat({"static_loads_N": [0.0], "frequency.list_Hz": list(freqs),
                                 "track_namespaces": ["/a"]})
    sweep = sc.Sweep(cfg, port, lambda: clock[0])
    values = dict(load_section(default_config_path(), "track_node"))
    values.update({"command.restart_from_rest": True, "publish.decay_positions": True})
    track = sweep.tracks[0]
    track.describe(values, "live", cfg.settling)
    assert track.transfer
    sweep.ready()
    step, command, start = 0, LoadCommand(), 0
    for _ in range(3000):
        if sweep.complete:
            break
        clock[0] += 0.05
        for _, cmd in port.sent[port.delivered:]:
            command, start = cmd, step
        port.delivered = len(port.sent)
        steps = step + 1 + np.arange(400)
        if command.frequency_Hz > 0:
            y, Y, _ = sines(command.frequency_Hz, steps, start, X)
        else:
            y, Y = np.full(400, 1e-4), np.full((400, X.size), 1e-4)
        batch = SampleBatch(step + 1, DT, start, command, y)
        far = wire_transfer.TransferBatch(step + 1, DT, start, command, X, Y)
        events = [(sweep.on_batch, batch)] + ([(sweep.on_transfer_batch, far)] if transfer
                                              else [])
        for event, b in (events if order == "load first" else events[::-1]):
            event(track, b)
        step += 400
        sweep.tick()
    assert sweep.complete, port.lines
    return sweep, port


@pytest.mark.parametrize("order", ["load first", "transfer first"])
def test_scheduler_publishes_the_transfer_responses_with_each_point(order):
    sweep, port = run_sweep(order)
    assert sorted(i for i, _ in port.results) == [0, 1] and not sweep.failed
    h = AMP * np.exp(-WAVE * X) * np.exp(1j * math.radians(-40.0))
    for (i, result), (j, rows) in zip(sorted(port.results, key=lambda r: r[0]),
                                      sorted(port.transfers, key=lambda r: r[0])):
        assert i == j and [r["x_m"] for r in rows] == X.tolist()
        got = np.array([r["amplitude_m_per_N"] * np.exp(1j * math.radians(r["phase_deg"]))
                        for r in rows])
        np.testing.assert_allclose(got, h, rtol=1e-9)
        assert rows[0]["amplitude_m_per_N"] == pytest.approx(result["amplitude_m_per_N"],
                                                             rel=1e-12)
        assert all(r["settled"] == result["settled"] and
                   r["frequency_Hz"] == result["frequency_Hz"] for r in rows)


def test_point_completes_without_the_transfer_samples_that_never_come():
    sweep, port = run_sweep(transfer=False, freqs=(200.0,))
    assert [i for i, _ in port.results] == [0] and port.transfers == []
    assert any("transfer samples" in t and "did not reach" in t for _, t in port.lines)


# ------------------------------------------------------------------------------ the track
def time_domain_points(config, freqs, p0, batch=2000):
    """Each frequency from rest on the live simulation (as track_node steps it), its batches
    fed to the sweep's estimator and transfer follower: {f: (SteadyState, H[positions])}, and
    the batches themselves (for a recording)."""
    x = T.decay_positions_m(config.geometry.pad_spacing_m)
    crit = SettlingCriteria()
    out, batches = {}, []
    sim = None
    for f in freqs:
        cmd = LoadCommand(p0, 1.0, float(f))
        if sim is None:
            sim = TrackSimulation(config, DT, command=cmd, restart_from_rest=True)
            sim.record_at(x)
        else:
            sim.apply(cmd)
        est = PointEstimator(float(f), 1.0, DT, sim.load_start_step, crit)
        fol = TransferFollower(est.schedule, sim.load_start_step, 1.0)
        ss = None
        while ss is None:
            first = sim.step + 1
            y = sim.advance(batch)
            b = SampleBatch(first, DT, sim.load_start_step, cmd, y)
            tb = wire_transfer.TransferBatch(first, DT, sim.load_start_step, cmd, x,
                                             sim.transfer_m)
            batches.append((b, tb))
            fol.add(tb.steps, tb.displacement_m, x)
            ss = est.add(b.steps, y)
            if ss is None:
                fol.trim(est.next)
        out[float(f)] = (ss, fol.at(ss.periods)[1])
    return out, batches, x


@pytest.fixture(scope="module")
def stepped():
    config, freqs = decay_track()
    return config, freqs, {p0: time_domain_points(config, freqs, p0) for p0 in LOADS}


def test_recorded_transfer_at_the_load_point_is_the_load_point_series():
    config, freqs = decay_track()
    sim = TrackSimulation(config, DT, command=LoadCommand(0.0, 1.0, 400.0))
    sim.record_at(T.decay_positions_m(0.6))
    y = sim.advance(300)
    np.testing.assert_allclose(sim.transfer_m[:, 0], y, rtol=1e-13, atol=0)
    with pytest.raises(ValueError, match="publish.decay_positions .*from -.* m from the load"):
        short = dataclasses.replace(config, geometry=dataclasses.replace(
            config.geometry, bays=40))
        TrackSimulation(short, DT).record_at(T.decay_positions_m(0.6), "publish.decay_positions")


def test_time_domain_decay_rate_is_the_frequency_domains(stepped):
    config, freqs, runs = stepped
    ref = T.decay_rates(config, LOADS, BAND, BAND)
    fc = T.third_octave_bands(BAND, BAND)
    for i, p0 in enumerate(LOADS):
        points, _, x = runs[p0]
        H = np.array([points[float(f)][1] for f in freqs])
        td = T.band_decay_rates(freqs, H, x, fc)[0]
        assert td == pytest.approx(ref.decay_rate_dB_per_m[i], rel=TD_RTOL), p0
        assert all(ss.settled for ss, _ in points.values())


def write_decay_recording(path, config, runs) -> None:
    """A recording of the time-domain runs as the nodes make one: load-point and transfer
    samples of every load, and the online transfer results."""
    from railpad_sim.io.recording import McapRecorder
    from railpad_sim.io.wire import results as wire_results
    from railpad_sim.io.wire import samples as wire_samples
    meta = {"track": config.to_flat(), "track_node": {"integration.dt_s": DT},
            "sweep": SettlingCriteria().to_flat()}
    t = 0
    with McapRecorder(path, meta) as rec:
        for topic in ("/load_point/samples", "/transfer/samples", "/sweep/transfer_results"):
            rec.add_topic(topic, "std_msgs/msg/Float64MultiArray")
        for p0 in LOADS:
            points, batches, x = runs[p0]
            for b, tb in batches:
                t += 1
                rec.write_raw("/load_point/samples", wire_samples.to_cdr(b), t)
                rec.write_raw("/transfer/samples", wire_transfer.to_cdr(tb), t)
            for f, (ss, H) in points.items():
                point = _harmonic(p0, f)
                for row in point.transfer_rows(ss, x, H, np.zeros(x.size)):
                    t += 1
                    rec.write_raw("/sweep/transfer_results",
                                  wire_results.TRANSFER.to_cdr(row), t)


def test_recorded_decay_of_a_recording_made_as_the_nodes_make_one(stepped, tmp_path):
    from railpad_sim.analysis.decay import recorded_decay
    config, freqs, runs = stepped
    path = tmp_path / "decay.mcap"
    write_decay_recording(path, config, runs)
    got = recorded_decay(path)
    fc = T.third_octave_bands(BAND, BAND)
    assert got.band_Hz.tolist() == [BAND] and got.static_load_N.tolist() == list(LOADS)
    assert got.frequencies_per_band.tolist() == [[8], [8]] and got.points == 16
    assert got.unsettled == 0 and got.online_difference < 1e-12
    for i, p0 in enumerate(LOADS):
        points, _, x = runs[p0]
        core = T.band_decay_rates(freqs, np.array([points[float(f)][1] for f in freqs]), x,
                                  fc)[0]
        assert got.decay_rate_dB_per_m[i] == pytest.approx(core, rel=1e-9)
    js = got.to_json()
    assert js["band_Hz"] == [BAND] and len(js["decay_rate_dB_per_m"]) == 2
    assert list(got.columns()) == ["band_Hz", "decay_rate_dB_per_m@0N",
                                   "decay_rate_dB_per_m@50000N"]


def _harmonic(p0, f):
    from railpad_sim.sweep.points import HarmonicPoint
    return HarmonicPoint(0, p0, f, 1.0)


# ------------------------------------------------------------------------------ DDS
def test_cli_sweep_decay_on_two_nodes_analysed_is_railpad_sim_decay(tmp_path):
    """``railpad-sim sweep --decay 400 400 --nodes 2`` (two track_node processes and a
    sweep_node over DDS, the track and 8 frequencies of ``railpad-sim decay``, each point
    scheduled on either node), then ``railpad-sim analyze``: both nodes ran points, the decay
    rates are those of ``railpad-sim decay`` on the same track and grid within TD_RTOL, and
    the core's time-domain numbers of one simulation stepping every point (what one node
    computes) to 1e-9: every point starts from rest (``command.restart_from_rest``), so which
    node ran it does not change its samples. The decay plot and CSV files of both commands are
    written."""
    import matplotlib.image

    from conftest import executable
    env = dict(os.environ)
    env.pop("ROS_DOMAIN_ID", None)                  # the launcher picks a private one
    out = tmp_path / "out"
    loads = [repr(p) for p in LOADS]
    p = subprocess.run([executable("railpad-sim"), "sweep", "--out", str(out), "--decay",
                        "400", "400", "--load", *loads, "--timeout", "20", "--nodes", "2"],
                       capture_output=True, text=True, timeout=300, env=env, cwd=tmp_path)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "--decay: the track of railpad-sim decay" in p.stderr and "[16/16]" in p.stderr
    assert "get_parameters did not answer" not in p.stderr, p.stderr
    a = subprocess.run([executable("railpad-sim"), "analyze", str(out / "sweep.mcap"),
                        "--json", "--decay-csv", str(out / "decay.csv"), "--decay-plot",
                        str(out / "decay.png")],
                       capture_output=True, text=True, timeout=300)
    assert a.returncode == 0, a.stderr
    run = json.loads(a.stdout)
    assert run["namespaces"] == ["/track_1", "/track_2"]
    ran = {ns: sum(q["namespace"] == ns for q in run["points"]) for ns in run["namespaces"]}
    assert sum(ran.values()) == 16 and min(ran.values()) > 0, (ran, p.stderr[-3000:])
    decay = run["decay"]
    assert decay["band_Hz"] == [BAND] and decay["frequencies_per_band"] == [[8], [8]]
    assert decay["unsettled"] == 0, p.stderr
    assert decay["online_difference"] is not None and decay["online_difference"] < 1e-12, \
        (decay, p.stderr[-3000:])
    d = subprocess.run([executable("railpad-sim"), "decay", "--bands", "400", "400",
                        "--load", *loads, "--csv", str(out / "fd.csv"), "--plot",
                        str(out / "fd.png")],
                       capture_output=True, text=True, timeout=120)
    assert d.returncode == 0, d.stderr
    for png in ("decay.png", "fd.png"):
        assert matplotlib.image.imread(out / png).ndim == 3
    fd = (out / "fd.csv").read_text().splitlines()
    td = (out / "decay.csv").read_text().splitlines()
    assert td[0] == fd[0]                                       # the same columns
    fd_rates = [float(v) for v in fd[1].split(",")[1:]]
    td_rates = [float(v) for v in td[1].split(",")[1:]]
    assert td_rates == [row[0] for row in decay["decay_rate_dB_per_m"]]
    assert td_rates == pytest.approx(fd_rates, rel=TD_RTOL)
    # the core's own time-domain run on that track (no DDS, one simulation): the same numbers
    config, freqs = decay_track()
    fc = T.third_octave_bands(BAND, BAND)
    for p0, rate in zip(LOADS, td_rates):
        points, _, x = time_domain_points(config, freqs, p0)
        core = T.band_decay_rates(freqs, np.array([points[float(f)][1] for f in freqs]), x,
                                  fc)[0][0]
        assert rate == pytest.approx(core, rel=1e-9), p0


def test_track_node_switches_the_transfer_samples_on_and_refuses_a_track_too_short():
    """``publish.decay_positions`` at start-up (a 40-bay track: one line naming the parameter
    and the rail's extent, exit 1) and live: set true, ``transfer/samples`` come with the
    positions of ``railpad_sim.solve.transfer`` and, at the load point, the load-point samples of
    the same steps; a rebuild to a track too short for them is refused with the reason."""
    import threading

    from std_msgs.msg import Float64MultiArray

    from conftest import executable
    from railpad_sim.ros import qos
    from ros_helpers import Client, private_namespace, start_node, stop_node
    from test_track_node import _set_params
    p = subprocess.run([executable("track_node"), "--ros-args", "-p", "track.bays:=40",
                        "-p", "publish.decay_positions:=true"], capture_output=True, text=True,
                       timeout=60)
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    assert p.returncode == 1 and len(lines) == 1, p.stderr
    assert lines[0].startswith("track_node: error: publish.decay_positions") and \
        "from -12 to 12 m from the load" in lines[0], lines[0]
    ns = private_namespace("decay")
    proc = start_node(executable("track_node"), "-p", "real_time_factor:=0.0", ns=ns)
    client = Client(ns, clock_topic=ns + "/clock")
    far, lock = [], threading.Lock()

    def on_transfer(msg):
        with lock:
            far.append(wire_transfer.from_msg(msg))
    client.node.create_subscription(Float64MultiArray, ns + "/transfer/samples", on_transfer,
                                    qos.samples(1000))
    try:
        client.wait_connected(timeout=90.0)
        marker = LoadCommand(0.0, 1.0, 250.0)
        client.send(marker)
        client.wait_for(lambda: client.samples_for(marker)[0].size > 0, 60, "the marker's samples")
        assert not far                  # off by default: none beside the marker's samples
        (ok,) = _set_params(client, ns=ns, **{"publish.decay_positions": True})
        assert ok.successful, ok.reason
        client.send(LoadCommand(0.0, 1.0, 300.0))
        client.wait_for(lambda: len(far) >= 3 and far[-1].command.frequency_Hz == 300.0,
                        timeout=60.0, what="transfer batches")
        with lock:
            got = far[-1]
        np.testing.assert_array_equal(got.x_m, T.decay_positions_m(0.6))
        with client.lock:
            same = [b for b in client.batches if b.first_step == got.first_step]
        assert same and same[0].command == got.command
        np.testing.assert_allclose(got.displacement_m[:, 0], same[0].displacement_m,
                                   rtol=1e-13, atol=0)
        (bad,) = _set_params(client, ns=ns, **{"track.bays": 40})
        assert not bad.successful and "publish.decay_positions" in bad.reason, bad.reason
    finally:
        client.close()
        code, out = stop_node(proc)
    assert code == 0 and "Traceback" not in out, out


def test_sweep_decay_option_grid_and_refusals():
    """``--decay LOW HIGH``: without --freq the 8 frequencies per band of railpad-sim decay;
    with --freq every band must hold one (UsageError naming the empty band); the track node
    overrides are the track of railpad-sim decay."""
    import types

    from railpad_sim.cli.args import UsageError
    from railpad_sim.cli.sweep import decay_track_overrides, sweep_overrides

    def args(**kw):
        base = dict(load=None, freq=None, speeds=None, amplitude=None, timeout=None,
                    force=False, out=None, mcap=None, plot=None, csv=None, nodes=1,
                    decay=None)
        return types.SimpleNamespace(**{**base, **kw})
    over = sweep_overrides(args(decay=[400.0, 500.0]), {})
    np.testing.assert_array_equal(over["frequency.list_Hz"], T.band_frequencies(
        T.third_octave_bands(400, 500)).ravel())
    assert "frequency.list_Hz" in sweep_overrides(args(freq=["400", "500"], decay=[400.0, 500.0]),
                                                  {})
    with pytest.raises(UsageError, match="band.* 500 Hz"):
        sweep_overrides(args(freq=["380:440:20"], decay=[400.0, 500.0]), {})
    with pytest.raises(UsageError, match="LOW_HZ <= HIGH_HZ"):
        sweep_overrides(args(decay=[500.0, 400.0]), {})
    config, freqs = decay_track()
    o = decay_track_overrides(None, freqs)
    g = config.geometry
    assert o == {"track.ends": "absorbing", "track.bays": g.bays,
                 "track.load_offset_m": g.load_offset_m,
                 "track.elements_per_bay": g.elements_per_bay, "publish.decay_positions": True}


def test_analyze_carries_the_decay_rate_and_survives_transfer_samples_without_a_decision(
        stepped, tmp_path):
    from railpad_sim.analysis.recorded import analyze_recording
    from railpad_sim.analysis.text import format_run
    from railpad_sim.io.recording import McapRecorder
    from railpad_sim.io.wire import samples as wire_samples
    config, freqs, runs = stepped
    meta = {"track": config.to_flat(), "track_node": {"integration.dt_s": DT},
            "sweep": SettlingCriteria().to_flat()}

    def write(path, cut):
        t = 0
        with McapRecorder(path, meta) as rec:
            for topic in ("/load_point/samples", "/transfer/samples"):
                rec.add_topic(topic, "std_msgs/msg/Float64MultiArray")
            for b, tb in runs[0.0][1][:cut]:
                if cut is not None:     # the first 500 steps: 4.5 periods, nothing decided
                    b = dataclasses.replace(b, displacement_m=b.displacement_m[:500])
                    tb = dataclasses.replace(tb, displacement_m=tb.displacement_m[:500])
                t += 1
                rec.write_raw("/load_point/samples", wire_samples.to_cdr(b), t)
                rec.write_raw("/transfer/samples", wire_transfer.to_cdr(tb), t)
    whole = tmp_path / "whole.mcap"
    write(whole, None)
    run = analyze_recording(whole)
    assert run.decay is not None and run.decay.points == 8
    assert run.to_json()["decay"]["band_Hz"] == [BAND]
    assert "track decay rate (EN 15461)" in format_run(run)
    short = tmp_path / "short.mcap"
    write(short, 1)
    run = analyze_recording(short)
    assert run.decay is None and run.to_json()["decay"] is None
    assert any(w.startswith("no decay rate:") for w in run.warnings), run.warnings


# ------------------------------------------------------------------------------ plot
def _captured_figures(monkeypatch):
    """The figures :mod:`railpad_sim.io.report` saves from now on (kept after saving)."""
    from railpad_sim.io import report
    saved, save = [], report._save

    def keep(fig, path):
        saved.append(fig)
        save(fig, path)
    monkeypatch.setattr(report, "_save", keep)
    return saved


def _assert_curves_are_the_columns(fig, columns):
    """One curve per static load, x the band centres, y that load's column, both axes log."""
    (ax,) = fig.axes
    lines = ax.get_lines()
    rates = [k for k in columns if k != "band_Hz"]
    assert len(lines) == len(rates) and ax.get_xscale() == ax.get_yscale() == "log"
    for line, key in zip(lines, rates):
        p0 = float(key.split("@")[1].rstrip("N"))
        assert line.get_label() == f"P0 = {p0 / 1e3:g} kN"
        np.testing.assert_array_equal(line.get_xdata(), columns["band_Hz"])
        np.testing.assert_array_equal(line.get_ydata(), columns[key])


def test_analyze_decay_plot_draws_the_decay_csvs_numbers(stepped, tmp_path, monkeypatch):
    """``analyze --decay-plot`` (``RecordingAnalysis.plot_decay``) writes a PNG drawn by the
    figure of ``railpad-sim decay --plot`` (``report.decay_figure``): its curves, read back from
    the figure that was saved, are the numbers of the ``--decay-csv`` file, one per static load,
    on log axes; a band without frequencies is a gap (NaN), and ``railpad-sim decay``'s own
    plot is the same figure of its table."""
    import csv

    import matplotlib.image

    import railpad_sim as rs
    from railpad_sim.analysis.decay import RecordedDecay
    from railpad_sim.io import report
    config, _, runs = stepped
    rec = tmp_path / "decay.mcap"
    write_decay_recording(rec, config, runs)
    a = rs.analyze_recording(rec)
    saved = _captured_figures(monkeypatch)
    csv_path, png = tmp_path / "decay.csv", tmp_path / "decay.png"
    a.write_decay_csv(str(csv_path))
    a.plot_decay(str(png))
    img = matplotlib.image.imread(png)
    assert img.ndim == 3 and min(img.shape[:2]) > 200 and img[..., :3].std() > 0.05
    with open(csv_path, newline="") as fh:
        rows = list(csv.reader(fh))
    columns = {name: np.array([float(r[j]) for r in rows[1:]])
               for j, name in enumerate(rows[0])}
    assert list(columns) == ["band_Hz", "decay_rate_dB_per_m@0N", "decay_rate_dB_per_m@50000N"]
    (fig,) = saved
    _assert_curves_are_the_columns(fig, columns)
    assert "from decay.mcap" in fig.axes[0].get_title()
    # a load without frequencies in a band: a gap in its curve, not a point
    gap = RecordedDecay(np.array([0.0, 1e5]), np.array([315.0, 400.0, 500.0]),
                        np.array([[3.0, 2.0, 1.5], [4.0, np.nan, 2.5]]), np.ones((2, 3)),
                        np.zeros(1), 6, 0, None, [])
    lines = report.decay_figure(gap).axes[0].get_lines()
    assert np.isnan(lines[1].get_ydata()[1]) and lines[1].get_ydata()[2] == 2.5
    # railpad-sim decay --plot: the same figure of its table
    table = rs.Track().decay_rate([0.0, 50e3], 315, 500)
    table.plot(str(tmp_path / "fd.png"))
    _assert_curves_are_the_columns(saved[-1], table.columns())
    assert [float(b) for b in table.band_Hz] == [315.0, 400.0, 500.0]


def test_analyze_decay_plot_refusals(stepped, tmp_path, capsys):
    """``--decay-plot``: a plot extension, checked before any work; not with --compare; a
    recording without transfer samples says so. One line each, exit code 2 (``railpad-sim``'s
    main in this process: the installed command writes the plot in the DDS test)."""
    import railpad_sim as rs
    from railpad_sim.cli.main import main
    from railpad_sim.io.recording import McapRecorder
    from railpad_sim.io.wire import samples as wire_samples
    config, _, runs = stepped
    rec = tmp_path / "decay.mcap"
    write_decay_recording(rec, config, runs)
    plain = tmp_path / "plain.mcap"
    with McapRecorder(plain, {"track": config.to_flat(), "track_node": {"integration.dt_s": DT},
                              "sweep": SettlingCriteria().to_flat()}) as r:
        r.add_topic("/load_point/samples", "std_msgs/msg/Float64MultiArray")
        for t, (b, _) in enumerate(runs[0.0][1]):
            r.write_raw("/load_point/samples", wire_samples.to_cdr(b), t + 1)
    png = str(tmp_path / "d.png")
    cases = [(["analyze", str(rec), "--decay-plot", str(tmp_path / "d.txt")],
              "a file name ending in "),       # matplotlib's formats, .png among them
             (["analyze", "--compare", str(rec), str(rec), "--decay-plot", png],
              "--decay-plot: not allowed with --compare"),
             (["analyze", str(plain), "--decay-plot", png], "no transfer samples")]
    for args, text in cases:
        assert main(args) == 2, args
        err = capsys.readouterr().err
        assert text in err and err.startswith("railpad-sim: error: ") and \
            "--decay-plot" in err, err
        assert len(err.strip().splitlines()) == 1, err
    assert not os.path.exists(png)
    with pytest.raises(ValueError, match="has no transfer samples"):
        rs.analyze_recording(plain).plot_decay(png)
