"""The fused kernel for any half-bandwidth and banded damping
(railpad_sim.solve.backends.fast_wide) against the plain BatheStepper: the ballasted track
(half-bandwidth 4, rail-sleeper dashpots), absorbing ends
(3, end dashpots), random SPD bands of half-bandwidth 1, 5 and 6 with narrower damping and mass;
make_stepper's choice."""
from types import SimpleNamespace

import numpy as np
import pytest

from railpad_sim.model.components import Support
from railpad_sim.model.track import Geometry, TrackModel
from railpad_sim.solve.backends import compiled, fast, fast_band, fast_wide
from railpad_sim.solve.bathe import BatheStepper
from railpad_sim.solve.linear import linearise
from railpad_sim.solve.loads import Harmonic, HarmonicPointLoad, PointLoad
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.stepper import make_stepper
from railpad_sim.solve.system import DynamicSystem
from test_fast import assert_same_state, rel

# rounding only: the kernel multiplies by reciprocal diagonals, factors A2 as U U^T, sums a
# row's band products in another order and fuses FMAs. Measured here: at most 6e-12 of the
# records and of u, v; 9e-12 of the acceleration (a = c3 v + ..., the largest cancellation);
# the compiled and batched band steppers differ from the specification as much. 1e-10: a decade
# above (test_fast.assert_same_state's tolerance too).
TOL = 1e-10
needs_jit = pytest.mark.skipif(not fast_wide.AVAILABLE,
                               reason=f"compiled stepper unavailable: {fast_wide.REASON}")


def random_band(rng, n, b, scale):
    """An SPD lower band of reach ``b`` (strictly diagonally dominant), scaled by ``scale``."""
    ab = np.zeros((b + 1, n))
    for k in range(1, b + 1):
        ab[k, :n - k] = rng.uniform(-1.0, 1.0, n - k)
    row_sum = np.zeros(n)
    for k in range(1, b + 1):
        row_sum[:n - k] += np.abs(ab[k, :n - k])
        row_sum[k:] += np.abs(ab[k, :n - k])
    ab[0] = row_sum + rng.uniform(0.5, 1.5, n)
    return scale * ab


def random_system(n, bw, bm, bc, seed):
    rng = np.random.default_rng(seed)
    M = random_band(rng, n, bm, 1.0)
    K = random_band(rng, n, bw, 1e4)
    C = random_band(rng, n, bc, 2.0)
    return DynamicSystem(M, C, K)


@pytest.fixture(scope="module")
def tracks():
    models = {"ballasted": TrackModel(support=Support(type="ballasted"),
                                      geometry=Geometry(bays=40)),
              "absorbing": TrackModel(geometry=Geometry(bays=40, ends="absorbing"))}
    return {name: (m, linearise(m, solve_static(m, 50e3)).system_at(300.0))
            for name, m in models.items()}


@needs_jit
@pytest.mark.parametrize("name, bands", [("ballasted", (4, 4, 2)), ("absorbing", (3, 3, 1))])
def test_track_matches_plain_stepper(tracks, name, bands):
    model, system = tracks[name]
    assert system.c_diag is None and fast.unsupported_reason(system, HarmonicPointLoad(
        system.n_dofs, 0, 1.0, 1.0)) is not None         # what keeps it off fast.py's kernel
    n, dof = system.n_dofs, model.load_dof
    f0 = 300.0
    force = HarmonicPointLoad(n, dof, 20e3, f0)
    c = fast_wide.FusedBandStepper(system, 1.0 / (40 * f0), force)
    p = BatheStepper(system, 1.0 / (40 * f0), force)
    assert c._bands == bands
    yc, yp = c.advance(2000, record_dofs=dof), p.advance(2000, record_dofs=dof)
    assert yc.shape == (2000,) and rel(yc, yp) < TOL
    assert_same_state(c, p)
    dofs = [dof - 2, dof, dof + 5]
    yc, yp = c.advance(7, record_dofs=dofs), p.advance(7, record_dofs=dofs)
    assert yc.shape == (7, 3) and rel(yc, yp) < TOL
    c.step()
    p.step()
    assert c.advance(3) is None and p.advance(3) is None
    assert c.advance(0, record_dofs=dof).shape == (0,)
    p.advance(0)
    assert_same_state(c, p)


@needs_jit
def test_initial_state_start_time_gamma_swap_and_reset(tracks):
    model, system = tracks["ballasted"]
    n, dof = system.n_dofs, model.load_dof
    rng = np.random.default_rng(3)
    u0, v0 = 1e-6 * rng.standard_normal(n), 1e-4 * rng.standard_normal(n)
    force = HarmonicPointLoad(n, dof, 5e3, 450.0, t_start_s=1e-3)
    kw = dict(u0=u0, v0=v0, t0_s=2e-4, gamma=0.55)
    c, p = (fast_wide.FusedBandStepper(system, 2.5e-5, force, **kw),
            BatheStepper(system, 2.5e-5, force, **kw))
    assert rel(c.a, p.a) < 1e-14     # the same consistent acceleration (the spec's code)
    everything = slice(None)
    assert rel(c.advance(800, record_dofs=everything),
               p.advance(800, record_dofs=everything)) < TOL
    assert_same_state(c, p)
    # a new load from now (the simulation's way), a state edited by hand, a changed amplitude
    # (a force on the recorded displacement dof: a moment on the next dof moves it 200 times
    # less, and the same rounding of the whole state, as large in every compiled stepper, was
    # then 8e-11 of the record)
    for st in (c, p):
        st.force = HarmonicPointLoad(n, dof, 2e4, 900.0, t_start_s=st.t_s)
        st.a = st.consistent_acceleration(st.force(st.t_s))
        st.v[dof] += 1e-3
    assert rel(c.advance(500, record_dofs=dof), p.advance(500, record_dofs=dof)) < TOL
    for st in (c, p):
        st.force.amplitude_N = 0.5 * st.force.amplitude_N
    assert rel(c.advance(200, record_dofs=dof), p.advance(200, record_dofs=dof)) < TOL
    assert_same_state(c, p)
    u_before = c.u
    kept = u_before.copy()
    c.advance(3)
    assert np.array_equal(u_before, kept)       # the state is handed out as new arrays
    p.advance(3)
    for st in (c, p):
        st.reset(0.5 * p.u, -0.2 * p.v, t0_s=0.125)
    assert c.t_s == 0.125 and c.n_steps == 0
    assert rel(c.advance(600, record_dofs=dof), p.advance(600, record_dofs=dof)) < TOL
    assert_same_state(c, p)


@needs_jit
@pytest.mark.parametrize("n, bw, bm, bc", [(60, 5, 5, 2), (61, 6, 2, 4), (3, 1, 0, 1),
                                           (40, 6, 6, 0)])
def test_random_wide_bands_match_plain_stepper(n, bw, bm, bc):
    # damping and mass narrower than the system (the lag is their wider reach), a damping
    # wider than the mass, a three-dof chain with half-bandwidth 1, a diagonal damping at bw 6
    system = random_system(n, bw, bm, bc, seed=n + bw)
    assert (system.bandwidth, fast_wide.reach(system.mass_band),
            fast_wide.reach(system.damping_band)) == (bw, bm, bc)
    dof = n // 3
    dt = 2e-3     # about 30 steps per period of the stiffest mode: all modes excited
    force = HarmonicPointLoad(n, dof, 3.0, 7.0)
    kw = dict(u0=np.linspace(-1e-3, 1e-3, n), v0=np.full(n, 1e-2))
    c = make_stepper(system, dt, force, **kw)
    assert type(c) is fast_wide.FusedBandStepper
    p = BatheStepper(system, dt, force, **kw)
    yc, yp = c.advance(1500, record_dofs=[0, dof, n - 1]), p.advance(
        1500, record_dofs=[0, dof, n - 1])
    assert rel(yc, yp) < TOL
    assert_same_state(c, p)


@needs_jit
def test_make_stepper_picks_it_where_it_applies(tracks):
    model, system = tracks["ballasted"]
    n, dof = system.n_dofs, model.load_dof
    one = HarmonicPointLoad(n, dof, 1.0, 100.0)
    st = make_stepper(system, 1e-4, one, t0_s=0.5, residual_tolerance_N=1e-3)
    assert type(st) is fast_wide.FusedBandStepper and st.t_s == 0.5
    _, absorbing = tracks["absorbing"]
    assert type(make_stepper(absorbing, 1e-4, HarmonicPointLoad(absorbing.n_dofs, dof, 1.0,
                                                                100.0))) \
        is fast_wide.FusedBandStepper
    # m cases: the batched band stepper; a constant part: the compiled band stepper
    batched = HarmonicPointLoad(n, dof, np.ones(3), [100.0, 200.0, 300.0])
    assert type(make_stepper(system, 1e-4, batched)) is fast_band.BandBatheStepper
    static = HarmonicPointLoad(n, dof, 1.0, 100.0, static_N=5e3)
    assert type(make_stepper(system, 1e-4, static)) is compiled.CompiledBandStepper
    # the slab's half-bandwidth 3 with diagonal damping stays on fast.py's kernel
    slab = linearise(TrackModel(geometry=Geometry(bays=20)), solve_static(
        TrackModel(geometry=Geometry(bays=20)), 0.0)).system
    assert type(make_stepper(slab, 1e-4, HarmonicPointLoad(slab.n_dofs, 5, 1.0, 100.0))) \
        is fast.CompiledBatheStepper
    assert fast_wide.COMPILE_SECONDS[(4, 4, 2)] >= 0.0


def test_rejects_what_it_cannot_run(tracks):
    model, system = tracks["ballasted"]
    n, dof = system.n_dofs, model.load_dof
    if not fast_wide.AVAILABLE:
        assert fast_wide.unsupported_reason(system, HarmonicPointLoad(n, dof, 1.0, 1.0)) \
            == fast_wide.REASON
        return
    reason = fast_wide.unsupported_reason
    assert "HarmonicPointLoad" in reason(system, PointLoad(n, dof, Harmonic(1.0, 100.0)))
    assert "constant part" in reason(system, HarmonicPointLoad(n, dof, 1.0, 1.0, static_N=1.0))
    assert "more than one case" in reason(system, HarmonicPointLoad(n, dof, [1.0, 2.0],
                                                                    [1.0, 2.0]))
    nonlinear = DynamicSystem(system.mass_band, system.damping_band, system.stiffness_band,
                              internal=SimpleNamespace(top=np.array([0]), bottom=np.array([-1])))
    assert "nonlinear" in reason(nonlinear, HarmonicPointLoad(n, dof, 1.0, 1.0))
    wide = random_system(30, fast_wide.MAX_BW + 1, 1, 1, seed=0)
    assert f"half-bandwidth {fast_wide.MAX_BW + 1}" in reason(
        wide, HarmonicPointLoad(30, 0, 1.0, 1.0))
    with pytest.raises(ValueError, match="cannot run this case"):
        fast_wide.FusedBandStepper(wide, 1e-4, HarmonicPointLoad(30, 0, 1.0, 1.0))
    with pytest.raises(TypeError):
        fast_wide.FusedBandStepper(system, 1e-4, PointLoad(n, dof, Harmonic(1.0, 100.0)))
    st = fast_wide.FusedBandStepper(system, 1e-4, HarmonicPointLoad(n, dof, 1.0, 100.0))
    with pytest.raises(TypeError):
        st.force = PointLoad(n, dof, Harmonic(1.0, 100.0))
    with pytest.raises(ValueError):    # two cases for a one-case state
        st.force = HarmonicPointLoad(n, dof, [1.0, 2.0], [100.0, 200.0])
    with pytest.raises(ValueError):
        st.force = HarmonicPointLoad(n, n, 1.0, 100.0)
    with pytest.raises(ValueError):
        st.advance(-1)


@needs_jit
def test_half_bandwidth_zero_runs_as_one():
    # one mass-spring-damper (fast.py's case, here through this kernel, padded to bw 1)
    system = DynamicSystem.with_diagonal_damping(np.array([[2.0]]), np.array([[800.0]]),
                                                 np.array([4.0]))
    force = HarmonicPointLoad(1, 0, 3.0, 2.0)
    c = fast_wide.FusedBandStepper(system, 2e-3, force, u0=[1e-3])
    p = BatheStepper(system, 2e-3, force, u0=[1e-3])
    assert c._bands == (1, 0, 0)
    assert rel(c.advance(400, record_dofs=0), p.advance(400, record_dofs=0)) < TOL
    assert_same_state(c, p)
