"""The public API: docs/python_api.md's examples run as written, and the result objects."""
import doctest
import os

import numpy as np
import pytest

import railpad_sim as rs

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_docs_page_examples_run(tmp_path, monkeypatch):
    # run where the page's relative paths work: config/track.yaml there, figure5.png written
    (tmp_path / "config").symlink_to(os.path.join(ROOT, "config"))
    monkeypatch.chdir(tmp_path)
    # the Recordings section's file: a sweep of two points written without ROS
    from railpad_sim.model.track import Geometry
    from railpad_sim.solve.track_config import TrackConfig
    from test_analysis import make_recording
    (tmp_path / "out").mkdir()
    make_recording("out/sweep.mcap", config=TrackConfig(geometry=Geometry(bays=40)),
                   loads=(0.0,), freqs=(100.0, 230.0))
    res = doctest.testfile(os.path.join(ROOT, "docs", "python_api.md"), module_relative=False,
                           optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE,
                           globs={})
    assert res.attempted >= 15 and res.failed == 0
    assert (tmp_path / "figure5.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_docstring_examples_run():
    import railpad_sim.api.recordings as m1
    import railpad_sim.api.results as m2
    import railpad_sim.api.track as m3
    for module in (m1, m2, m3):
        res = doctest.testmod(module)
        assert res.failed == 0


def test_static_result_is_the_solver_and_the_cli_json():
    from railpad_sim.solve.static import solve_static
    track = rs.Track(bays=40)
    st = track.static(75e3)
    ref = solve_static(track.model, 75e3)
    np.testing.assert_array_equal(st.preload_N, ref.preload_N)
    assert st.pad_x_m[st.middle_pad] == 0.0 and st.node_x_m[track.model.load_node] == 0.0
    js = st.to_json()
    assert js["pads"][1]["x_m"] == pytest.approx(0.6)
    assert len(js["pads"]) == track.model.n_pads - track.model.middle_pad


def test_transfer_receptance_is_reciprocal_and_zero_offset_is_the_point_one():
    # Maxwell-Betti: the displacement at B under a load at A equals that at A under a load at B;
    # with the load moved by +0.6 m, the transfer back to the middle pad is the same number
    track = rs.Track(bays=40)
    f = [80.0, 300.0, 900.0]
    ab = track.receptance(f, at_m=0.6).receptance_m_per_N
    ba = rs.Track(bays=40, load_offset_m=0.6).receptance(f, at_m=-0.6).receptance_m_per_N
    np.testing.assert_allclose(ab, ba, rtol=1e-9)
    np.testing.assert_allclose(track.receptance(f, at_m=0.0).receptance_m_per_N,
                               track.receptance(f).receptance_m_per_N, rtol=0)
    assert np.all(np.abs(ab) < np.abs(track.receptance(f).receptance_m_per_N))


@pytest.mark.parametrize("kwargs, field", [
    ({"method": "magic"}, "method"), ({"at_m": 0.1}, "at_m"),
    ({"at_m": 0.6, "method": "time"}, "at_m"), ({"at_m": 99.0}, "at_m")])
def test_bad_receptance_arguments_name_the_field(kwargs, field):
    from railpad_sim.errors import ConfigError
    with pytest.raises(ConfigError, match=rf"^{field} = .* is not allowed: "):
        rs.Track(bays=40).receptance([100.0], **kwargs)
    with pytest.raises(ConfigError, match=r"^frequency_Hz = .* is not allowed"):
        rs.Track(bays=40).receptance([0.0])


def test_receptance_result_selection_and_peaks():
    from railpad_sim.errors import RailpadSimError
    h = rs.Track(bays=40).receptance(np.arange(150.0, 300.0, 1.0), static_load_N=[0, 50e3])
    assert h.static_loads_N == [0.0, 50e3]
    one = h.at_load(50e3)
    assert one.frequency_Hz.size == 150 and one.peak_frequency_Hz > h.at_load(0).peak_frequency_Hz
    assert one.peak_amplitude_dB_re_1m_per_N == pytest.approx(
        20 * np.log10(one.amplitude_m_per_N.max()))
    with pytest.raises(RailpadSimError, match="one static load"):
        _ = h.peak_frequency_Hz
    with pytest.raises(RailpadSimError, match="static_load_N = 1 is not allowed"):
        h.at_load(1)


def test_to_pandas():
    pd = pytest.importorskip("pandas")
    df = rs.Track(bays=40).receptance([100.0, 200.0]).to_pandas()
    assert list(df.columns)[:4] == ["static_load_N", "frequency_Hz", "amplitude_m_per_N",
                                    "phase_deg"] and len(df) == 2
    assert isinstance(rs.Track(bays=40).static(0.0).to_pandas(), pd.DataFrame)


def test_response_small_load_change_nonlinear_is_the_linearised_limit():
    # the linearised pads are the small-amplitude limit of the nonlinear ones: 1 kN on 50 kN
    # over 0.02 s (against a relaxation time of 20 s) differ by a few tenths of a percent of the
    # motion; 1 % fails when either model's pads act with another stiffness (gamma or not)
    h = rs.LoadHistory("ramp", load_N=51e3, initial_load_N=50e3, ramp_s=0.005)
    nl = rs.Track(bays=40, dynamic_model="nonlinear").response(h, 0.02, 1e-4)
    lin = rs.Track(bays=40).response(h, 0.02, 1e-4)
    st = rs.Track(bays=40).static(50e3).load_point_displacement_m
    x, y = nl.load_point_displacement_m - st, lin.load_point_displacement_m - st
    assert np.max(np.abs(x - y)) < 0.01 * np.max(np.abs(y))
    assert nl.dynamic_model == "nonlinear" and lin.dynamic_model == "linearised"
    assert nl.time_s[-1] == pytest.approx(0.02) and nl.pad_force_N.shape == (200, 41)


def test_response_to_pandas_columns():
    pytest.importorskip("pandas")
    r = rs.Track(bays=40).response(rs.LoadHistory("step", load_N=10e3), 0.001, 1e-4)
    cols = list(r.to_pandas(pads=1).columns)
    assert cols == ["time_s", "load_N", "load_point_displacement_m", "separated_pads",
                    "pad_force_N@-0.600m", "pad_force_N@+0.000m", "pad_force_N@+0.600m"]


def test_wheel_pass_is_the_vehicle_pass_run():
    # the API builds the same PassSpec as the CLI and calls the same run: bit-identical
    from railpad_sim.model.roughness import Sinusoid
    from railpad_sim.solve.moving import SpeedProfile, WheelSet
    from railpad_sim.solve.vehicle_pass import PassSpec, run
    from railpad_sim.solve.wheels import hertz_constant
    track = rs.Track(bays=40)
    p = track.wheel_pass([60e3, 50e3], 15.0, offsets_m=(0.0, 1.5), distance_m=0.9,
                         roughness="sine:0.2:1e-5", dt_s=1e-4, output_every=3)
    start = 10 * 0.6 + 1.5
    spec = PassSpec(WheelSet((0.0, 1.5), (60e3, 50e3), start, SpeedProfile.constant(15.0)),
                    pad_model="linearised", roughness=Sinusoid(0.2, 1e-5),
                    hertz_constant_N_per_m15=hertz_constant(0.46), end_m=start + 0.9,
                    dt_s=1e-4, output_every=3)
    ref = run(track.config, spec)
    np.testing.assert_array_equal(p.contact_force_N, ref.contact_force_N)
    np.testing.assert_array_equal(p.pad_peak_force_N, ref.pad_peak_force_N)
    assert p.contact_force_N.shape == (200, 2)
    s = p.summary()
    assert s["sleeper_passing_Hz"] == pytest.approx(25.0) and s["losses_of_contact"] == 0
    f, a = p.spectrum()
    assert f.size == a.size > 0


def test_wheel_pass_rows_and_bad_arguments():
    from railpad_sim.errors import ConfigError
    track = rs.Track(bays=40)
    p = track.wheel_pass(50e3, 20.0, wheel_model="force", distance_m=0.6, dt_s=1e-5,
                         output_every=None)
    assert p.contact_force_N.shape == (3000, 1)     # 3000 steps: under 5000 rows, one each
    for kwargs, field in [({"output_every": 0}, "output_every"),
                          ({"output_every": 10**9}, "output_every"),
                          ({"wheel_radius_m": -1.0}, "wheel_radius_m"),
                          ({"roughness": "sine:0.1"}, "--roughness"),
                          ({"speed_m_s": 0.0}, "speed")]:
        args = {"static_load_N": 50e3, "speed_m_s": 20.0, "distance_m": 0.6, **kwargs}
        with pytest.raises(ConfigError, match=rf"^{field}\S* = .* is not allowed"):
            track.wheel_pass(**args)


def test_decay_rate_is_the_transfer_module_and_checks_its_bands():
    from railpad_sim.errors import ConfigError
    from railpad_sim.solve.transfer import decay_rates
    track = rs.Track()
    d = track.decay_rate(50e3, 400, 630)
    ref = decay_rates(track.config, [50e3], 400, 630)
    np.testing.assert_array_equal(d.decay_rate_dB_per_m, ref.decay_rate_dB_per_m)
    assert list(d.columns()) == ["band_Hz", "decay_rate_dB_per_m@50000N"]
    for low, high in [(0.0, 100.0), (500.0, 400.0), (float("nan"), 100.0)]:
        with pytest.raises(ConfigError, match=r"^low_Hz/high_Hz = .* is not allowed"):
            track.decay_rate(0.0, low, high)


def test_nonlinear_receptance_is_the_cli_method_and_checks_amplitudes():
    from railpad_sim.errors import ConfigError
    from railpad_sim.solve.receptance import compute_nonlinear
    track = rs.Track(bays=20)          # linearised by default: the method switches the pads
    h = track.nonlinear_receptance([250.0], 30e3, 5e3)
    cfg = rs.Track(bays=20, dynamic_model="nonlinear").config
    ref = compute_nonlinear(cfg, [30e3], [5e3], [250.0])
    np.testing.assert_array_equal(h.receptance_m_per_N, ref.receptance_m_per_N)
    assert list(h.columns())[:3] == ["static_load_N", "amplitude_N", "frequency_Hz"]
    for bad in (0.0, -1.0, float("inf"), []):
        with pytest.raises(ConfigError, match=r"^amplitude_N = .* is not allowed"):
            track.nonlinear_receptance([250.0], 30e3, bad)


def test_simulation_refuses_time_steps_outside_track_nodes_range():
    from railpad_sim.errors import ConfigError
    track = rs.Track(bays=20)
    for dt in (0.0, -1.0, float("nan"), 5e-324, 1e308):
        with pytest.raises(ConfigError, match=r"^dt_s = .* is not allowed"):
            track.simulation(dt_s=dt)
    assert track.simulation(dt_s=1e-4).dt_s == 1e-4
