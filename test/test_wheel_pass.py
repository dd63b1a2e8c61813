"""Live wheel passes without ROS: the session a track node steps, its messages, its recording
and the per-pass statistics ``railpad-sim analyze`` reports."""
import dataclasses
import math

import numpy as np
import pytest

from railpad_sim.analysis.passes import assemble_passes, contact_spectrum, pass_statistics
from railpad_sim.errors import ConfigError, LoadRejected
from railpad_sim.io.wire import wheels as ww
from railpad_sim.io.wire.wheels import WheelCommand
from railpad_sim.model.pad_dynamics import PadDynamics
from railpad_sim.model.track import Geometry
from railpad_sim.solve.track_config import TrackConfig
from railpad_sim.solve.vehicle_pass import run
from railpad_sim.sweep.pass_session import PassSession, WheelParams, pass_spec

CFG = TrackConfig(geometry=Geometry(bays=40), pad_dynamics=PadDynamics(dynamic_model="nonlinear"))
DT = 1e-4


def stepped(session, pieces=137, per_batch=500):
    """Step a session to its end in uneven pieces, as a node does; its batches, each through
    its CDR bytes."""
    out = []
    while session.running:
        session.advance(pieces)
        if session.pending >= per_batch or not session.running:
            out.append(ww.samples_from_cdr(ww.samples_to_cdr(session.take_batch())))
    assert session.take_batch() is None           # the final batch only once
    return out


def test_session_in_pieces_equals_the_in_process_pass():
    # The session and run() drive the same WheelPass engine, one stepper.advance per step
    # here and there: the same operations in the same order, so the same bits (the CDR
    # round trip is lossless float64). Tolerance 0.
    params = WheelParams(distance_m=3.0, count=2, axle_spacing_m=1.5)
    cmd = WheelCommand(80e3, 30.0, 0.0)
    s = PassSession(CFG, DT, params, cmd, 7)
    batches = stepped(s)
    assert s.state == "finished" and s.step == s.n_steps
    assert [b.final for b in batches] == [False] * (len(batches) - 1) + [True]
    assert all(b.pass_id == 7 and b.n_wheels == 2 for b in batches)
    (p,) = assemble_passes([("", b) for b in batches])
    assert p.complete and p.missing_steps == 0
    assert np.array_equal(p.steps, np.arange(1, s.n_steps + 1))
    res = run(CFG, s.spec)
    for name, col in (("x_m", res.wheel_x_m), ("contact_force_N", res.contact_force_N),
                      ("wheel_displacement_m", res.wheel_displacement_m),
                      ("rail_displacement_m", res.rail_displacement_m)):
        assert np.array_equal(getattr(p, name), col), name
    st = pass_statistics(p)
    assert st.peak_contact_force_N == pytest.approx(res.contact_force_N.max(), rel=0)
    assert s.summary()["peak_contact_force_N"] == st.peak_contact_force_N
    assert s.summary()["rms_contact_force_N"] == pytest.approx(st.rms_contact_force_N, 1e-12)
    assert st.distance_m == pytest.approx(3.0, abs=30.0 * DT)


def test_samples_message_follows_the_multiarray_rules_and_equals_rclpy_serialisation():
    rclpy_ser = pytest.importorskip("rclpy.serialization")
    k, n = 2, 5
    rng = np.random.default_rng(1)
    chans = {c: rng.normal(size=(n, k)) for c in ww.CHANNELS}
    b = ww.WheelSamples(pass_id=3, first_step=11, dt_s=2.5e-5, static_load_N=8e4,
                        speed_m_s=27.5, start_m=8.5, pad_spacing_m=0.6, final=True, **chans)
    msg = ww.samples_to_msg(b)
    # the same message both ways (byte equality fails only on rclpy's unset padding)
    from std_msgs.msg import Float64MultiArray
    assert rclpy_ser.deserialize_message(ww.samples_to_cdr(b), Float64MultiArray) == msg
    again = ww.samples_from_cdr(rclpy_ser.serialize_message(msg))
    assert np.array_equal(again.x_m, chans["x_m"]) and again.meta() == b.meta()
    # a generic reader: data[data_offset:] reshaped by the dims' sizes, strides consistent
    dims = msg.layout.dim
    assert [d.label for d in dims] == ["channel", "step", "wheel"]
    assert [d.stride for d in dims] == [4 * n * k, n * k, k]
    body = np.asarray(msg.data)[msg.layout.data_offset:].reshape([d.size for d in dims])
    assert np.array_equal(body[1], chans["contact_force_N"])
    back = ww.samples_from_msg(msg)
    assert back.first_step == 11 and back.final and back.pass_id == 3
    assert np.array_equal(back.rail_displacement_m, chans["rail_displacement_m"])
    cmd = WheelCommand(8e4, 30.0, 7.5)
    assert rclpy_ser.serialize_message(ww.command_to_msg(cmd)) == ww.command_to_cdr(cmd)
    assert ww.command_from_msg(ww.command_to_msg(cmd)) == cmd
    assert ww.command_from_cdr(ww.command_to_cdr(cmd)) == cmd
    with pytest.raises(ValueError, match="not a wheel sample batch"):
        from railpad_sim.io.wire import arrays
        ww.samples_from_cdr(arrays.to_cdr("x", [1.0, 2.0]))


@pytest.mark.parametrize("cmd, field", [
    (WheelCommand(80e3, -5.0), "speed_m_s"), (WheelCommand(80e3, 0.0), "speed_m_s"),
    (WheelCommand(80e3, math.nan), "speed_m_s"), (WheelCommand(80e3, 5e-324), "speed_m_s"),
    (WheelCommand(80e3, 1e308), "speed_m_s"), (WheelCommand(0.0, 30.0), "static_load_N"),
    (WheelCommand(-1e3, 30.0), "static_load_N"), (WheelCommand(math.nan, 30.0), "static_load_N"),
    (WheelCommand(5e-324, 30.0), "static_load_N"), (WheelCommand(1e308, 30.0), "static_load_N"),
    (WheelCommand(2e6, 30.0), "static_load_N"), (WheelCommand(80e3, 30.0, 1e308), "start_m"),
    (WheelCommand(80e3, 30.0, 1.0), "start_m"), (WheelCommand(80e3, 30.0, 23.0), "start_m"),
    (WheelCommand(80e3, 30.0, math.inf), "start_m"),
])
def test_bad_wheel_commands_are_one_line_errors_naming_the_field(cmd, field):
    with pytest.raises(LoadRejected) as exc:
        pass_spec(CFG, DT, WheelParams(), cmd)
    text = str(exc.value)
    assert text.startswith(f"{field} = ") and "\n" not in text and "not allowed" in text


@pytest.mark.parametrize("flat, field", [
    ({"wheel.roughness": "sine:0.1"}, "wheel.roughness"),
    ({"wheel.roughness": 5.0}, "wheel.roughness"),
    ({"wheel.hertz_constant_N_per_m15": 5e-324}, "wheel.hertz_constant_N_per_m15"),
    ({"wheel.mass_kg": 1e308}, "wheel.mass_kg"), ({"wheel.count": 0}, "wheel.count"),
    ({"wheel.model": "spring"}, "wheel.model"),
])
def test_bad_wheel_parameters_are_one_line_errors(flat, field):
    with pytest.raises(ConfigError) as exc:
        WheelParams.from_flat(flat)
    assert str(exc.value).startswith(f"{field} = ") and "\n" not in str(exc.value)


def test_a_distance_beyond_the_track_is_refused_naming_the_parameter():
    with pytest.raises(LoadRejected, match=r"^wheel\.distance_m = "):
        pass_spec(CFG, DT, WheelParams(distance_m=100.0), WheelCommand(80e3, 30.0))


def _record(path, sessions_batches, ns="/t"):
    """A recording of wheel batches written without ROS (McapRecorder, CDR from wire_wheels)."""
    from railpad_sim.io.recording import McapRecorder
    with McapRecorder(path, {"track": CFG.to_flat()}) as rec:
        topic = f"{ns}/{ww.SAMPLES_TOPIC}"
        rec.add_topic(topic, ww.SAMPLES_TYPE)
        t = 0
        for batches in sessions_batches:
            for b in batches:
                t += 1
                rec.write_raw(topic, ww.samples_to_cdr(b), t)


def test_analyze_reports_every_recorded_pass_and_the_smooth_rail_spectrum_peaks_at_v_over_d(
        tmp_path, exe):
    # A smooth rail on discrete pads: the support stiffness under the wheel varies with period
    # d / v, so the contact force's spectrum peaks at v / d. The pass lasts T = 9.6 m / v
    # (16 bays); the peak of a tone in the zero-padded Hann spectrum is found to within a
    # fraction of a 1 / T bin; the tolerance, half a bin (1 / (2 T)), is 3 % of v / d here.
    # (At 20-25 m/s on this track the second harmonic 2 v / d, 67-83 Hz, lies near the wheel
    # on track resonance and is the larger: the peak is v / d only away from that.)
    sessions = []
    for pid, v in ((1, 30.0), (2, 40.0)):
        s = PassSession(CFG, DT, WheelParams(distance_m=9.6), WheelCommand(100e3, v, 7.0), pid)
        sessions.append((s, stepped(s, per_batch=1000)))
    path = tmp_path / "passes.mcap"
    _record(path, [b for _, b in sessions])
    from railpad_sim.analysis.recorded import analyze_recording
    run_ = analyze_recording(path)
    assert [p.pass_id for p in run_.passes] == [1, 2] and not run_.warnings
    for (s, _), st in zip(sessions, run_.passes):
        T = s.n_steps * DT
        fd = st.speed_m_s / 0.6
        assert st.sleeper_passing_Hz == pytest.approx(fd)
        assert abs(st.spectrum_peak_Hz - fd) <= 0.5 / T, (st.spectrum_peak_Hz, fd)
        summary = s.summary()
        assert st.peak_contact_force_N == summary["peak_contact_force_N"]
        assert st.dynamic_amplification == pytest.approx(summary["peak_contact_force_N"] / 100e3)
        assert st.losses_of_contact == summary["losses_of_contact"] == 0
        assert st.complete and st.missing_steps == 0
    # the command line: a table and a plot of the spectra
    import json
    import subprocess
    png = tmp_path / "p.png"
    p = subprocess.run([exe("railpad-sim"), "analyze", str(path), "--plot", str(png)],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert "wheel passes" in p.stdout and png.read_bytes()[:4] == b"\x89PNG"
    # ... which is the public API's object: the same text, the same JSON
    import railpad_sim as rs
    api_run = rs.analyze_recording(path)
    assert p.stdout == api_run.report() + "\n"
    assert api_run.passes == [st.to_json() for st in run_.passes]
    assert api_run.speed_table == run_.speed_rows() and len(api_run.speed_table) == 2
    p = subprocess.run([exe("railpad-sim"), "analyze", str(path), "--json"],
                       capture_output=True, text=True, timeout=120)
    assert json.loads(p.stdout) == json.loads(json.dumps(api_run.to_json()))
    got = json.loads(p.stdout)["passes"]
    assert [g["pass_id"] for g in got] == [1, 2] and got[0]["namespace"] == "/t"


def test_a_gap_and_a_missing_final_batch_are_reported(tmp_path):
    s = PassSession(CFG, DT, WheelParams(distance_m=1.0), WheelCommand(80e3, 30.0), 1)
    batches = stepped(s, pieces=50, per_batch=50)
    assert len(batches) >= 4
    path = tmp_path / "gap.mcap"
    _record(path, [batches[:2] + batches[3:-1]])
    from railpad_sim.analysis.recorded import analyze_recording
    run_ = analyze_recording(path)
    (st,) = run_.passes
    assert st.missing_steps == batches[2].n_steps and not st.complete
    assert any("step(s) missing" in w for w in run_.warnings)
    assert any("no final batch" in w for w in run_.warnings)


def test_losses_of_contact_counted_from_the_samples_equal_the_wheels_count():
    # A 2 mm deep, 50 mm long dip at 30 m/s: the wheel leaves the rail. The samples hold every
    # step's force, exactly 0 without contact, so the contact -> no contact transitions counted
    # from them are the engine's own count.
    params = WheelParams(distance_m=1.0, roughness="dip:0.002:0.05:9.0")
    cfg = dataclasses.replace(CFG, pad_dynamics=PadDynamics(dynamic_model="linearised"))
    s = PassSession(cfg, 2e-5, params, WheelCommand(80e3, 30.0, 8.5), 1)
    (p,) = assemble_passes([("", b) for b in stepped(s, pieces=500, per_batch=10_000)])
    st = pass_statistics(p)
    assert st.losses_of_contact == s.summary()["losses_of_contact"] >= 1


def test_contact_spectrum_of_a_tone_has_its_amplitude():
    t = np.arange(4000) * 1e-4
    f, a = contact_spectrum(1e-4, 5.0 + 2.0 * np.sin(2 * np.pi * 50.0 * t))
    assert f[np.argmax(a)] == pytest.approx(50.0) and a.max() == pytest.approx(2.0, rel=1e-3)


def test_status_carries_the_pass_and_a_failed_pass_is_an_error():
    from railpad_sim.sweep import track_status as status
    from railpad_sim.sweep.pass_session import STATUS_KEYS
    from railpad_sim.sweep.simulation import TrackSimulation
    sim = TrackSimulation(CFG, DT)
    s = PassSession(CFG, DT, WheelParams(distance_m=0.3), WheelCommand(80e3, 30.0), 4)
    s.advance(20)
    tr = status.StatusTracker()
    st = tr.update(sim, paused=False, holding=False, real_time_factor=1.0,
                   wanted_real_time_factor=1.0, wheel_pass=s)
    v = st.as_dict()
    assert tuple(v)[-len(STATUS_KEYS):] == STATUS_KEYS
    assert st.level == status.OK and st.message == "running, wheel pass 4"
    assert v["wheel_pass"] == "running" and v["wheel_pass_step"] == "20"
    assert float(v["wheel_x_m"]) == pytest.approx(s.spec.wheels.start_m + 20 * DT * 30.0)
    s.advance(10_000)
    v = tr.update(sim, paused=False, holding=False, real_time_factor=1.0,
                  wanted_real_time_factor=1.0, wheel_pass=s).as_dict()
    assert v["wheel_pass"] == "finished" and v["wheel_pass_step"] == v["wheel_pass_steps"]
    assert "reached" in v["wheel_pass_end"]
    s2 = PassSession(CFG, DT, WheelParams(distance_m=0.3), WheelCommand(80e3, 30.0), 5)
    s2.fail("step 3 did not converge")
    st = tr.update(sim, paused=False, holding=False, real_time_factor=1.0,
                   wanted_real_time_factor=1.0, wheel_pass=s2)
    assert st.level == status.ERROR and "wheel pass 5 failed: step 3" in st.message
    assert s2.advance(10) == 0 and s2.take_batch().final


@pytest.mark.parametrize("wheel_model, pad_model, pads", [
    ("hertz", "nonlinear", False), ("force", "none", False), ("hertz", "linearised", False),
    ("hertz", "nonlinear", True), ("force", "nonlinear", True), ("force", "linearised", True),
    ("force", "none", True)])
def test_rows_recorded_inside_the_stepper_equal_the_state_step_by_step(wheel_model, pad_model,
                                                                       pads):
    """WheelPass.advance records its rows inside stepper calls of up to CHUNK_STEPS steps (the
    rail dofs the wheels pass over, or every dof with linearised pads, and the wheels' y and
    delta): equal to the wheel_state() read
    after single steps, which interpolates the full displacement vector. The same stepping
    (chunking does not change the kernel's operations) and the same interpolation sums, so
    to the bit; contact force from delta by the same formula. Rows every 7 steps, a chunk
    boundary inside (the chunks lowered to 50 steps), two wheels crossing element boundaries;
    the linearised pads' envelope as well. With ``pads`` (what ``run`` asks for) also every
    pad's force and rail displacement, against pad_force_N() and pad_compression_m(): the
    nonlinear pads' forces as the stepper records them (to the bit), the linearised ones from
    all rows at once (to rounding)."""
    from railpad_sim.solve import vehicle_pass
    from railpad_sim.solve.moving import SpeedProfile, WheelSet
    from railpad_sim.solve.vehicle_pass import PassSpec, WheelPass
    d = CFG.model().geometry.pad_spacing_m
    wheels = WheelSet((0.0, 1.3), (80e3, 60e3), 13 * d + 0.33, SpeedProfile.constant(40.0))
    spec = PassSpec(wheels, pad_model=pad_model, wheel_model=wheel_model, dt_s=DT,
                    end_m=13 * d + 1.5, output_every=7, margin_bays=10)
    ref = WheelPass(CFG, spec)
    rows = {name: [] for name in vehicle_pass.WHEEL_CHANNELS}
    peak = np.full(CFG.model().n_pads, -np.inf)
    for s in range(1, 161):
        ref.stepper.step()
        if pad_model == "linearised":
            peak = np.maximum(peak, ref.pad_force_N())
        if s % 7 == 0:
            for name, value in ref.wheel_state().items():
                rows[name].append(value)
            if pads:
                rows.setdefault("pad_force_N", []).append(ref.pad_force_N())
                rows.setdefault("pad_compression_m", []).append(ref.pad_compression_m())
    chunks = vehicle_pass.CHUNK_STEPS, vehicle_pass.LINEARISED_CHUNK_STEPS
    try:
        vehicle_pass.CHUNK_STEPS = vehicle_pass.LINEARISED_CHUNK_STEPS = 50
        wp = WheelPass(CFG, spec)
        got = [wp.advance(13, 7, pads), wp.advance(147, 7, pads)]
    finally:
        vehicle_pass.CHUNK_STEPS, vehicle_pass.LINEARISED_CHUNK_STEPS = chunks
    assert wp.step == 160 and np.array_equal(wp.stepper.u, ref.stepper.u)
    if pad_model == "linearised":       # the envelope over every single step (the pads'
        # forces of all steps at once against one at a time: to rounding)
        np.testing.assert_allclose(wp.pad_peak_force_N(), peak, rtol=1e-12, atol=0)
    assert np.array_equal(np.concatenate([g["step"] for g in got]), np.arange(7, 161, 7))
    for name in vehicle_pass.WHEEL_CHANNELS:
        col = np.concatenate([g[name] for g in got])
        assert col.shape == (22, 2), name
        assert np.array_equal(col, np.array(rows[name])), name
    if not pads:
        assert not set(vehicle_pass.PAD_CHANNELS) & set(got[0])
        return
    n_pads = CFG.model().n_pads
    for name in vehicle_pass.PAD_CHANNELS:
        col, want = np.concatenate([g[name] for g in got]), np.array(rows[name])
        assert col.shape == (22, n_pads), name
        if pad_model == "none" and name == "pad_force_N":
            assert np.isnan(col).all()
        elif pad_model == "linearised" and name == "pad_force_N":
            np.testing.assert_allclose(col, want, rtol=1e-12, atol=1e-9)
        else:
            assert np.array_equal(col, want), name


def test_a_stream_of_passes_keeps_one_pass_at_a_time_and_equals_assembling_them_all():
    """analyze reads wheel passes through PassStream: a pass's batches are dropped at its final
    batch. Three passes (the second a restarted node's pass 1 again, from step 1), a late batch
    after the first pass's end, a last pass without its final batch: the statistics equal those
    of the passes assembled whole (the same arrays: to the bit), in order, and the stream never
    held more than one pass's batches."""
    from railpad_sim.analysis.passes import PassStream, pass_statistics_of
    one = stepped(PassSession(CFG, DT, WheelParams(distance_m=0.6), WheelCommand(80e3, 30.0), 1),
                  pieces=50, per_batch=50)
    again = stepped(PassSession(CFG, DT, WheelParams(distance_m=0.6), WheelCommand(60e3, 20.0),
                                1), pieces=50, per_batch=50)
    cut = stepped(PassSession(CFG, DT, WheelParams(distance_m=0.6), WheelCommand(70e3, 25.0), 2),
                  pieces=50, per_batch=50)[:-1]
    assert min(len(one), len(again), len(cut)) >= 3
    stream = PassStream()
    for b in one + [one[1]] + again + cut:
        stream.add("/a", b)
    warnings: list = []
    got = stream.statistics(warnings)
    assert stream.most_open_batches == max(len(one), len(again), len(cut))
    assert stream.late == 1 and any("after their pass's final batch" in w for w in warnings)
    whole = [pass_statistics(p) for p in assemble_passes([("/a", b) for b in one])
             + assemble_passes([("/a", b) for b in again])
             + assemble_passes([("/a", b) for b in cut])]
    assert [(s.pass_id, s.static_load_N, s.complete) for s in got] == \
        [(1, 80e3, True), (1, 60e3, True), (2, 70e3, False)]
    for a, b in zip(got, whole):
        for f in ("steps", "peak_contact_force_N", "rms_contact_force_N", "spectrum_peak_Hz",
                  "losses_of_contact", "missing_steps", "distance_m"):
            assert getattr(a, f) == getattr(b, f), f
        assert np.array_equal(a.spectrum_N, b.spectrum_N)
    assert any("wheel pass 2: no final batch" in w for w in warnings)
    assert [s.pass_id for s in pass_statistics_of([("/a", b) for b in one + again], [])] == [1, 1]
