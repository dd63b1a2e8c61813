"""The compiled band stepper (railpad_sim.solve.backends.compiled) against the specification,
BatheStepper."""
import os
import subprocess
import sys

import numpy as np
import pytest

from railpad_sim.model.pad_dynamics import NonlinearPads
from railpad_sim.model.track import Geometry, TrackModel
from railpad_sim.solve.backends import compiled, fast
from railpad_sim.solve.bathe import BatheStepper, StepConvergenceError
from railpad_sim.solve.linear import linearise
from railpad_sim.solve.loads import (
    FunctionLoad,
    Harmonic,
    HarmonicPointLoad,
    PointLoad,
    Ramp,
    Step,
    SumLoad,
)
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.stepper import make_stepper
from railpad_sim.solve.system import DynamicSystem

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TOL = 1e-10
DT = 2.5e-5
needs_jit = pytest.mark.skipif(not compiled.AVAILABLE,
                               reason=f"compiled stepper unavailable: {compiled.REASON}")
COUNTERS = ("n_steps", "n_solves", "n_factorizations", "n_iterations", "max_substep_iterations",
            "t_s")
PAD_STATE = ("x", "xd", "z", "z_mid")
PAD_COUNTS = ("separations", "separated", "max_elastic_N", "min_elastic_N")


def rel(x, ref, scale=None):
    """max |x - ref| / scale (default max |ref|)."""
    x, ref = np.asarray(x), np.asarray(ref)
    assert x.shape == ref.shape, (x.shape, ref.shape)
    return float(np.max(np.abs(x - ref), initial=0.0) / (np.max(np.abs(ref)) if scale is None
                                                           else scale))


def assert_same(c, p):
    """Same state, counters and pad state as the specification.

    u to TOL of its size. v and a to TOL of the terms they are made of (v = alpha u + beta,
    a = alpha v + beta): where u carries a static deflection (the nonlinear track) v is ~1e-3 of
    alpha u and a ~1e-2 of alpha v, and the specification itself moves them by ~3e-11 and
    ~5e-10 of their own size when u0 is perturbed by one part in 1e15; on the linearised track
    (no static part in u) this is within TOL of their own size as well."""
    alpha = max(abs(r.alpha) for r in p.rules)
    assert rel(c.u, p.u) < TOL
    assert rel(c.v, p.v, max(np.max(np.abs(p.v)), alpha * np.max(np.abs(p.u)))) < TOL
    assert rel(c.a, p.a, max(np.max(np.abs(p.a)), alpha * np.max(np.abs(p.v)))) < TOL
    assert [getattr(c, k) for k in COUNTERS] == [getattr(p, k) for k in COUNTERS]
    # a converged residual is of rounding size (pad forces ~1e5 N): alike to 1e-8 N of 1e-6 N
    assert c.last_residual_N == pytest.approx(p.last_residual_N, rel=1e-3, abs=1e-8)
    fc, fp = c.system.internal, p.system.internal
    # converged: within the absolute tolerance plus the relative one times a force change over
    # a step, which is below twice the largest total pad force
    bound = c.residual_tolerance_N + (0.0 if fc is None else 2 * c.relative_tolerance
                                      * float(np.max(fc.total_force_N(), initial=0.0)))
    assert c.last_residual_N <= bound or not c.n_iterations
    if fp is not None:
        for k in PAD_STATE:
            assert rel(getattr(fc, k), getattr(fp, k)) < TOL, k
        assert np.array_equal(fc.contact, fp.contact)
        scale = TOL * fp.max_elastic_N      # F_e of a pad near lift-off cancels ~1e-1 of it
        for k in PAD_COUNTS:
            assert getattr(fc, k) == pytest.approx(getattr(fp, k), rel=1e-12, abs=scale), k


def run_both(make_system, dt, force, steps, record, **kw):
    """The compiled and the plain stepper on their own copies of the system; both records."""
    c = compiled.CompiledBandStepper(make_system(), dt, force, **kw)
    p = BatheStepper(make_system(), dt, force, **kw)
    return c, p, c.advance(steps, record_dofs=record), p.advance(steps, record_dofs=record)


def nonlinear_track(bays):
    model = TrackModel(geometry=Geometry(bays=bays))

    def make():
        pads = NonlinearPads(model.pad, model.pad_dofs[model.supported_pads], 20.0)
        return DynamicSystem(model.mass_band, np.zeros((1, model.n_dofs)),
                             model.beam_stiffness_band, pads)
    return model, make


def random_band(rng, n, bw, diag):
    """A random symmetric positive definite band (diagonally dominant)."""
    ab = rng.uniform(-1.0, 1.0, (bw + 1, n))
    ab[0] = diag * (2 * bw + 1 + rng.uniform(0.0, 1.0, n))
    for k in range(1, bw + 1):
        ab[k, n - k:] = 0.0
        ab[k, :n - k] *= diag
    return ab


@pytest.fixture(scope="module")
def lin():
    model = TrackModel()
    return linearise(model, solve_static(model, 100e3))


@needs_jit
@pytest.mark.parametrize("static_N", [0.0, 40e3])
def test_linearised_track_bandwidth_3(lin, static_N):
    n, dof = lin.system.n_dofs, lin.load_dof
    force = HarmonicPointLoad(n, dof, 20e3, 500.0, static_N=static_N)
    c, p, yc, yp = run_both(lambda: lin.system, DT, force, 1500, [dof, dof + 3])
    assert yc.shape == (1500, 2) and rel(yc, yp) < TOL
    assert_same(c, p)
    # plain relative tolerance on v and a too: u has no static part here
    assert rel(c.v, p.v) < TOL and rel(c.a, p.a) < TOL
    assert c.advance(0, record_dofs=dof).shape == (0,) and c.advance(2) is None
    p.advance(2)
    c.step()
    p.step()
    assert_same(c, p)


@needs_jit
@pytest.mark.parametrize("bw", [6])
def test_wide_random_bands_and_summed_point_loads(bw):
    """A band wider than the mass's (the mass's own bw 3 path beside the general effective
    band) and damping narrower still; each (bw, mass bw, damping bw) compiles a kernel of its
    own (some 20 s cold), so one such case (the ballasted track's tests take bw 4)."""
    rng = np.random.default_rng(bw)
    n = 60
    system = DynamicSystem(random_band(rng, n, 3, 1.0), random_band(rng, n, 2, 30.0),
                           random_band(rng, n, bw, 1e6))
    assert system.bandwidth == bw
    force = SumLoad(HarmonicPointLoad(n, 7, 3.0, 40.0, t_start_s=1e-3, static_N=0.5),
                    PointLoad(n, 30, Harmonic(2.0, 25.0)),
                    PointLoad(n, 30, Step(-4.0, 2e-3)) + PointLoad(n, 51, Ramp(6.0, 5e-3, 1e-3)))
    c, p, yc, yp = run_both(lambda: system, 1e-4, force, 800, slice(None), u0=rng.normal(size=n),
                            t0_s=-1e-4, gamma=0.45)
    assert yc.shape == (800, n) and rel(yc, yp) < TOL
    assert_same(c, p)
    assert rel(c.v, p.v) < TOL and rel(c.a, p.a) < TOL


@needs_jit
def test_nonlinear_track_about_its_static_state():
    model, make = nonlinear_track(100)
    n, dof = model.n_dofs, model.load_dof
    force = HarmonicPointLoad(n, dof, 10e3, 500.0, static_N=100e3)
    u0 = solve_static(model, 100e3).u_m
    c, p, yc, yp = run_both(make, DT, force, 300, dof, u0=u0)
    assert rel(yc, yp) < TOL
    assert p.n_iterations > 2 * p.n_steps and p.max_substep_iterations >= 2
    assert p.n_factorizations > 3          # modified Newton did refactor
    assert_same(c, p)
    # in chunks, with the pad state read back at every call, the same again
    for m in (1, 7, 40):
        assert rel(c.advance(m, record_dofs=dof), p.advance(m, record_dofs=dof)) < TOL
    assert_same(c, p)


@needs_jit
def test_nonlinear_track_under_a_large_load_step():
    model, make = nonlinear_track(100)
    n, dof = model.n_dofs, model.load_dof
    force = HarmonicPointLoad(n, dof, 0.0, 0.0, static_N=100e3)       # 0 -> 100 kN at t = 0
    c, p, yc, yp = run_both(make, DT, force, 400, dof)
    assert rel(yc, yp) < TOL
    # from the Taylor prediction (bathe._predict) the spec converges in 2 iterations here
    assert p.max_substep_iterations >= 2 and p.system.internal.max_elastic_N > 50e3
    assert_same(c, p)


@needs_jit
def test_nonlinear_track_from_rest_with_few_pads_above_the_reference_preload():
    """From the unloaded static state every pad sits at p_c (beta = 0): a small step load puts
    only the pads near it above p_c at first (the kernel's damping power over a list of them,
    fewer than an eighth), then the wave spreads (over all pads)."""
    model, make = nonlinear_track(100)
    n, dof = model.n_dofs, model.load_dof
    force = HarmonicPointLoad(n, dof, 0.0, 0.0, static_N=5e3)
    c, p, yc, yp = run_both(make, DT, force, 2, dof, u0=solve_static(model, 0.0).u_m)
    pc = model.pad.damping_reference_preload_N

    def above():
        return np.count_nonzero(p.system.internal.total_force_N() > pc * (1 + 1e-9))
    k = p.system.internal.top.size
    assert 0 < above() < k / 8, (above(), k)
    assert rel(yc, yp) < TOL
    assert_same(c, p)
    assert rel(c.advance(300, record_dofs=dof), p.advance(300, record_dofs=dof)) < TOL
    assert above() > k / 8, (above(), k)
    assert_same(c, p)


@needs_jit
def test_nonlinear_pads_sharing_rows():
    """Two pad sets on the same rail dofs (each half the law's stiffness would be the physical
    split; here the same law twice): B^T r sums on shared rows, the kernel's general path."""
    model = TrackModel(geometry=Geometry(bays=40))
    dofs = model.pad_dofs[model.supported_pads]

    def make():
        pads = NonlinearPads(model.pad, np.concatenate([dofs, dofs[::2]]), 20.0)
        return DynamicSystem(model.mass_band, np.zeros((1, model.n_dofs)),
                             model.beam_stiffness_band, pads)
    n, dof = model.n_dofs, model.load_dof
    force = HarmonicPointLoad(n, dof, 10e3, 500.0, static_N=50e3)
    c, p, yc, yp = run_both(make, DT, force, 200, dof)
    assert rel(yc, yp) < TOL
    assert p.n_iterations > 2 * p.n_steps
    assert_same(c, p)


@needs_jit
def test_nonlinear_track_lifting_off_its_pads():
    model, make = nonlinear_track(100)
    n, dof = model.n_dofs, model.load_dof
    force = SumLoad(HarmonicPointLoad(n, dof, 0.0, 0.0, static_N=-150e3),
                    PointLoad(n, dof - 8, Ramp(20e3, 2e-3)))
    c, p, yc, yp = run_both(make, DT, force, 400, dof)
    assert rel(yc, yp) < TOL
    assert p.system.internal.separations > 0 and p.system.internal.separated > 0
    assert_same(c, p)


@needs_jit
def test_non_convergence_raises_the_same_error():
    model, make = nonlinear_track(20)
    n, dof = model.n_dofs, model.load_dof
    # from rest under 1 kN at 500 Hz one iteration per sub-step does (the Taylor start,
    # bathe._predict) until 100 kN arrives at step 10: one iteration leaves ~0.04 N there
    force = SumLoad(HarmonicPointLoad(n, dof, 1e3, 500.0), PointLoad(n, dof, Step(100e3, 10 * DT)))
    # the absolute criterion alone (the relative one lets this step converge)
    c = compiled.CompiledBandStepper(make(), DT, force, max_iterations=1, relative_tolerance=0.0)
    p = BatheStepper(make(), DT, force, max_iterations=1, relative_tolerance=0.0)
    errors = []
    for st in (c, p):
        with pytest.raises(StepConvergenceError) as e:
            st.advance(50)
        errors.append(e.value)
    assert (errors[0].step, errors[0].t_s) == (errors[1].step, errors[1].t_s)
    assert errors[1].step == 10 and errors[1].residual_N > 1e-2
    assert errors[0].residual_N == pytest.approx(errors[1].residual_N, rel=1e-3, abs=1e-8)
    assert str(errors[0]).split(":")[0] == str(errors[1]).split(":")[0]
    assert_same(c, p)                      # left at the start of the failing step, alike


@needs_jit
def test_force_swap_reset_and_a_state_put_in_by_hand():
    model, make = nonlinear_track(40)
    n, dof = model.n_dofs, model.load_dof
    c, p, yc, yp = run_both(make, DT, HarmonicPointLoad(n, dof, 5e3, 300.0, static_N=60e3),
                            200, dof)
    for st in (c, p):
        st.force = HarmonicPointLoad(n, dof, 15e3, 700.0, t_start_s=st.t_s, static_N=80e3)
        st.a = st.consistent_acceleration(st.force(st.t_s))
    assert rel(c.advance(200, record_dofs=dof), p.advance(200, record_dofs=dof)) < TOL
    assert_same(c, p)
    for st in (c, p):
        st.force.static_N = 90e3            # read at every advance
        st.v = st.v * 0.5
        st.restart_internal()               # the pads restart relaxed at the present state
    assert rel(c.advance(100, record_dofs=dof), p.advance(100, record_dofs=dof)) < TOL
    assert_same(c, p)
    for st in (c, p):
        st.reset(t0_s=0.01)
    assert rel(c.advance(100, record_dofs=dof), p.advance(100, record_dofs=dof)) < TOL
    assert_same(c, p)
    with pytest.raises(TypeError):
        c.force = FunctionLoad(lambda t: np.zeros(n))


@needs_jit
def test_what_it_takes_and_what_make_stepper_picks(lin):
    n, dof = lin.system.n_dofs, lin.load_dof
    model, make = nonlinear_track(10)
    harmonic = HarmonicPointLoad(n, dof, 1.0, 100.0)
    assert isinstance(make_stepper(lin.system, DT, harmonic), fast.CompiledBatheStepper)
    with_static = HarmonicPointLoad(n, dof, 1.0, 100.0, static_N=5e3)
    st = make_stepper(lin.system, DT, with_static, t0_s=0.5, residual_tolerance_N=1e-3)
    assert type(st) is compiled.CompiledBandStepper and st.t_s == 0.5
    nl = make_stepper(make(), DT, HarmonicPointLoad(model.n_dofs, model.load_dof, 1.0, 100.0,
                                                    static_N=5e3), max_iterations=7)
    assert type(nl) is compiled.CompiledBandStepper and nl.max_iterations == 7
    for force in (FunctionLoad(lambda t: np.zeros(n)), PointLoad(n, dof, lambda t: 1.0),
                  PointLoad(n, dof, Harmonic([1.0, 2.0], [100.0, 200.0]))):
        assert not compiled.supports(lin.system, force)
        assert type(make_stepper(lin.system, DT, force)) is BatheStepper
    many = HarmonicPointLoad(n, dof, [1.0, 2.0], [100.0, 200.0])     # the fused batched kernel
    assert not compiled.supports(lin.system, many)
    assert isinstance(make_stepper(lin.system, DT, many), fast.CompiledBatheStepper)
    assert "n_dofs" in compiled.unsupported_reason(lin.system, HarmonicPointLoad(n + 1, 0, 1, 1))
    assert "more than one case" in compiled.unsupported_reason(
        lin.system, PointLoad(n, dof, Harmonic(np.ones(2), [1.0, 2.0])))

    class OtherForce:
        top = bottom = np.zeros(1, dtype=np.int64)
    other = DynamicSystem(lin.system.mass_band, lin.system.damping_band,
                          lin.system.stiffness_band, OtherForce())
    assert "no law" in compiled.unsupported_reason(other, harmonic)
    with pytest.raises(TypeError):
        compiled.CompiledBandStepper(other, DT, harmonic)
    assert compiled.warmup() >= 0.0 and compiled.COMPILE_SECONDS == compiled.warmup()


def test_without_jit_make_stepper_falls_back_for_nonlinear_systems():
    code = """
import warnings
import numpy as np
from railpad_sim.solve.backends import compiled
from railpad_sim.solve.loads import HarmonicPointLoad
from railpad_sim.model.pad import PadLaw
from railpad_sim.model.pad_dynamics import NonlinearPads
from railpad_sim.solve.stepper import make_stepper
from railpad_sim.solve.system import DynamicSystem
assert not compiled.AVAILABLE and "RAILPAD_SIM_NO_JIT" in compiled.REASON, compiled.REASON
assert compiled.supports.__module__ == "railpad_sim.solve.backends.compiled"
ab = np.array([[2.0, 2.0], [0.5, 0.0]])
system = DynamicSystem(ab, 0 * ab, 1e7 * ab, NonlinearPads(PadLaw(), [0, 1], 1.0))
assert compiled.unsupported_reason(system, HarmonicPointLoad(2, 0, 1.0, 5.0)) == compiled.REASON
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    st = make_stepper(system, 1e-3, HarmonicPointLoad(2, 0, 1.0, 5.0, static_N=1e3))
assert type(st).__name__ == "BatheStepper", type(st)
assert any("RAILPAD_SIM_NO_JIT" in str(w.message) for w in caught)
st.advance(3)
"""
    path = [ROOT] + ([os.environ["PYTHONPATH"]] if os.environ.get("PYTHONPATH") else [])
    env = dict(os.environ, RAILPAD_SIM_NO_JIT="1", PYTHONPATH=os.pathsep.join(path))
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr


@needs_jit
def test_recording_only_some_steps():
    """advance_recording(steps=...) gives the rows of those steps of a full recording, in the
    spec and the kernel alike; bad step lists are refused by name."""
    model, make = nonlinear_track(20)
    n, dof = model.n_dofs, model.load_dof
    force = HarmonicPointLoad(n, dof, 10e3, 500.0, static_N=50e3)
    u0 = solve_static(model, 50e3).u_m
    picks = [0, 3, 4, 11]
    for cls in (BatheStepper, compiled.CompiledBandStepper):
        full = cls(make(), DT, force, u0=u0).advance_recording(12, [dof, dof + 1], internal=True)
        some = cls(make(), DT, force, u0=u0).advance_recording(12, [dof, dof + 1], internal=True,
                                                               steps=picks)
        for a, b in zip(full, some):
            if a is None:
                assert b is None
            else:
                assert b.shape == (len(picks),) + a.shape[1:]
                np.testing.assert_array_equal(a[picks], b)
        none = cls(make(), DT, force, u0=u0).advance_recording(5, [dof], steps=[])
        assert none[0].shape == (0, 1)
        for bad in ([3, 3], [5], [-1], [1.5]):
            with pytest.raises(ValueError, match="steps = .* not allowed"):
                cls(make(), DT, force, u0=u0).advance_recording(5, [dof], steps=bad)


@needs_jit
def test_a_nan_state_fails_as_the_spec_does():
    """A NaN in the state makes the pads' residual NaN: not converged (the spec's np.max keeps
    NaN where a running max() would skip it), the same StepConvergenceError, never a NaN
    state handed out as a converged step."""
    model, make = nonlinear_track(20)
    n, dof = model.n_dofs, model.load_dof
    force = HarmonicPointLoad(n, dof, 0.0, 0.0, static_N=50e3)
    v0 = np.zeros(n)
    v0[dof] = np.nan
    errors = []
    for cls in (BatheStepper, compiled.CompiledBandStepper):
        st = cls(make(), DT, force, u0=solve_static(model, 50e3).u_m, v0=v0)
        with pytest.raises(StepConvergenceError, match="residual nan N") as err:
            st.advance(3)
        errors.append(str(err.value))
    assert errors[0] == errors[1]


@needs_jit
def test_a_second_process_loads_the_kernel_from_the_disk_cache():
    """The kernel is cached on disk (numba refuses to cache one that calls a jitted closure: then
    every process compiled it for a minute, and track_node's start-up warm-up hit timeouts). The
    first process compiles it if no earlier one has; the second must load it, compiling nothing."""
    code = """
from railpad_sim.solve.backends import compiled
compiled.warmup()
adv = compiled._kernels(1, 1, -1)[0]
print(sum(adv.stats.cache_hits.values()), sum(adv.stats.cache_misses.values()))
"""
    path = [ROOT] + ([os.environ["PYTHONPATH"]] if os.environ.get("PYTHONPATH") else [])
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(path))
    for _ in range(2):
        r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True,
                           text=True, timeout=900)
        assert r.returncode == 0, r.stdout + r.stderr
    hits, misses = (int(x) for x in r.stdout.split()[-2:])
    assert hits >= 1 and misses == 0, r.stdout + r.stderr
