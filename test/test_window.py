"""The travelling window (:mod:`railpad_sim.solve.window`) against the long fixed track.

A pass on a window of N bays with absorbing ends that shifts with the vehicle is compared with
the same pass on the whole configured track (simply supported ends, the wheels >= 50 bays from
them: a long fixed track). Tolerance (the issue's): contact force within 1 % of the fixed
run's largest, every pad's peak force within 1 % of the fixed run's. Measured (printed by the
verification page ``travelling_window``): 2e-3 and 2e-5 of them at N = 30; the error is the
window's truncation (its absorbing ends are tuned to one frequency) and the start (the fixed
track's simply supported end reflects the start transient, the window's does not), both far
below 1 %. The shift itself must leave no transient: the contact force's change over a step
that ends in a shift is no larger than over its neighbours, and the energy of the window
changes at a shift by no more than over a step around it (measured: 0.76 of the largest).

Specification against kernel: both take the same Newton iterates and decisions with the
absolute tolerance (``relative_tolerance = 0``, as test_joints does: with the relative test a
decision taken differently moves outputs by ~1e-6); the shift is the same Python code for
both; so they agree to rounding, 1e-10 of each output's scale as in test_compiled_wheels.
"""
import dataclasses

import numpy as np
import pytest

from railpad_sim.errors import ConfigError
from railpad_sim.model.components import Support
from railpad_sim.model.feature_list import parse_features
from railpad_sim.model.pad_dynamics import PadDynamics
from railpad_sim.model.roughness import Dip, WheelFlat
from railpad_sim.model.track import Geometry
from railpad_sim.solve import vehicle_pass, window
from railpad_sim.solve.backends import compiled
from railpad_sim.solve.bathe import BatheStepper, NewtonStepSettings
from railpad_sim.solve.moving import SpeedProfile, WheelSet
from railpad_sim.solve.track_config import TrackConfig
from railpad_sim.verification.pages import travelling_window as page

needs_jit = pytest.mark.skipif(not compiled.AVAILABLE, reason=compiled.REASON or "no numba")
V = 100 / 3.6
TOL_PCT = page.TOL_PCT
TOL_SPEC = 1e-10


def config(bays=300, support=Support(), features=(), absolute=False):
    stepping = NewtonStepSettings(relative_tolerance=0.0) if absolute else NewtonStepSettings()
    return TrackConfig(geometry=Geometry(bays=bays), support=support,
                       pad_dynamics=PadDynamics(dynamic_model="nonlinear"), stepping=stepping,
                       features=parse_features(list(features)))


def spec(start, distance, n_bays=window.REAL_TIME_BAYS, roughness=None, every=10, **kw):
    wheels = WheelSet((0.0,), (100e3,), start, SpeedProfile.constant(V))
    extra = {} if roughness is None else {"roughness": roughness}
    return vehicle_pass.PassSpec(wheels, end_m=start + distance, output_every=every,
                                 window_bays=n_bays, **extra, **kw)


def deviations(cfg, s):
    """(fixed, window result, contact deviation %, envelope deviation %)."""
    a = vehicle_pass.run(cfg, dataclasses.replace(s, window_bays=0))
    b = vehicle_pass.run(cfg, s)
    F = a.contact_force_N
    dF = 100 * np.max(np.abs(b.contact_force_N - F)) / np.max(np.abs(F))
    x = a.pad_x_m       # the pads the wheels passed over
    seen = (x >= s.wheels.start_m - s.wheels.offsets_m[-1]) & (x <= s.end_m)
    assert np.isfinite(b.pad_peak_force_N[seen]).all() and seen.sum() > 10
    dP = 100 * np.max(np.abs(b.pad_peak_force_N[seen] - a.pad_peak_force_N[seen])
                      / a.pad_peak_force_N[seen])
    return a, b, dF, dP


@needs_jit
def test_smooth_pass_of_100_m_on_the_window_is_the_long_fixed_track():
    a, b, dF, dP = deviations(config(), spec(40.0, 100.0))
    print(f"contact {dF:.3g} %, envelope {dP:.3g} %")
    assert dF <= TOL_PCT and dP <= TOL_PCT
    # the window travelled and its pads are reported where they are in the world
    assert np.isfinite(b.pad_peak_force_N[int(40 / 0.6):int(140 / 0.6)]).all()
    assert np.isnan(b.pad_peak_force_N[:20]).all() and np.isnan(b.pad_peak_force_N[-20:]).all()
    np.testing.assert_array_equal(a.wheel_x_m, b.wheel_x_m)
    rows = np.isfinite(b.pad_force_N).sum(axis=1)
    assert (rows == window.REAL_TIME_BAYS + 1).all()


@needs_jit
@pytest.mark.parametrize("roughness", [Dip(0.3e-3, 0.4, 52.0), WheelFlat(0.3e-3, 0.05, 51.05)],
                         ids=["dip", "wheel_flat"])
def test_a_dip_and_a_wheel_flat_on_the_window_are_the_long_fixed_track(roughness):
    a, b, dF, dP = deviations(config(bays=200), spec(40.0, 25.0, roughness=roughness, every=2))
    print(f"contact {dF:.3g} %, envelope {dP:.3g} %, peak {a.contact_force_N.max():.0f} N, "
          f"losses {a.losses_of_contact}")
    assert dF <= TOL_PCT and dP <= TOL_PCT
    assert a.contact_force_N.max() > 1.2e5           # the impact is there
    np.testing.assert_array_equal(a.losses_of_contact, b.losses_of_contact)


HANGING = {"kind": "hanging_sleeper", "positions_m": [54.0], "gap_m": 0.3e-3}


@needs_jit
def test_a_hanging_sleeper_on_the_window_is_the_long_fixed_track():
    cfg = config(bays=200, support=Support(type="ballasted"), features=[HANGING])
    s = spec(40.0, 25.0)
    wp = vehicle_pass.WheelPass(cfg, s)
    wp.advance(wp.n_steps)
    assert wp.window.rebuilds >= window.REAL_TIME_BAYS      # in the window all along
    assert wp.window.rebuilds < wp.window.shifts            # uniform before it entered
    a, b, dF, dP = deviations(cfg, s)
    print(f"contact {dF:.3g} %, envelope {dP:.3g} %")
    assert dF <= TOL_PCT and dP <= TOL_PCT
    assert b.pad_separations == a.pad_separations


@needs_jit
def test_the_shift_leaves_no_transient():
    # one step at a time: the window's energy (kinetic + strain of its bands) and the contact
    # force after every step, and at a shift before and after it: the jump a shift makes must
    # be no larger than what a step changes around it (50 steps each side)
    from railpad_sim.model.banded import matvec
    wp = vehicle_pass.WheelPass(config(bays=200), spec(40.0, 4.0, every=1))
    win, shift = wp.window, wp.window.shift

    def energy():
        st = wp.stepper
        return 0.5 * st.v @ matvec(st.system.mass_band, st.v) \
            + 0.5 * st.u @ matvec(st.system.stiffness_band, st.u)

    jumps = {}

    def recording_shift(pass_, rebuild=None):
        before = energy()
        shift(pass_, rebuild)
        jumps[wp.step] = energy() - before
    win.shift = recording_shift
    E, F = [energy()], []
    while not wp.finished:
        F.append(float(wp.advance(1)["contact_force_N"][0, 0]))
        E.append(energy())        # after the step (and its shift, if it ended in one)
    dE, dF = np.abs(np.diff(E)), np.abs(np.diff(F))
    steps = [s for s in jumps if 60 < s < len(F) - 60]
    assert len(steps) >= 4
    for s in steps:
        around = np.r_[dE[s - 51:s - 1], dE[s + 1:s + 51]]
        assert abs(jumps[s]) <= around.max(), (s, jumps[s], around.max())
        j = s - 1              # F[j]: after the step that ends in the shift
        aroundF = np.r_[dF[j - 51:j - 1], dF[j + 1:j + 51]]
        assert dF[j] <= 1.5 * aroundF.max(), (s, dF[j], aroundF.max())
    print("largest jump at a shift / largest step change around it:",
          max(abs(jumps[s]) / np.r_[dE[s - 51:s - 1], dE[s + 1:s + 51]].max() for s in steps))


def _both(monkeypatch, cfg, s):
    def spec_stepper(system, dt, load, **kw):
        return BatheStepper(system, dt, load, **kw)
    monkeypatch.setattr(vehicle_pass, "make_stepper", spec_stepper)
    a = vehicle_pass.run(cfg, s)
    monkeypatch.undo()
    wp = vehicle_pass.WheelPass(cfg, s)
    assert isinstance(wp.stepper, compiled.CompiledBandStepper)
    b = vehicle_pass.run(cfg, s)
    return a, b


def _same(a, b, iterations=0):
    """Equal to TOL_SPEC; ``iterations``: Newton iterations by which the two may differ (a
    decision at the absolute threshold flipped by rounding: the extra iterate moves the
    outputs below TOL_SPEC, as the comparison shows)."""
    for name in ("contact_force_N", "wheel_displacement_m", "rail_displacement_m",
                 "pad_force_N", "pad_peak_force_N", "pad_compression_m"):
        x, y = getattr(a, name), getattr(b, name)
        assert np.array_equal(np.isnan(x), np.isnan(y)), name
        scale = np.nanmax(np.abs(x))
        assert np.nanmax(np.abs(x - y)) <= TOL_SPEC * scale, name
    n = 2 * a.n_steps
    assert abs(a.newton_iterations_per_substep - b.newton_iterations_per_substep) * n \
        <= iterations + 1e-9
    np.testing.assert_array_equal(a.losses_of_contact, b.losses_of_contact)


@needs_jit
def test_the_kernel_equals_the_specification_on_the_window(monkeypatch):
    cfg = config(bays=60, absolute=True)
    s = spec(12.0, 1.5, n_bays=20, roughness=WheelFlat(1e-3, 0.05, 12.6), every=3)
    a, b = _both(monkeypatch, cfg, s)
    _same(a, b)
    assert a.losses_of_contact[0] >= 1


@needs_jit
def test_the_kernel_equals_the_specification_on_a_window_that_rebuilds(monkeypatch):
    cfg = config(bays=60, support=Support(type="ballasted"), absolute=True,
                 features=[dict(HANGING, positions_m=[16.8])])
    s = spec(12.0, 1.5, n_bays=20, every=3)
    wp = vehicle_pass.WheelPass(cfg, s)
    wp.advance(wp.n_steps)
    assert wp.window.rebuilds >= 1
    a, b = _both(monkeypatch, cfg, s)
    # the ballasted track takes ~1 decision in 1000 sub-steps differently at the absolute
    # threshold (rounding), with or without a window (measured: 4 of 4320, the first before
    # any shift); the outputs still agree to TOL_SPEC
    _same(a, b, iterations=8)


@needs_jit
def test_a_uniform_window_keeps_its_matrices_and_a_rebuild_changes_nothing():
    cfg = config(bays=60, absolute=True)
    s = spec(12.0, 2.0, n_bays=20, every=1)
    fast = vehicle_pass.WheelPass(cfg, s)
    stepper, bands = fast.stepper, fast.stepper._linear
    a = fast.advance(fast.n_steps)
    assert fast.window.shifts >= 3 and fast.window.rebuilds == 0
    assert fast.stepper is stepper and fast.stepper._linear is bands
    slow = vehicle_pass.WheelPass(cfg, s)
    shift = slow.window.shift
    slow.window.shift = lambda wp, rebuild=None: shift(wp, rebuild=True)
    b = slow.advance(slow.n_steps)
    assert slow.window.rebuilds == slow.window.shifts == fast.window.shifts
    for name in ("contact_force_N", "rail_displacement_m"):
        assert np.max(np.abs(a[name] - b[name])) <= 1e-12 * np.max(np.abs(a[name]))


@pytest.mark.parametrize("kw, field", [
    ({"window_bays": 15}, "--window-bays"),
    ({"window_bays": 4}, "--window-bays"),
    ({"window_bays": 20, "pad_model": "linearised"}, "--window-bays"),
    ({"window_bays": -2}, "--window-bays"),
])
def test_bad_windows_are_one_line_errors(kw, field):
    cfg = config(bays=60)
    with pytest.raises(ConfigError) as e:
        s = vehicle_pass.PassSpec(WheelSet((0.0,), (100e3,), 12.0, SpeedProfile.constant(V)),
                                  end_m=13.0, **{"pad_model": "nonlinear", **kw})
        vehicle_pass.WheelPass(cfg, s)
    assert e.value.field == field and "\n" not in str(e.value)


def test_a_window_too_short_for_the_wheels_is_refused():
    cfg = config(bays=60)
    s = vehicle_pass.PassSpec(WheelSet((0.0, 2.5, 15.0, 17.5), (100e3,) * 4, 24.0,
                                       SpeedProfile.constant(V)), end_m=25.0, window_bays=20)
    with pytest.raises(ConfigError, match="holds the wheels"):
        vehicle_pass.WheelPass(cfg, s)


@needs_jit
def test_pass_real_time_preset_on_the_command_line(capsys):
    import json

    from railpad_sim.cli import main as cli
    argv = ["pass", "--load", "1e5", "--speed", "27.78", "--start", "50", "--distance", "1.5",
            "--pad-model", "nonlinear"]
    assert cli.main(argv + ["--real-time"]) == 0
    out = capsys.readouterr()
    assert f"a travelling window of {window.REAL_TIME_BAYS} bays" in out.err
    s = json.loads(out.out)
    assert s["dynamic_amplification"] == pytest.approx(1.0, abs=0.05)
    assert cli.main(argv + ["--window-bays", "15"]) != 0
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith("railpad-sim: error: --window-bays = 15 is not allowed")


@needs_jit
def test_a_live_pass_on_the_window_equals_the_in_process_pass():
    # track_node's pass (PassSession, wheel.window_bays): the same WheelPass engine stepped
    # in uneven pieces; the shifts fall on the same steps, so the same bits
    from railpad_sim.io.wire.wheels import WheelCommand
    from railpad_sim.sweep.pass_session import PassSession, WheelParams
    cfg = config(bays=60)
    s = PassSession(cfg, 2.5e-5, WheelParams(distance_m=2.0, window_bays=20),
                    WheelCommand(100e3, V, 12.0), 1)
    F = []
    while s.running:
        s.advance(137)
        F.append(s.engine.wheel_state()["contact_force_N"].copy())
        w = s.node_displacement_m()
        assert w.size == cfg.model().n_nodes and np.isfinite(w).sum() == 20 * 2 + 1
    assert s.engine.window.shifts >= 3
    res = vehicle_pass.run(cfg, dataclasses.replace(s.spec, output_every=137))
    got = np.array(F[:res.contact_force_N.shape[0]])
    assert np.array_equal(got, res.contact_force_N)


@needs_jit
@pytest.mark.parametrize("features", [
    [{"kind": "rail_joint", "position_m": 52.2, "length_m": 0.6, "bending_stiffness_factor": 0.5,
      "hinge": True, "dip_angle_rad": 0.005, "dip_half_length_m": 0.5}],
    [{"kind": "transition", "layer": "pad", "start_m": 50.0, "length_m": 5.0,
      "stiffness_factor": 3.0}],
    [{"kind": "pad", "positions_m": [51.0, 51.6, 52.2], "stiffness_factor": 0.5}]],
    ids=["rail_joint", "transition", "soft_pads"])
def test_features_stay_in_the_world_as_the_window_passes(features):
    # a hinged, dipped joint (the rows' condensed shapes move with the window, the dip is
    # world roughness), a transition whose stiff end reaches beyond the window's front (the
    # ends' continuation stays nominal) and single soft pads; measured 0.2, 0.05, 0.05 %
    cfg = config(bays=200, features=features)
    a, b, dF, dP = page.compare(cfg, page.pass_spec(25.0, every=2))
    assert dF <= TOL_PCT and dP <= TOL_PCT
    stiff = (a.pad_x_m > 50) & (a.pad_x_m < 64)
    assert np.max(np.abs(a.pad_peak_force_N[stiff] - b.pad_peak_force_N[stiff])) \
        <= 0.01 * np.max(a.pad_peak_force_N[stiff] - 20.36e3)


@needs_jit
def test_the_vehicle_rides_along_on_the_window():
    # the four-wheelset passenger vehicle (21.6 m over its wheelsets): its bodies' state is its
    # own (only the wheelsets' rail rows move at a shift); 80 bays keep the back sponge
    # clear of the last wheelset. Measured: contact 0.011 %, body acceleration 1.6e-5 of its
    # largest, envelope 0.002 % of the fixed 120 m track's
    import railpad_sim as rs
    tr = rs.Track(bays=200, dynamic_model="nonlinear")
    kw = dict(start_m=70.0, distance_m=20.0, output_every=4)
    a = tr.vehicle_pass("manchester_passenger", V, **kw)
    b = tr.vehicle_pass("manchester_passenger", V, window_bays=80, **kw)
    F = a.contact_force_N
    assert np.max(np.abs(b.contact_force_N - F)) <= TOL_PCT / 100 * np.max(np.abs(F))
    acc = np.max(np.abs(a.body_acceleration))
    assert np.max(np.abs(b.body_acceleration - a.body_acceleration)) <= TOL_PCT / 100 * acc
    x = a.pad_x_m
    seen = (x >= 70.0 - 21.56) & (x <= 90.0)
    assert np.max(np.abs(b.pad_peak_force_N[seen] - a.pad_peak_force_N[seen])
                  / a.pad_peak_force_N[seen]) <= TOL_PCT / 100
