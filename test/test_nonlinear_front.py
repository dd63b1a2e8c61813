"""Nonlinear pads where a user meets them: the CLI (response, receptance) and track_node."""
import csv
import subprocess

import numpy as np
import pytest

from conftest import one_line_error
from railpad_sim.model.pad_dynamics import PadDynamics
from railpad_sim.model.track import Geometry
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.track_config import TrackConfig
from railpad_sim.sweep.simulation import LoadCommand, TrackSimulation
from ros_helpers import private_namespace, running_track_node

BAYS = 40
DT = 2.5e-5


def run_cli(exe, *args, timeout=300):
    return subprocess.run([exe("railpad-sim"), *args], capture_output=True, text=True,
                          timeout=timeout)


def test_response_step_nonlinear_pads_follow_the_law(exe, tmp_path):
    # The case: 0 -> 100 kN. Linearised pads about 0 kN give tensile (negative) pad
    # forces far from the load and a transient that the static law does not allow; the
    # nonlinear pads must stay in compression (no separation at this load) and, with a short
    # relaxation time, end at the static state.
    cfg = tmp_path / "track.yaml"
    cfg.write_text("/**/track_node:\n  ros__parameters:\n    track: {bays: 40}\n"
                   "    pad: {relaxation_time_s: 0.002}\n")
    out = tmp_path / "step.csv"
    p = run_cli(exe, "--config", str(cfg), "response", "--load-history", "step", "--load",
                "100e3", "--duration", "0.1", "--pad-model", "nonlinear", "--csv", str(out),
                "--plot", str(tmp_path / "step.png"))
    assert p.returncode == 0, p.stderr
    rows = list(csv.DictReader(out.open()))
    pads = [k for k in rows[0] if k.startswith("pad_force_N@")]
    assert len(pads) == 5 and (tmp_path / "step.png").stat().st_size > 1000
    forces = np.array([[float(r[k]) for k in pads] for r in rows])
    assert forces.min() > 0
    model = TrackConfig(geometry=Geometry(bays=BAYS)).model()
    st = solve_static(model, 100e3)
    mid = pads.index("pad_force_N@+0.000m")
    # 50 relaxation times after the step: the ringing has decayed and the slow creep of the
    # relaxing pads (measured: 1.4e-3 of the displacement still to go at 40 ms) is below 1e-6
    assert forces[-1, mid] == pytest.approx(st.preload_N[model.middle_pad], rel=1e-4)
    disp = float(rows[-1]["load_point_displacement_m"])
    assert disp == pytest.approx(st.u_m[model.load_dof], rel=1e-4)
    assert "0 separation(s)" in p.stderr


@pytest.mark.parametrize("args, field", [
    (["response", "--load-history", "jump", "--load", "1"], "--load-history"),
    (["response", "--load-history", "step", "--load", "1", "--dt", "0"], "--dt"),
    (["response", "--load-history", "step", "--load", "1", "--duration", "nan"], "--duration"),
    (["response", "--load-history", "step", "--load", "1", "--duration", "1e9"], "--duration"),
    (["receptance", "--pad-model", "nonlinear"], "--pad-model"),
    (["receptance", "--amplitude", "1", "2"], "--amplitude"),
    (["receptance", "--amplitude", "0"], "--amplitude"),
    (["receptance", "--amplitude", "5e-324"], "--amplitude"),
    (["receptance", "--amplitude", "1e308"], "--amplitude"),
    (["response", "--load-history", "ramp", "--load", "1", "--ramp-time", "5e-324"],
     "--ramp-time"),
])
def test_bad_arguments_are_one_line_errors(exe, args, field):
    p = run_cli(exe, *args)
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    assert p.returncode == 2 and len(lines) == 1 and field in lines[0], p.stderr
    assert "Traceback" not in p.stderr


def test_receptance_nonlinear_csv_has_the_fundamental_and_harmonics(exe, tmp_path):
    cfg = tmp_path / "track.yaml"
    cfg.write_text("/**/track_node:\n  ros__parameters:\n    track: {bays: 40}\n")
    out = tmp_path / "nl.csv"
    p = run_cli(exe, "--config", str(cfg), "receptance", "--method", "time", "--pad-model",
                "nonlinear", "--load", "50e3", "--amplitude", "1", "30e3", "--freq", "300",
                "--csv", str(out), "--plot", str(tmp_path / "nl.png"))
    assert p.returncode == 0, p.stderr
    rows = list(csv.DictReader(out.open()))
    from railpad_sim.io.report import NONLINEAR_CSV_COLUMNS
    assert tuple(rows[0]) == NONLINEAR_CSV_COLUMNS and len(rows) == 2
    small, large = (float(r["harmonic2_ratio"]) for r in rows)
    # the 2nd harmonic grows with the amplitude (it is of order P1 / P0 for the odd law about a
    # preload: ~1e-6 at 1 N, a few % at 30 kN)
    assert small < 1e-4 < 1e-2 < large
    assert all(r["settled"] == "1.0" for r in rows)


@pytest.fixture(scope="module")
def nonlinear_node():
    from conftest import executable
    yield from running_track_node(executable("track_node"), private_namespace("nl"),
                                  "-p", "real_time_factor:=0.0", "-p", f"track.bays:={BAYS}",
                                  "-p", "pad.dynamic_model:=nonlinear",
                                  "-p", "publish.array_rate_Hz:=50.0")


def test_bad_dynamic_model_is_a_one_line_error():
    line = one_line_error("track_node", "pad.dynamic_model:=nonlinearr", 1)
    assert "pad.dynamic_model" in line and "linearised, nonlinear" in line


def test_sweep_with_nonlinear_track_nodes_records_the_pad_model(tmp_path):
    # A sweep over DDS with a nonlinear track node: at P1 = 1 N about 50 kN the nonlinear pads
    # are the linearised ones to O(P1 / P0) ~ 1e-5 (relaxation's effect at tau = 20 s: < 1e-3,
    # tested in test_nonlinear_pads), so the results are the 40-bay linearised frequency-domain
    # receptance within the time method's own error at 40+ steps per period (< 1 %, 1 deg).
    from railpad_sim.io.recording_reader import read_recording
    from railpad_sim.solve.frequency import fe_receptance
    from railpad_sim.solve.linear import linearise
    from test_sweep import RESTART, by_point, results_of, stop_all, sweep_node, track_node
    freqs = (200.0, 330.0)
    path = tmp_path / "nl.mcap"
    tn = track_node("/nlsweep", RESTART, "pad.dynamic_model:=nonlinear", f"track.bays:={BAYS}")
    sw = None
    try:
        sw = sweep_node(path, ["/nlsweep"], (50e3,), freqs, 60.0)
        code = sw.wait(300)
    finally:
        stop_all(sw, tn)
    assert code == 0, sw.text
    rec = read_recording(path)
    assert rec.metadata["track"]["pad.dynamic_model"] == "nonlinear"
    res = by_point(results_of(rec))
    model = TrackConfig(geometry=Geometry(bays=BAYS)).model()
    lin = linearise(model, solve_static(model, 50e3))
    for f, h in zip(freqs, fe_receptance(lin.system, lin.load_dof, freqs)):
        r = res[(50e3, f)]
        assert r["amplitude_m_per_N"] == pytest.approx(abs(h), rel=0.01)
        assert abs(r["phase_deg"] - np.degrees(np.angle(h))) < 1.0


@pytest.mark.parametrize("tau", [5e-324, 1e-9, 1e308, float("nan")])
def test_relaxation_time_out_of_range_is_refused(tau):
    # 1 / tau must stay finite (5e-324 made it inf, and z NaN); above 1e12 s nothing relaxes
    from railpad_sim.errors import ConfigError
    with pytest.raises(ConfigError, match="pad.relaxation_time_s"):
        PadDynamics(relaxation_time_s=tau)


def test_track_node_steps_the_nonlinear_model(nonlinear_node):
    # The node's samples after a 0 -> 100 kN command equal the same command applied at the same
    # step in-process (TrackSimulation, same dt): the node runs the nonlinear pads, not the
    # linearised ones; its pad-force snapshots stay in compression.
    _, client = nonlinear_node
    cmd = LoadCommand(100e3, 0.0, 0.0)
    client.send(cmd)
    client.wait_for(lambda: client.samples_for(cmd)[0].size >= 3000, timeout=120,
                    what="3000 samples under the step")
    steps, y, first = client.samples_for(cmd)
    assert np.all(np.diff(steps) == 1)
    start = first.load_start_step
    sim = TrackSimulation(TrackConfig(geometry=Geometry(bays=BAYS),
                                      pad_dynamics=PadDynamics(dynamic_model="nonlinear")), DT)
    sim.advance(start)
    sim.apply(cmd)
    ref = sim.advance(int(steps[-1] - start))
    np.testing.assert_allclose(y, ref[steps - start - 1], rtol=1e-9, atol=1e-15)
    client.wait_for(lambda: "pads/force" in client.arrays, what="a pad-force snapshot")
    with client.lock:
        forces = client.arrays["pads/force"]
    assert forces.min() > 0 and forces.max() < 150e3
