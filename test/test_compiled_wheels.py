"""The compiled band stepper with wheels on Hertz springs (attached bodies) against the spec.

Each pass runs twice, on :class:`BatheStepper` (the specification) and on
:class:`CompiledBandStepper` (what :func:`make_stepper` picks), and every output is compared.

Tolerance ``TOL = 1e-10`` of each output's largest magnitude: the kernel takes the same Newton
iterates with the same refactor and convergence decisions, so the two differ by rounding only:
the ``L D L^T`` factor instead of LAPACK's ``L L^T``, fused multiply-adds, the order in which pad
and wheel terms are summed into one residual vector, and the wheel geometry (rows, roughness)
tabulated for many times at once by the same formulas. Each is ~1e-16 relative per operation;
over a few hundred steps, through the band solves, it shows as 1e-13..1e-12 (measured). A
flipped decision (a residual exactly at a threshold) would change the outputs by the Newton
tolerance's share, 1e-6 to 1e-4 of them: far above TOL, so the test tells the two apart.
"""
import dataclasses

import numpy as np
import pytest

from railpad_sim.model.components import Support
from railpad_sim.model.pad_dynamics import PadDynamics
from railpad_sim.model.roughness import RandomRoughness, WheelFlat, iso3095_limit
from railpad_sim.model.track import Geometry
from railpad_sim.solve import vehicle_pass
from railpad_sim.solve.backends import compiled
from railpad_sim.solve.bathe import BatheStepper, NewtonStepSettings
from railpad_sim.solve.moving import SpeedProfile, WheelSet
from railpad_sim.solve.stepper import make_stepper
from railpad_sim.solve.track_config import TrackConfig

needs_jit = pytest.mark.skipif(not compiled.AVAILABLE, reason=compiled.REASON or "no numba")
TOL = 1e-10
V = 100 / 3.6
OUTPUTS = ("contact_force_N", "wheel_displacement_m", "rail_displacement_m", "pad_force_N",
           "pad_peak_force_N", "pad_compression_m")


def config(support=Support(), bays=60):
    return TrackConfig(geometry=Geometry(bays=bays), support=support,
                       pad_dynamics=PadDynamics(dynamic_model="nonlinear"))


def both(monkeypatch, cfg, spec):
    """(spec result, kernel result, kernel stepper)."""
    made = {}

    def spec_stepper(system, dt, load, **kw):
        return BatheStepper(system, dt, load, **kw)

    def picked(system, dt, load, **kw):
        made["s"] = make_stepper(system, dt, load, **kw)
        return made["s"]

    monkeypatch.setattr(vehicle_pass, "make_stepper", spec_stepper)
    a = vehicle_pass.run(cfg, spec)
    monkeypatch.setattr(vehicle_pass, "make_stepper", picked)
    b = vehicle_pass.run(cfg, spec)
    return a, b, made["s"]


def assert_same(a, b, tol=TOL):
    """Equal outputs to ``tol`` of their scale; at TOL the same counters as well (a looser
    ``tol`` admits a convergence decision taken differently: one iteration more or less)."""
    for name in OUTPUTS:
        x, y = getattr(a, name), getattr(b, name)
        assert np.array_equal(np.isnan(x), np.isnan(y)), name
        scale = np.nanmax(np.abs(x))
        assert scale > 0 and np.nanmax(np.abs(x - y)) <= tol * scale, name
    np.testing.assert_array_equal(a.losses_of_contact, b.losses_of_contact)
    assert a.pad_separations == b.pad_separations
    if tol == TOL:
        assert a.newton_iterations_per_substep == b.newton_iterations_per_substep


@needs_jit
def test_wheel_flat_pass_nonlinear_pads_loses_contact_and_matches_the_spec(monkeypatch):
    # a 1 mm flat at 100 km/h: the wheel leaves the rail and lands again within the pass
    wheels = WheelSet((0.0,), (100e3,), 12.0, SpeedProfile.constant(V))
    spec = vehicle_pass.PassSpec(wheels, pad_model="nonlinear", roughness=WheelFlat(
        1e-3, 0.05, 12.05), end_m=12.35, output_every=5)
    a, b, stepper = both(monkeypatch, config(), spec)
    assert isinstance(stepper, compiled.CompiledBandStepper)
    assert a.losses_of_contact[0] >= 1 and a.contact_force_N.min() == 0.0
    assert_same(a, b)


@needs_jit
def test_bogie_on_linearised_pads_random_roughness_matches_the_spec(monkeypatch):
    lam, lev = iso3095_limit()
    wheels = WheelSet((0.0, 2.5), (80e3, 90e3), 14.0, SpeedProfile((0.0, 0.01), (20.0, 30.0)))
    spec = vehicle_pass.PassSpec(dataclasses.replace(wheels), pad_model="linearised",
                                 roughness=RandomRoughness(lam, lev + 20.0, seed=3),
                                 end_m=14.25, output_every=4, wheel_mass_kg=500.0)
    a, b, _ = both(monkeypatch, config(), spec)
    assert_same(a, b)


@needs_jit
def test_bogie_on_nonlinear_pads_matches_the_spec(monkeypatch):
    # two wheels on the pads' rows: the kernel takes the residual of the pads under them from the
    # wheels' rows and the others' from |r|; the spec's from every row
    wheels = WheelSet((0.0, 1.8), (100e3, 80e3), 12.0, SpeedProfile.constant(V))
    spec = vehicle_pass.PassSpec(wheels, pad_model="nonlinear", end_m=12.4, output_every=4,
                                 roughness=WheelFlat(5e-4, 0.04, 12.1))
    a, b, stepper = both(monkeypatch, config(), spec)
    assert isinstance(stepper, compiled.CompiledBandStepper)
    assert_same(a, b)


@needs_jit
def test_ballasted_track_wider_band_matches_the_spec(monkeypatch):
    # the absolute convergence test only: with the default relative one (a share of the pads'
    # force change over the step) the flat's impact meets a convergence decision that the two
    # backends take differently (their residual norms differ in the last bits), a jump of
    # ~0.1 N in 5e5 N; the default settings are held to the Newton tolerance's share (1e-6)
    base = config(Support(type="ballasted"))
    exact = dataclasses.replace(base, stepping=NewtonStepSettings(relative_tolerance=0.0))
    assert base.model().n_dofs > 2 * (base.geometry.bays * base.geometry.elements_per_bay)
    wheels = WheelSet((0.0,), (100e3,), 12.0, SpeedProfile.constant(V))
    spec = vehicle_pass.PassSpec(wheels, pad_model="nonlinear", roughness=WheelFlat(
        1e-3, 0.05, 12.05), end_m=12.3, output_every=3)
    a, b, stepper = both(monkeypatch, exact, spec)
    assert stepper.system.bandwidth > 3
    assert_same(a, b)
    a, b, stepper = both(monkeypatch, base, spec)
    assert_same(a, b, tol=1e-6)


@needs_jit
def test_envelope_is_over_every_step_not_the_output_rows():
    # the peak over every step is the same whatever the output spacing, and at least the
    # largest sampled pad force; sampled every 7 steps alone it would miss peaks
    wheels = WheelSet((0.0,), (100e3,), 12.0, SpeedProfile.constant(V))
    for pad_model in ("nonlinear", "linearised"):
        runs = [vehicle_pass.run(config(), vehicle_pass.PassSpec(
            wheels, pad_model=pad_model, roughness=WheelFlat(1e-3, 0.05, 12.05), end_m=12.3,
            output_every=every)) for every in (1, 7)]
        every_step, sparse = runs
        np.testing.assert_allclose(every_step.pad_peak_force_N,
                                   np.max(every_step.pad_force_N, axis=0), rtol=1e-13)
        np.testing.assert_allclose(sparse.pad_peak_force_N, every_step.pad_peak_force_N,
                                   rtol=1e-12)
        assert np.all(sparse.pad_peak_force_N >= np.max(sparse.pad_force_N, axis=0))
        assert np.any(sparse.pad_peak_force_N > np.max(sparse.pad_force_N, axis=0) * (1 + 1e-6))


@needs_jit
def test_make_stepper_picks_the_kernel_for_hertz_wheels_only():
    class Other:                    # an attached body the kernel has no model for
        span = 3
    cfg = config()
    model = cfg.model()
    from railpad_sim.solve.loads import ConstantLoad
    from railpad_sim.solve.system import DynamicSystem
    system = DynamicSystem(model.mass_band, np.zeros((1, model.n_dofs)),
                           model.beam_stiffness_band, attached=Other())
    reason = compiled.unsupported_reason(system, ConstantLoad(np.zeros(model.n_dofs)))
    assert reason and "Other" in reason


@needs_jit
def test_prescribed_moving_forces_match_the_spec(monkeypatch):
    wheels = WheelSet((0.0, 1.8), (100e3, 60e3), 12.0, SpeedProfile.constant(V))
    for pad_model in ("nonlinear", "linearised"):
        spec = vehicle_pass.PassSpec(wheels, pad_model=pad_model, wheel_model="force",
                                     end_m=12.2, output_every=4)
        a, b, stepper = both(monkeypatch, config(), spec)
        assert isinstance(stepper, compiled.CompiledBandStepper)
        for name in OUTPUTS[2:]:
            x, y = getattr(a, name), getattr(b, name)
            assert np.nanmax(np.abs(x - y)) <= TOL * np.nanmax(np.abs(x)), (pad_model, name)
