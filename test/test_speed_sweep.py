"""A speed sweep over DDS: the installed sweep_node drives an installed track_node through one
wheel pass per (static load, speed), publishes each pass's result on /sweep/pass_results and
records it all; analyze reads the recording back. Short: a 40-bay track at dt 1e-4 s, 3 m
passes (1000 and 500 steps), one static load, two speeds."""
import subprocess

import pytest

import railpad_sim as rs
from railpad_sim.analysis.recorded import analyze_recording
from railpad_sim.analysis.text import format_run
from railpad_sim.io.recording_reader import read_recording
from railpad_sim.io.wire import results as wire_results
from railpad_sim.io.wire import wheels as ww
from ros_helpers import private_namespace
from test_sweep import CONFIG as PACKAGED
from test_sweep import Proc, ros_list, stop_all
from test_wheel_node import CONFIG as TRACK  # 40 bays, dt 1e-4 s, 3 m passes

LOAD_N, SPEEDS = 80e3, (30.0, 60.0)


def test_speed_sweep_results_are_the_in_process_passes(tmp_path, exe):
    track_yaml = tmp_path / "track.yaml"
    track_yaml.write_text(TRACK)
    ns = private_namespace("speed")
    mcap, csv, plot = tmp_path / "speed.mcap", tmp_path / "speed.csv", tmp_path / "speed.png"
    tn = Proc([exe("track_node"), "--ros-args", "--params-file", str(track_yaml),
               "-p", "real_time_factor:=0.0", "-r", f"__ns:={ns}"])
    sw = Proc([exe("sweep_node"), "--ros-args", "--params-file", PACKAGED,
               "-p", f"static_loads_N:={ros_list([LOAD_N])}",
               "-p", f"speeds_m_s:={ros_list(list(SPEEDS))}",
               "-p", f"track_namespaces:={ros_list([ns])}", "-p", "point_timeout_s:=40.0",
               "-p", f"output.mcap_path:={mcap}", "-p", f"output.csv_path:={csv}",
               "-p", f"output.plot_path:={plot}"])
    try:
        code = sw.wait(120)
    finally:
        stop_all(sw, tn)
    assert code == 0, sw.text[-4000:] + "\n---\n" + tn.text[-2000:]
    assert "sweep of 2 points (1 static wheel loads x 2 speeds" in sw.text
    assert csv.is_file() and plot.is_file()

    rec = read_recording(mcap)
    got = [wire_results.PASS.from_msg(m.message)
           for m in rec.messages_on("/" + wire_results.PASS_TOPIC)]
    assert [r["speed_m_s"] for r in got] == list(SPEEDS) and "/sweep/results" not in rec.topics
    # the sweep's own wheel commands, recorded once each (through its subscription)
    assert rec.topics[f"{ns}/{ww.COMMAND_TOPIC}"].message_count == len(SPEEDS)
    assert rec.metadata["sweep"]["kind"] == "speed"
    assert rec.metadata["result_fields"] == list(wire_results.PASS_FIELDS)

    # The node's pass and the API's run one engine (vehicle_pass.WheelPass) with the same track,
    # dt, wheel and start (6 m: wheel.margin_bays x d both), step by step; the samples cross
    # DDS as float64 unchanged and the sweep computes peak and RMS from them as analyze does.
    # So the steps and the peak (a max of the same floats) are exact; RMS and DAF to 1e-12
    # relative: the only freedom is the summation order of the mean of squares.
    track = rs.Track.from_config(str(track_yaml))
    for r in got:
        ref = track.wheel_pass(LOAD_N, r["speed_m_s"], distance_m=3.0, dt_s=1e-4)
        s = ref.summary()
        assert r["complete"] and r["steps"] == ref.contact_force_N.shape[0] == \
            round(3.0 / r["speed_m_s"] / 1e-4)
        assert r["peak_contact_force_N"] == s["peak_contact_force_N"]
        assert r["rms_contact_force_N"] == pytest.approx(s["rms_contact_force_N"], rel=1e-12)
        assert r["dynamic_amplification"] == pytest.approx(s["dynamic_amplification"],
                                                           rel=1e-12)
        assert r["losses_of_contact"] == s["losses_of_contact"] == 0
        assert r["start_m"] == pytest.approx(6.0) and r["distance_m"] == pytest.approx(3.0)
        assert r["sleeper_passing_Hz"] == pytest.approx(s["sleeper_passing_Hz"])
        assert r["dynamic_amplification"] > 1.0        # a Hertz wheel over discrete pads

    # analyze: per pass (from the samples) and the table over speeds, the sweep's numbers
    run = analyze_recording(mcap)
    by_speed = {p.speed_m_s: p for p in run.passes if p.complete}
    for r in got:
        p = by_speed[r["speed_m_s"]]
        assert p.peak_contact_force_N == r["peak_contact_force_N"]
        assert p.rms_contact_force_N == r["rms_contact_force_N"]
    text = format_run(run)
    assert "speed sweep: peak and RMS contact force" in text and "wheel passes" in text
    p = subprocess.run([exe("railpad-sim"), "analyze", str(mcap)], capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 0 and "speed sweep" in p.stdout, p.stderr
