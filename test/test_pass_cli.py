"""``railpad-sim pass`` run as a user would: CSV, envelope, plot, summary and one-line errors."""
import json
import subprocess

import numpy as np
import pytest


def read_csv(path):
    import csv
    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    return {c: np.array([float(r[c]) for r in rows]) for c in rows[0]}

CONFIG = """\
/**/track_node:
  ros__parameters:
    track: {bays: 40}
    pad: {dynamic_model: nonlinear}
"""


def run(exe, *args):
    return subprocess.run([exe("railpad-sim"), *args], capture_output=True, text=True,
                          timeout=300)


@pytest.fixture
def config(tmp_path):
    p = tmp_path / "track.yaml"
    p.write_text(CONFIG)
    return str(p)


def test_pass_writes_history_envelope_and_plot(exe, tmp_path, config):
    csv, png = tmp_path / "pass.csv", tmp_path / "pass.png"
    p = run(exe, "--config", config, "pass", "--load", "80e3", "--speed", "20", "--wheels", "0",
            "2.5", "--distance", "0.3", "--dt", "1e-4", "--csv", str(csv), "--plot", str(png))
    assert p.returncode == 0, p.stderr
    h = read_csv(str(csv))
    assert set(h) >= {"time_s", "contact_force_N@wheel0", "rail_displacement_m@wheel1"}
    # the wheels start at the default position (last wheel 10 bays from the end) and roll 0.3 m
    assert h["x_m@wheel1"][0] == pytest.approx(6.0 + 20 * 1e-4, abs=1e-9)
    assert h["x_m@wheel0"][-1] == pytest.approx(6.0 + 2.5 + 0.3, abs=20 * 1e-4)
    # smooth rail: the contact force stays near the static load (a few % at 20 m/s)
    assert np.all(np.abs(h["contact_force_N@wheel0"] / 80e3 - 1) < 0.2)
    env = read_csv(str(tmp_path / "pass_envelope.csv"))
    assert env["pad_x_m"].size == 41
    # the envelope is a maximum over the pass: at least the first sample's pad forces, and
    # where the wheels stood at the start, about the static pad forces there
    j = int(np.argmax(env["static_force_N"]))
    assert env["peak_force_N"][j] >= 0.95 * env["static_force_N"][j]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "x real time" in p.stderr and "sleeper passing v/d = 33.33 Hz" in p.stderr


def test_pass_prints_json_summary_without_csv(exe, config):
    p = run(exe, "--config", config, "pass", "--load", "80e3", "--speed", "0:10", "0.01:20",
            "--distance", "0.1", "--dt", "1e-4", "--wheel-model", "force")
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout)
    assert s["dynamic_amplification"] == pytest.approx(1.0)     # a prescribed force
    assert s["losses_of_contact"] == 0


@pytest.mark.parametrize("args, field", [
    (["--speed", "0:10", "1:0"], "speed[1]"),
    (["--speed", "-5"], "speed[0]"),
    (["--speed", "10", "--wheels", "0", "30"], "--wheels/--start"),
    (["--speed", "10", "--distance", "100"], "--distance"),
    (["--speed", "10", "--roughness", "sine:0.1"], "--roughness"),
    (["--speed", "10", "--wheels", "0", "0"], "wheels"),
])
def test_pass_bad_input_is_one_line_error(exe, config, args, field):
    p = run(exe, "--config", config, "pass", "--load", "80e3", *args)
    assert p.returncode == 2
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    assert lines[0].startswith(f"railpad-sim: error: {field} = ")
