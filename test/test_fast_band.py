"""The compiled linear-harmonic band stepper (railpad_sim.solve.backends.fast_band) against the
plain BatheStepper, on the systems the fused kernel does not take (ballasted: half-bandwidth 4 and
rail-sleeper dashpots; absorbing ends: 2 x 2 end dashpots); make_stepper's choice."""
from types import SimpleNamespace

import numpy as np
import pytest

from railpad_sim.model.components import Support
from railpad_sim.model.track import Geometry, TrackModel
from railpad_sim.solve.backends import fast_band
from railpad_sim.solve.bathe import BatheStepper
from railpad_sim.solve.linear import linearise
from railpad_sim.solve.loads import HarmonicPointLoad, PointLoad
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.stepper import make_stepper
from railpad_sim.solve.system import DynamicSystem

# the kernel's sums run in another order and its solves multiply by reciprocal diagonals:
# rounding (measured 1e-13 of the response, 1e-11 of the acceleration over 300 steps)
TOL = 1e-10
needs_jit = pytest.mark.skipif(not fast_band.AVAILABLE,
                               reason=f"compiled stepper unavailable: {fast_band.REASON}")


def rel(x, ref):
    x, ref = np.asarray(x), np.asarray(ref)
    assert x.shape == ref.shape, (x.shape, ref.shape)
    return float(np.max(np.abs(x - ref)) / np.max(np.abs(ref)))


@pytest.fixture(scope="module")
def systems():
    out = {}
    for name, model in (("ballasted", TrackModel(support=Support(type="ballasted"),
                                                 geometry=Geometry(bays=40))),
                        ("absorbing", TrackModel(geometry=Geometry(bays=40, ends="absorbing")))):
        lin = linearise(model, solve_static(model, 50e3))
        out[name] = (model, lin.system_at(300.0))
    return out


@needs_jit
@pytest.mark.parametrize("name", ["ballasted", "absorbing"])
@pytest.mark.parametrize("cases", [None, 3, 11])
def test_matches_plain_stepper(systems, name, cases):
    model, system = systems[name]
    assert system.c_diag is None        # what keeps it off the fused kernel
    n, dof = system.n_dofs, model.load_dof
    if cases is None:
        force = HarmonicPointLoad(n, dof, 20e3, 300.0, t_start_s=1e-4, static_N=5e3)
    else:   # 11: a full block of 8 and a padded one
        force = HarmonicPointLoad(n, dof, np.linspace(1e3, 2e4, cases),
                                  np.linspace(100.0, 900.0, cases))
    u0 = np.full((n,) if cases is None else (n, cases), 1e-6)
    kw = dict(u0=u0, t0_s=2e-4, gamma=0.55)
    c = fast_band.BandBatheStepper(system, 2.5e-5, force, **kw)
    p = BatheStepper(system, 2.5e-5, force, **kw)
    dofs = [dof - 1, dof, dof + 4]
    yc, yp = c.advance(300, record_dofs=dofs), p.advance(300, record_dofs=dofs)
    assert yc.shape == yp.shape and rel(yc, yp) < TOL
    for field in ("u", "v", "a"):
        assert rel(getattr(c, field), getattr(p, field)) < TOL, field
    assert (c.n_steps, c.n_solves, c.t_s) == (p.n_steps, p.n_solves, p.t_s)
    # a state set by hand, another load of the same shape, single steps
    c.u, p.u = c.u * 0.5, p.u * 0.5
    c.force = p.force = HarmonicPointLoad(n, dof + 2, force.amplitude_N * 2, force.frequency_Hz)
    c.step()
    p.step()
    assert c.advance(5) is None and p.advance(5) is None
    assert rel(c.u, p.u) < TOL and rel(c.a, p.a) < TOL


@needs_jit
def test_make_stepper_picks_it_for_batched_cases_only(systems):
    model, system = systems["ballasted"]
    n, dof = system.n_dofs, model.load_dof
    batched = HarmonicPointLoad(n, dof, np.ones(4), [100.0, 200.0, 300.0, 400.0])
    assert isinstance(make_stepper(system, 1e-4, batched), fast_band.BandBatheStepper)
    one = make_stepper(system, 1e-4, HarmonicPointLoad(n, dof, 1.0, 100.0))
    assert not isinstance(one, fast_band.BandBatheStepper)    # the compiled band stepper


def test_rejects_what_it_cannot_run(systems):
    model, system = systems["ballasted"]
    n = system.n_dofs
    assert "HarmonicPointLoad" in fast_band.unsupported_reason(
        system, PointLoad(n, 0, lambda t: 1.0)) or not fast_band.AVAILABLE
    nonlinear = DynamicSystem(system.mass_band, system.damping_band, system.stiffness_band,
                              internal=SimpleNamespace(top=np.array([0]), bottom=np.array([-1])))
    if fast_band.AVAILABLE:
        assert "not linear" in fast_band.unsupported_reason(
            nonlinear, HarmonicPointLoad(n, 0, 1.0, 10.0))
        wide = DynamicSystem(np.vstack([system.mass_band, np.zeros((6, n))]),
                             np.vstack([system.damping_band, np.zeros((6, n))]),
                             np.vstack([system.stiffness_band, np.zeros((6, n))]))
        assert "half-bandwidth" in fast_band.unsupported_reason(
            wide, HarmonicPointLoad(n, 0, 1.0, 10.0))
        with pytest.raises(ValueError, match="cannot run this case"):
            fast_band.BandBatheStepper(wide, 1e-4, HarmonicPointLoad(n, 0, 1.0, 10.0))
