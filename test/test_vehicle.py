"""A vehicle on the track (issue 27): the model, the vehicle files, the coupled pass, the CLI.

Reference values and tolerances come from the verification page
(:mod:`railpad_sim.verification.pages.vehicle`), where each is argued; the tests here assert the
same numbers, and the rest (HertzWheels as the special case, bad input, the CLI) argue theirs
in their docstrings. Every pass runs on the specification stepper (the compiled kernel takes no
vehicle yet), on small tracks.
"""
import dataclasses
import json
import subprocess

import numpy as np
import pytest

import railpad_sim as rs
from railpad_sim.cli.main import main
from railpad_sim.errors import ConfigError
from railpad_sim.io.vehicle_file import LIBRARY_DIR, library, load_vehicle, read_vehicle_file
from railpad_sim.model.pad_dynamics import PadDynamics
from railpad_sim.model.roughness import Sinusoid, WheelFlat
from railpad_sim.model.track import Geometry
from railpad_sim.model.vehicle import Vehicle, VehicleModel, VehicleParams, assemble
from railpad_sim.solve import vehicle_pass
from railpad_sim.solve.backends import compiled
from railpad_sim.solve.bathe import BatheStepper
from railpad_sim.solve.moving import SpeedProfile, WheelSet
from railpad_sim.solve.track_config import TrackConfig
from railpad_sim.solve.vehicle_pass import PassSpec, WheelPass, vehicle_wheel_set
from railpad_sim.solve.vehicle_wheels import VehicleWheels
from railpad_sim.verification.pages import vehicle as page


def manchester() -> Vehicle:
    return load_vehicle("manchester_passenger")


# -- the model ------------------------------------------------------------------------------

def test_the_library_ships_the_benchmark_and_a_freight_wagon():
    assert {"manchester_passenger", "y25_freight_wagon"} <= set(library())
    v = manchester()
    p = v.params
    assert (p.body_mass_kg, p.body_pitch_inertia_kg_m2, p.bogie_centre_spacing_m) == \
        (32000.0, 1.97e6, 19.0)
    assert (p.bogie_mass_kg, p.bogie_pitch_inertia_kg_m2, p.bogie_wheelbase_m,
            p.wheelset_mass_kg) == (2615.0, 1476.0, 2.56, 1813.0)
    assert (p.primary_stiffness_N_per_m, p.primary_damping_N_s_per_m,
            p.secondary_stiffness_N_per_m, p.secondary_damping_N_s_per_m) == \
        (1.2e6, 4e3, 4.3e5, 2e4)
    assert "Iwnicki" in v.source and "295-313" in v.source
    r = v.one_rail()      # half the vehicle on one rail; per-side suspension as given
    assert (r.body_mass_kg, r.body_pitch_inertia_kg_m2, r.bogie_mass_kg, r.wheelset_mass_kg,
            r.primary_stiffness_N_per_m) == (16000.0, 0.985e6, 1307.5, 906.5, 1.2e6)
    for name in library():
        assert load_vehicle(name).source


def test_static_wheel_loads_are_the_hand_calculation_and_sum_to_the_weight():
    """Page case static_loads: exact up to the dense solve's rounding (STATIC_WHY)."""
    hand, total = page.static_errors()
    assert hand <= page.STATIC_RTOL and total <= page.STATIC_RTOL
    P = assemble(manchester()).static_wheel_loads_N()
    # (M_body / 4 + M_bogie / 2 + M_ws) g, the one-rail masses, by hand: 5560.25 kg
    np.testing.assert_allclose(P, 5560.25 * 9.80665, rtol=1e-13)


def test_natural_frequencies_on_a_rigid_track_are_the_closed_form():
    """Page case rigid_modes (MODES_WHY); and where they lie: body modes near 1 Hz, bogie
    modes at several Hz."""
    for name, f, ref, err in page.mode_errors():
        assert err <= page.MODES_RTOL, (name, f, ref)
    f, phi = assemble(manchester()).rigid_track_modes()
    assert 0.9 < f[0] < 1.2 and 1.1 < f[1] < 1.5 and np.all((f[2:] > 5) & (f[2:] < 15))
    # mass-normalised shapes: phi^T M phi = I
    m = assemble(manchester())
    b = m.body_dofs
    np.testing.assert_allclose(phi.T @ m.mass[np.ix_(b, b)] @ phi, np.eye(b.size), atol=1e-10)


def test_a_train_stacks_its_vehicles_and_spaces_them_by_their_lengths():
    """Two vehicles: 20 dofs, wheelsets of the second 26.4 m (the mean of the lengths) behind
    the first's; each vehicle's loads its own."""
    v, w = manchester(), load_vehicle("y25_freight_wagon")
    m = assemble([v, w])
    assert m.n_dofs == 20 and m.n_wheels == 8
    lead2 = (v.params.length_m + w.params.length_m) / 2 + \
        (v.params.bogie_centre_spacing_m + v.params.bogie_wheelbase_m) / 2 - \
        (w.params.bogie_centre_spacing_m + w.params.bogie_wheelbase_m) / 2
    np.testing.assert_allclose(m.wheel_offsets_m,
                               [0, 2.56, 19.0, 21.56] + list(lead2 + np.array([0, 1.8, 14.2,
                                                                              16.0])),
                               atol=1e-12)
    P = m.static_wheel_loads_N()
    np.testing.assert_allclose(P[:4], page.hand_wheel_load_N(v), rtol=1e-13)
    np.testing.assert_allclose(P[4:], page.hand_wheel_load_N(w), rtol=1e-13)


# -- vehicle files: bad input ---------------------------------------------------------------

def _file(tmp_path, **changes):
    text = open(f"{LIBRARY_DIR}/manchester_passenger.yaml", encoding="utf-8").read()
    for key, value in changes.items():
        lines = [line for line in text.splitlines() if not line.startswith(key + ":")]
        if value is not None:
            lines.append(f"{key}: {value}")
        text = "\n".join(lines) + "\n"
    path = tmp_path / "v.yaml"
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("changes, match", [
    ({"body_mass_kg": -32000.0}, r"v.yaml: vehicle.body_mass_kg = -32000.0 is not allowed: a "
                                 r"finite number > 0"),
    ({"bogie_mass_kg": 0.0}, r"vehicle.bogie_mass_kg = 0.0 is not allowed: a finite number > 0"),
    ({"body_pitch_inertia_kg_m2": 0}, r"vehicle.body_pitch_inertia_kg_m2 = 0.0 is not allowed"),
    ({"bogie_wheelbase_m": -2.56}, r"vehicle.bogie_wheelbase_m = -2.56 is not allowed"),
    ({"bogie_centre_spacing_m": 0.0}, r"vehicle.bogie_centre_spacing_m = 0.0 is not allowed"),
    ({"bogie_wheelbase_m": 20.0}, r"vehicle.bogie_wheelbase_m = 20.0 is not allowed: less "
                                  r"than the bogie centre spacing"),
    ({"length_m": 10.0}, r"vehicle.length_m = 10.0 is not allowed: >= 21.56 m"),
    ({"body_mas_kg": 32000.0}, r"vehicle.body_mas_kg = 32000.0 is not allowed: an unknown key "
                               r".*did you mean body_mass_kg\?"),
    ({"wheelset_mass_kg": None}, r"vehicle.wheelset_mass_kg = None is not allowed: a value"),
    ({"primary_stiffness_N_per_m": "'1.2e6'"}, r"a string arrived"),
])
def test_a_bad_vehicle_file_is_a_one_line_error_naming_the_key(tmp_path, changes, match):
    with pytest.raises(ConfigError, match=match) as e:
        read_vehicle_file(_file(tmp_path, **changes))
    assert "\n" not in str(e.value)


def test_an_unknown_vehicle_names_the_library(tmp_path):
    with pytest.raises(ConfigError, match="one of the library's vehicles: manchester_passenger"):
        load_vehicle("manchester")
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n")
    with pytest.raises(ConfigError, match="valid YAML"):
        load_vehicle(str(bad))


def test_a_vehicle_that_does_not_fit_on_the_track_is_refused():
    """The Manchester vehicle's wheelsets span 21.56 m; 30 bays are 18 m."""
    with pytest.raises(ConfigError, match=r"--vehicle = 'manchester_passenger' is not allowed: "
                                          r"a vehicle \(train\) that fits on the track: its "
                                          r"wheelsets span 21.56 m") as e:
        rs.Track(bays=30).vehicle_pass("manchester_passenger", 20.0, margin_bays=3, dt_s=1e-4)
    assert "\n" not in str(e.value)


# -- the coupled pass -----------------------------------------------------------------------

@pytest.fixture
def spec_stepper(monkeypatch):
    """Every pass on the specification stepper (no kernel compiled for the reference side)."""
    monkeypatch.setattr(vehicle_pass, "make_stepper", BatheStepper)


def test_independent_wheelsets_are_hertz_wheels_to_rounding(spec_stepper):
    """Two wheels (60 and 80 kN, 600 kg, 2.5 m apart) on nonlinear pads over 2e-5 m x 0.1 m
    roughness at 20 m/s, 1000 steps: as a vehicle of independent wheelsets (no suspension, the
    loads prescribed) and as HertzWheels. S = diag(1 / (m alpha^2)) makes the condensed
    equation HertzWheels' up to the order of operations; both contact solves converge to
    1e-15 and the track's Newton then differs only within its tolerance (1e-6 N + 1e-3 of
    the force change, a few uN against ~30 kN of dynamic range): 1e-9 of each output's range
    bounds that (measured 5e-11)."""
    cfg = TrackConfig(geometry=Geometry(bays=40),
                      pad_dynamics=PadDynamics(dynamic_model="nonlinear"))
    offs, loads = (0.0, 2.5), (60e3, 80e3)
    base = PassSpec(WheelSet(offs, loads, 8.5, SpeedProfile.constant(20.0)),
                    pad_model="nonlinear", wheel_mass_kg=600.0, end_m=9.0,
                    roughness=Sinusoid(0.1, 2e-5))
    veh = VehicleModel.independent_wheels(600.0, loads, offs)
    a_pass, b_pass = WheelPass(cfg, base), WheelPass(cfg, dataclasses.replace(base, vehicle=veh))
    assert isinstance(b_pass.W, VehicleWheels)
    a, b = a_pass.advance(a_pass.n_steps), b_pass.advance(b_pass.n_steps)
    assert a["step"].size == 1000
    for key in ("contact_force_N", "wheel_displacement_m", "rail_displacement_m"):
        assert np.max(np.abs(a[key] - b[key])) <= 1e-9 * np.ptp(a[key]), key
    assert a_pass.newton_iterations_per_substep == b_pass.newton_iterations_per_substep


def test_the_compiled_stepper_takes_a_vehicle_and_equals_the_specification(monkeypatch):
    """make_stepper runs a vehicle pass on the compiled kernel; against BatheStepper (the spec)
    over the Manchester vehicle on nonlinear pads, 30 m/s, once over 2e-5 m x 0.1 m roughness
    and once with a 2 mm x 0.1 m flat on the leading wheelset that loses contact: every output
    within 1e-9 of its range (the body accelerations 1e-6). The kernel carries out the same
    algorithm (condensation, scalar start, coupled Newton with its line search, the same
    tangent) but solves with A^-1 instead of LAPACK's Cholesky, in another order, with fused
    multiply-adds: rounding, which the track's Newton then carries within its tolerance
    (measured 3e-10, the independent HertzWheels' own 9e-11 on this track; the body
    accelerations 5e-8 of their range: a'' = alpha (alpha q + b_v) + b_a carries ~eps alpha^2
    |q| ~ 1e-9 m/s^2 of rounding). Also the coupled static start: the vehicle at rest."""
    cfg = TrackConfig(geometry=Geometry(bays=50),
                      pad_dynamics=PadDynamics(dynamic_model="nonlinear"))
    veh = assemble(manchester())
    start = 1.8 + 21.56
    for rough in (Sinusoid(0.1, 2e-5), WheelFlat(2e-3, 0.1, start + 0.3)):
        spec = PassSpec(vehicle_wheel_set(veh, start, SpeedProfile.constant(30.0)),
                        pad_model="nonlinear", vehicle=veh, margin_bays=3, end_m=start + 1.0,
                        roughness=rough)
        fast = WheelPass(cfg, spec)
        assert type(fast.stepper) is compiled.CompiledBandStepper
        assert np.max(np.abs(fast.W.qdd)) < 1e-9
        np.testing.assert_allclose(fast.W.contact_force_N, veh.static_wheel_loads_N(),
                                   rtol=1e-12)
        monkeypatch.setattr(vehicle_pass, "make_stepper", BatheStepper)
        ref = WheelPass(cfg, spec)
        monkeypatch.undo()
        a = ref.advance(ref.n_steps, pads=True)
        b = fast.advance(fast.n_steps, pads=True)
        for key, rtol in (("contact_force_N", 1e-9), ("wheel_displacement_m", 1e-9),
                          ("rail_displacement_m", 1e-9), ("pad_force_N", 1e-9),
                          ("body_acceleration", 1e-6)):
            assert np.max(np.abs(a[key] - b[key])) <= rtol * np.ptp(a[key]), key
        np.testing.assert_array_equal(ref.losses_of_contact, fast.losses_of_contact)
        assert ref.newton_iterations_per_substep == fast.newton_iterations_per_substep
        np.testing.assert_allclose(fast.W.q, ref.W.q, rtol=0, atol=1e-11)
    assert fast.losses_of_contact[0] >= 1


def test_a_train_passes_from_the_first_position_the_margins_allow():
    """A wagon and a coach (8 wheelsets over 41.85 m) from the default start (the last
    wheelset on the margin: margin + 41.85 - 41.85 rounds 3e-15 m below it, which the plan
    takes as on it) on a 90-bay track: each wheelset's contact force near its own vehicle's
    static load."""
    r = rs.Track(bays=90).vehicle_pass(["y25_freight_wagon", "manchester_passenger"], 27.78,
                                       distance_m=0.3, margin_bays=3, dt_s=1e-4)
    assert r.contact_force_N.shape[1] == 8 and r.body_acceleration.shape[1] == 12
    want = np.repeat([page.hand_wheel_load_N(load_vehicle(n))
                      for n in ("y25_freight_wagon", "manchester_passenger")], 4)
    assert np.all(np.abs(r.contact_force_N[0] / want - 1) < 0.01)
    assert r.wheel_x_m[0, -1] == pytest.approx(1.8 + 27.78e-4, abs=1e-9)   # after one step


def test_the_pass_records_the_body_accelerations(spec_stepper):
    """The recorded channel is the vehicle's committed q'' of the body dofs at each output
    step (exactly: the same numbers copied), and a pass without a vehicle has no columns."""
    cfg = page.beam_config()
    veh = page.sprung_mass()
    spec = PassSpec(vehicle_wheel_set(veh, 0.6, SpeedProfile.constant(20.0)),
                    pad_model="none", vehicle=veh, margin_bays=1, dt_s=1e-4, end_m=1.2)
    wp = WheelPass(cfg, spec)
    acc = []
    for _ in range(3):
        out = wp.advance(40, every=20)
        acc.append(wp.W.qdd[veh.body_dofs].copy())
        assert out["body_acceleration"].shape == (2, 1)
    assert out["body_acceleration"][-1, 0] == acc[-1][0] != 0.0
    r = vehicle_pass.run(cfg, dataclasses.replace(spec, output_every=20))
    assert r.body_dof_names == ("mass z",) and r.body_acceleration.shape == (r.time_s.size, 1)
    plain = vehicle_pass.run(cfg, PassSpec(WheelSet((0.0,), (1e4,), 0.6,
                                                    SpeedProfile.constant(20.0)),
                                           pad_model="none", end_m=0.7, dt_s=1e-4,
                                           margin_bays=1))
    assert plain.body_acceleration.shape == (plain.time_s.size, 0)
    assert plain.body_dof_names == ()


def test_a_pass_spec_refuses_wheels_that_are_not_the_vehicle():
    veh = assemble(manchester())
    ws = vehicle_wheel_set(veh, 30.0, SpeedProfile.constant(20.0))
    with pytest.raises(ConfigError, match="--wheel-model = 'force' is not allowed: hertz"):
        PassSpec(ws, wheel_model="force", vehicle=veh)
    with pytest.raises(ConfigError, match="the vehicle's wheelset offsets and static loads"):
        PassSpec(dataclasses.replace(ws, loads_N=(1.0,) * 4), vehicle=veh)


def test_a_sprung_mass_crossing_a_simply_supported_beam():
    """Page case sprung_mass_beam: against the modal solution integrated by solve_ivp, 1 % on
    the peak mid-span deflection and the mass's peak acceleration (BEAM_WHY)."""
    c = page.crossing()
    e_mid, e_acc = c.errors
    assert e_mid <= page.BEAM_RTOL and e_acc <= page.BEAM_RTOL, (e_mid, e_acc)


def test_quasi_static_contact_and_pad_forces():
    """Page case quasi_static (QUASI_WHY): contact forces the static wheel loads and pad forces
    solve_static's, 1 %; the track's Newton iterations stay those of a single wheel (~1 a
    sub-step)."""
    contact, pads, it = page.quasi_static()
    assert contact <= page.QUASI_RTOL and pads <= page.QUASI_RTOL
    assert it <= 1200


def test_energy_balance_of_an_undamped_vehicle_on_elastic_pads():
    """Page case energy (ENERGY_WHY): E(t) - E(0) - W_in(t) within 1e-4 of the work fed in."""
    worst, scale = page.energy_balance()
    assert scale > 1.0 and worst <= page.ENERGY_RTOL * scale, (worst, scale)


# -- a live pass (track_node's engine, ROS-free) ----------------------------------------------

def test_a_live_pass_runs_the_vehicle_of_the_wheel_parameters():
    """wheel.vehicle on the node's PassSession: the vehicle's wheelsets and static loads, not
    wheel.count or the command's load; the samples carry its static wheel load and the status
    the amplification over each wheelset's own load (1 to 5 % on a smooth rail at 20 m/s)."""
    from railpad_sim.io.wire.wheels import WheelCommand
    from railpad_sim.sweep.pass_session import PassSession, WheelParams
    cfg = TrackConfig(geometry=Geometry(bays=44),
                      pad_dynamics=PadDynamics(dynamic_model="nonlinear"))
    params = WheelParams(vehicle="manchester_passenger", margin_bays=3, distance_m=0.6,
                         count=2)
    s = PassSession(cfg, 1e-4, params, WheelCommand(1e3, 20.0, 0.0), 1)
    assert s.spec.vehicle is not None and s.spec.wheels.n_wheels == 4
    np.testing.assert_allclose(s.spec.wheels.loads, 5560.25 * 9.80665, rtol=1e-13)
    while s.running:
        s.advance(100)
    batch = s.take_batch()
    assert batch.static_load_N == pytest.approx(5560.25 * 9.80665, rel=1e-13)
    assert batch.contact_force_N.shape == (s.n_steps, 4)
    assert 1.0 < s.summary()["dynamic_amplification"] < 1.05
    # analyze's statistics of the streamed pass: per wheelset as well
    from railpad_sim.analysis.passes import assemble_passes, format_passes, pass_statistics
    (p,) = assemble_passes([("", batch)])
    st = pass_statistics(p)
    np.testing.assert_array_equal(st.peak_contact_force_per_wheel_N,
                                  batch.contact_force_N.max(axis=0))
    assert max(st.peak_contact_force_per_wheel_N) == st.peak_contact_force_N
    assert st.losses_of_contact_per_wheel == (0, 0, 0, 0)
    js = st.to_json()
    assert len(js["rms_contact_force_per_wheel_N"]) == 4 and json.dumps(js)
    assert "per wheel, peak/RMS kN (losses)" in format_passes([st])[-1]
    train = WheelParams(vehicle="manchester_passenger + y25_freight_wagon")
    assert train.vehicle_model().n_wheels == 8


def test_bad_wheel_vehicle_parameters_are_one_line_errors():
    from railpad_sim.sweep.pass_session import WheelParams
    with pytest.raises(ConfigError, match=r"wheel.vehicle = 'manchester' is not allowed: a "
                                          r"vehicle file \(YAML\) or one of the library's"):
        WheelParams(vehicle="manchester")
    with pytest.raises(ConfigError, match=r"wheel.model = 'force' is not allowed: hertz with a "
                                          r"wheel.vehicle"):
        WheelParams(vehicle="manchester_passenger", model="force")


def test_a_speed_sweep_takes_a_vehicle():
    """railpad-sim sweep --speeds ... --vehicle NAME: the sweep's one static load is the
    vehicle's (the node's wheel.vehicle rolls it, tested above); refused without --speeds or
    beside --load."""
    import types

    from railpad_sim.cli.args import UsageError
    from railpad_sim.cli.sweep import sweep_overrides

    def args(**kw):
        base = dict(load=None, freq=None, speeds=None, amplitude=None, timeout=None,
                    force=False, out=None, mcap=None, plot=None, csv=None, nodes=1,
                    decay=None, vehicle=None)
        return types.SimpleNamespace(**{**base, **kw})
    over = sweep_overrides(args(speeds=["10,20"], vehicle=["manchester_passenger"]), {})
    assert over["static_loads_N"] == [pytest.approx(5560.25 * 9.80665, rel=1e-13)]
    assert over["speeds_m_s"] == [10.0, 20.0]
    with pytest.raises(UsageError, match="--vehicle: manchester_passenger is not allowed: in "
                                         "a speed sweep"):
        sweep_overrides(args(vehicle=["manchester_passenger"]), {})
    with pytest.raises(UsageError, match="without --load"):
        sweep_overrides(args(speeds=["10"], load=["1e5"], vehicle=["manchester_passenger"]), {})


def test_a_speed_sweep_of_a_vehicle_over_dds(exe, tmp_path):
    """railpad-sim sweep --speeds 20,30 --vehicle manchester_passenger: the track_node rolls
    the vehicle (wheel.vehicle), the sweep reports one row per speed at the vehicle's static
    wheel load, amplification 1 to 5 % on a smooth rail (as the in-process pass above)."""
    import csv
    config = tmp_path / "track.yaml"
    config.write_text("/**/track_node:\n  ros__parameters:\n    track: {bays: 50}\n"
                      "    pad: {dynamic_model: nonlinear}\n    integration: {dt_s: 1.0e-4}\n"
                      "    wheel: {margin_bays: 3}\n")
    out = tmp_path / "o"
    p = subprocess.run([exe("railpad-sim"), "sweep", "--config", str(config), "--speeds",
                        "20,30", "--vehicle", "manchester_passenger", "--pass-distance", "0.6",
                        "--out", str(out)], capture_output=True, text=True, cwd=tmp_path,
                       timeout=300)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    with open(out / "speed_sweep.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["speed_m_s"]) for r in rows] == [20.0, 30.0]
    for r in rows:
        assert float(r["static_load_N"]) == pytest.approx(5560.25 * 9.80665, rel=1e-12)
        assert 1.0 < float(r["dynamic_amplification"]) < 1.05


# -- the command line -----------------------------------------------------------------------

def test_railpad_sim_vehicle_prints_loads_and_modes(capsys):
    assert main(["vehicle", "manchester_passenger", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(out["static_wheel_loads_N"], 5560.25 * 9.80665, rtol=1e-13)
    f = [m["frequency_Hz"] for m in out["rigid_track_modes"]]
    np.testing.assert_allclose(f, page.closed_form_frequencies_Hz(manchester()), rtol=1e-6)
    assert main(["vehicle", "manchester_passenger"]) == 0
    text = capsys.readouterr().out
    assert "wheelsets held" in text and "54.5274 kN" in text


def test_pass_vehicle_runs_and_refuses_a_load_beside_it(tmp_path, capsys):
    config = tmp_path / "track.yaml"
    config.write_text("/**/track_node:\n  ros__parameters:\n    track: {bays: 44}\n")
    png = tmp_path / "pass.png"
    assert main(["pass", "--config", str(config), "--vehicle", "manchester_passenger",
                 "--speed", "20", "--distance", "0.3", "--margin-bays", "3", "--dt", "1e-4",
                 "--pad-model", "linearised", "--plot", str(png)]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["losses_of_contact"] == 0 and 0.98 < s["dynamic_amplification"] < 1.05
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # per wheelset and per body dof
    assert [round(w["static_load_N"], 4) for w in s["wheelsets"]] == [54527.4257] * 4
    assert max(w["dynamic_amplification"] for w in s["wheelsets"]) == \
        pytest.approx(s["dynamic_amplification"], rel=1e-12)
    assert set(s["peak_body_acceleration"]) == {"body z", "body pitch", "bogie 1 z",
                                                "bogie 1 pitch", "bogie 2 z", "bogie 2 pitch"}
    csv_path = tmp_path / "pass.csv"
    assert main(["pass", "--config", str(config), "--vehicle", "manchester_passenger",
                 "--speed", "20", "--distance", "0.3", "--margin-bays", "3", "--dt", "1e-4",
                 "--pad-model", "linearised", "--csv", str(csv_path)]) == 0
    capsys.readouterr()
    header = csv_path.read_text().splitlines()[0].split(",")
    assert "contact_force_N@wheel3" in header and "acceleration@body_z" in header
    assert "acceleration@bogie_2_pitch" in header
    assert main(["pass", "--vehicle", "manchester_passenger", "--load", "1e5",
                 "--speed", "20"]) == 2
    assert "--load = [100000.0] is not allowed: not given with --vehicle" in \
        capsys.readouterr().err


def test_the_installed_package_ships_the_library(exe, tmp_path):
    """The pip-installed railpad-sim finds the package data (run outside the source tree)."""
    p = subprocess.run([exe("railpad-sim"), "vehicle", "y25_freight_wagon", "--json"],
                       capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["vehicles"][0]["name"] == "y25_freight_wagon"


def test_vehicle_params_defaults_are_the_benchmark():
    assert VehicleParams() == manchester().params
