"""The installed ``railpad-sim`` command line, run as a user would."""
import json
import subprocess

import numpy as np
import pytest

from railpad_sim.io.report import CSV_COLUMNS, read_csv


def run(exe, *args, check=True):
    p = subprocess.run([exe("railpad-sim"), *args], capture_output=True, text=True, timeout=300)
    if check:
        assert p.returncode == 0, p.stderr
    return p


def test_static_json_reproduces_table1_row(exe):
    out = json.loads(run(exe, "static", "--load", "0", "100e3", "--json").stdout)
    r0, r100 = out["results"]
    assert r0["static_load_N"] == 0.0 and r100["static_load_N"] == 100e3
    assert r100["iterations"] >= 1
    pad0 = r100["pads"][0]
    assert pad0["x_m"] == pytest.approx(0.0)
    assert pad0["preload_N"] == pytest.approx(62.57e3, rel=0.01)    # Table 1
    assert r100["pads"][1]["x_m"] == pytest.approx(0.6)
    assert set(pad0) == {"x_m", "preload_N", "stiffness_N_per_m"}


def test_static_on_the_finest_mesh_at_the_load_limits(exe, tmp_path):
    """``track.elements_per_bay: 64`` (allowed): the static solve converges at 100 kN and at
    the 10 MN limit (the residual's rounding there is above 1e-6 N), and a 10 MN pull is a
    lift-off, one line, exit 2 (not a failure to converge)."""
    cfg = tmp_path / "fine.yaml"
    cfg.write_text("track_node:\n  ros__parameters:\n    track:\n      elements_per_bay: 64\n")
    out = json.loads(run(exe, "--config", str(cfg), "static", "--load", "100e3", "1e7",
                         "--json").stdout)
    assert [r["static_load_N"] for r in out["results"]] == [100e3, 1e7]
    pull = run(exe, "--config", str(cfg), "static", "--load=-1e7", check=False)
    assert pull.returncode == 2 and "lifts the rail off" in pull.stderr, pull.stderr
    assert "converge" not in pull.stderr and len(pull.stderr.strip().splitlines()) == 1


def test_receptance_csv_and_plot(exe, tmp_path):
    csv, png = tmp_path / "r.csv", tmp_path / "r.png"
    run(exe, "receptance", "--load", "0", "100e3", "--freq", "10:1000:10", "--method",
        "frequency", "--csv", str(csv), "--plot", str(png))
    assert csv.read_text().splitlines()[0] == ",".join(CSV_COLUMNS)
    data = read_csv(str(csv))
    assert data["frequency_Hz"].size == 200
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    sel0 = data["static_load_N"] == 0
    assert data["frequency_Hz"][sel0][np.argmax(data["amplitude_m_per_N"][sel0])] == \
        pytest.approx(210, abs=10)


def test_time_method_agrees_with_frequency_method(exe, tmp_path):
    a, b = tmp_path / "t.csv", tmp_path / "f.csv"
    run(exe, "receptance", "--load", "50e3", "--freq", "100", "300", "--method", "time",
        "--csv", str(a))
    run(exe, "receptance", "--load", "50e3", "--freq", "100", "300", "--csv", str(b))
    ta, fb = read_csv(str(a)), read_csv(str(b))
    np.testing.assert_allclose(ta["amplitude_m_per_N"], fb["amplitude_m_per_N"], rtol=0.005)
    np.testing.assert_allclose(ta["phase_deg"], fb["phase_deg"], atol=0.5)


@pytest.mark.parametrize("args, names", [
    (["receptance", "--freq", "0:10:1"], "--freq"),
    (["receptance", "--freq", "abc"], "--freq"),
    (["receptance", "--method", "magic"], "--method"),
    (["receptance", "--load", "nan"], "--load"),
    (["receptance", "--load", "100e3", "--method", "ftm"], "--method"),
    (["static", "--load=-1e6"], "lifts the rail off"),
    (["static", "--load=-1e9"], "--load"),          # beyond the 10 MN bound
    (["--config", "/nonexistent.yaml", "static"], "--config"),
])
def test_bad_arguments_one_line_exit_2(exe, args, names):
    p = run(exe, *args, check=False)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and names in lines[0] and "Traceback" not in p.stderr


def test_bad_config_value_names_the_field(exe, tmp_path):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text("track_node:\n  ros__parameters:\n    track:\n      bays: 7\n")
    p = run(exe, "--config", str(cfg), "static", check=False)
    assert p.returncode == 2 and "track.bays" in p.stderr and "even" in p.stderr


def test_config_after_the_subcommand(exe, tmp_path):
    """``railpad-sim sweep --config F`` (the README's synopsis) as well as ``--config F sweep``."""
    cfg = tmp_path / "bad.yaml"
    cfg.write_text("track_node:\n  ros__parameters:\n    track:\n      bays: 7\n")
    for args in (["static", "--config", str(cfg)], ["sweep", "--config", str(cfg), "--load", "0"],
                 ["receptance", "--config", str(cfg)], ["--config", str(cfg), "sweep"],
                 ["pass", "--load", "8e4", "--speed", "20", "--config", str(cfg)],
                 ["decay", "--config", str(cfg)],
                 ["response", "--load-history", "step", "--load", "1e4", "--config", str(cfg)]):
        p = run(exe, *args, check=False)
        lines = p.stderr.strip().splitlines()
        assert p.returncode == 2 and len(lines) == 1 and "track.bays" in lines[0], (args, p.stderr)
    good = run(exe, "static", "--config", str(tmp_path / "none.yaml"), check=False)
    assert good.returncode == 2 and "--config" in good.stderr
    ok = run(exe, "static", "--load", "0", "--json", "--config", default_config())
    assert json.loads(ok.stdout)["results"][0]["static_load_N"] == 0.0


def default_config():
    from railpad_sim.io.config import default_config_path
    return default_config_path()


def test_cli_and_parameters_file_name_the_outputs_alike():
    """``railpad-sim sweep --out DIR`` and the sweep_node's (and so the launch file's) default
    output paths use the same file names."""
    import os

    from railpad_sim.cli.sweep import DEFAULT_FILES
    from railpad_sim.io.config import load_section
    flat = load_section(default_config(), "sweep_node")
    for key in ("mcap", "plot", "csv"):
        assert os.path.basename(flat[f"output.{key}_path"]) == DEFAULT_FILES[key], key
