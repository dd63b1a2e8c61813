"""The compiled Bathe stepper (railpad_sim.solve.backends.fast) against the plain BatheStepper;
make_stepper."""
import os
import subprocess
import sys

import numpy as np
import pytest

from railpad_sim.model.track import TrackModel
from railpad_sim.solve.backends import fast
from railpad_sim.solve.bathe import BatheStepper
from railpad_sim.solve.linear import linearise
from railpad_sim.solve.loads import Harmonic, HarmonicPointLoad, PointLoad
from railpad_sim.solve.static import solve_static
from railpad_sim.solve.stepper import make_stepper
from railpad_sim.solve.system import DynamicSystem

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MODEL = TrackModel()
TOL = 1e-10
needs_jit = pytest.mark.skipif(not fast.AVAILABLE,
                               reason=f"compiled stepper unavailable: {fast.REASON}")


def rel(x, ref):
    """max |x - ref| / max |ref|."""
    x, ref = np.asarray(x), np.asarray(ref)
    assert x.shape == ref.shape, (x.shape, ref.shape)
    return float(np.max(np.abs(x - ref)) / np.max(np.abs(ref)))


def assert_same_state(c, p, tol=TOL):
    for name in ("u", "v", "a"):
        assert rel(getattr(c, name), getattr(p, name)) < tol, name
    assert (c.n_steps, c.n_solves, c.n_factorizations) == (p.n_steps, p.n_solves,
                                                           p.n_factorizations)
    assert c.t_s == p.t_s


def pair(system, dt, force, **kw):
    return (fast.CompiledBatheStepper(system, dt, force, **kw),
            BatheStepper(system, dt, force, **kw))


@pytest.fixture(scope="module")
def tracks():
    return {p: linearise(MODEL, solve_static(MODEL, p)) for p in (0.0, 100e3)}


@needs_jit
@pytest.mark.parametrize("load_N", [0.0, 100e3])
@pytest.mark.parametrize("f0", [150.0, 500.0])
def test_one_case_matches_plain_stepper(tracks, load_N, f0):
    lin = tracks[load_N]
    n, dof = lin.system.n_dofs, lin.load_dof
    c, p = pair(lin.system, 1.0 / (40 * f0), HarmonicPointLoad(n, dof, 20e3, f0))
    yc, yp = c.advance(2000, record_dofs=dof), p.advance(2000, record_dofs=dof)
    assert yc.shape == (2000,)
    assert rel(yc, yp) < TOL
    assert_same_state(c, p)
    # several dofs, and single steps
    dofs = [dof - 2, dof, dof + 5]
    yc, yp = c.advance(7, record_dofs=dofs), p.advance(7, record_dofs=dofs)
    assert yc.shape == (7, 3) and rel(yc, yp) < TOL
    c.step()
    p.step()
    assert c.advance(3) is None and p.advance(3) is None
    assert_same_state(c, p)


@needs_jit
@pytest.mark.parametrize("load_N", [0.0, 100e3])
def test_batched_cases_match_plain_stepper(tracks, load_N):
    lin = tracks[load_N]
    n, dof = lin.system.n_dofs, lin.load_dof
    amp, freq = np.array([1e3, 5e3, 20e3]), np.array([80.0, 218.0, 600.0])
    c, p = pair(lin.system, 2.5e-5, HarmonicPointLoad(n, dof, amp, freq))
    assert c.u.shape == (n, 3)
    yc, yp = c.advance(2000, record_dofs=dof), p.advance(2000, record_dofs=dof)
    assert yc.shape == (2000, 3)
    for k in range(3):   # each column on its own scale
        assert rel(yc[:, k], yp[:, k]) < TOL
    assert_same_state(c, p)
    yc, yp = c.advance(5, record_dofs=np.array([dof, dof + 1])), p.advance(
        5, record_dofs=np.array([dof, dof + 1]))
    assert yc.shape == (5, 2, 3) and rel(yc, yp) < TOL


@needs_jit
def test_batched_equals_one_case_each(tracks):
    # more columns than one block of the kernel, not a multiple of it
    lin = tracks[0.0]
    n, dof = lin.system.n_dofs, lin.load_dof
    freq = np.linspace(50.0, 700.0, fast.MB + 3)
    many = fast.CompiledBatheStepper(lin.system, 2.5e-5,
                                     HarmonicPointLoad(n, dof, np.ones(freq.size), freq))
    ym = many.advance(300, record_dofs=dof)
    for k in (0, fast.MB - 1, fast.MB + 2):
        one = fast.CompiledBatheStepper(lin.system, 2.5e-5, HarmonicPointLoad(n, dof, 1.0,
                                                                              freq[k]))
        assert rel(ym[:, k], one.advance(300, record_dofs=dof)) < 1e-12


@needs_jit
@pytest.mark.parametrize("batched", [False, True])
def test_force_swap_mid_run_and_reset(tracks, batched):
    lin = tracks[100e3]
    n, dof = lin.system.n_dofs, lin.load_dof
    dt = 2.5e-5
    amp = np.array([2e3, 8e3]) if batched else 2e3
    freq = np.array([120.0, 350.0]) if batched else 120.0
    c, p = pair(lin.system, dt, HarmonicPointLoad(n, dof, amp, freq))
    yc, yp = c.advance(1000, record_dofs=dof), p.advance(1000, record_dofs=dof)
    # the simulation's way of changing the harmonic part: new load from now, consistent a
    for st in (c, p):
        st.force = HarmonicPointLoad(n, dof, 3 * np.asarray(amp), 2.5 * np.asarray(freq),
                                     t_start_s=st.t_s)
        st.a = st.consistent_acceleration(st.force(st.t_s))
    yc2, yp2 = c.advance(1000, record_dofs=dof), p.advance(1000, record_dofs=dof)
    assert rel(yc2, yp2) < TOL and rel(yc, yp) < TOL
    assert not np.allclose(yc2[-200:], yc[-200:])    # the new load did take effect
    assert_same_state(c, p)
    # the load object is read at every advance: its attributes may be changed in place too
    for st in (c, p):
        st.force.amplitude_N = 0.5 * np.asarray(st.force.amplitude_N)
    assert rel(c.advance(200, record_dofs=dof), p.advance(200, record_dofs=dof)) < TOL
    # reset to a given state and time
    u0, v0 = 0.5 * p.u, -0.2 * p.v
    for st in (c, p):
        st.reset(u0, v0, t0_s=0.125)
    assert c.t_s == p.t_s == 0.125 and c.n_steps == 0
    assert rel(c.advance(1000, record_dofs=dof), p.advance(1000, record_dofs=dof)) < TOL
    assert_same_state(c, p)
    for st in (c, p):
        st.reset()
    assert np.all(c.u == 0) and c.t_s == 0.0
    assert rel(c.advance(500, record_dofs=dof), p.advance(500, record_dofs=dof)) < TOL


@needs_jit
def test_initial_state_start_time_and_gamma(tracks):
    lin = tracks[0.0]
    n, dof = lin.system.n_dofs, lin.load_dof
    rng = np.random.default_rng(1)
    u0, v0 = 1e-6 * rng.standard_normal(n), 1e-4 * rng.standard_normal(n)
    force = HarmonicPointLoad(n, dof, 5e3, 300.0, t_start_s=0.01)
    c, p = pair(lin.system, 3e-5, force, u0=u0, v0=v0, t0_s=0.0375, gamma=0.45)
    assert rel(c.a, p.a) < 1e-14
    everything = slice(None)
    assert rel(c.advance(1500, record_dofs=everything),
               p.advance(1500, record_dofs=everything)) < TOL
    assert_same_state(c, p)


@needs_jit
def test_small_and_narrow_band_system():
    # one mass-spring-damper (half-bandwidth 0, padded inside the kernel), then three dofs
    sys1 = DynamicSystem.with_diagonal_damping(np.array([[2.0]]), np.array([[800.0]]),
                                               np.array([4.0]))
    c, p = pair(sys1, 2e-3, HarmonicPointLoad(1, 0, 3.0, 2.0), u0=[1e-3])
    assert rel(c.advance(400, record_dofs=0), p.advance(400, record_dofs=0)) < TOL
    ab = np.array([[2.0, 2.0, 2.0], [0.5, 0.5, 0.0]])
    sys3 = DynamicSystem.with_diagonal_damping(ab, 100.0 * ab, np.array([0.0, 1.0, 0.0]))
    c, p = pair(sys3, 1e-2, HarmonicPointLoad(3, 2, [1.0, 2.0], [0.5, 1.5]))
    assert rel(c.advance(300, record_dofs=[0, 2]), p.advance(300, record_dofs=[0, 2])) < TOL


@needs_jit
def test_the_state_is_handed_out_as_new_arrays(tracks):
    lin = tracks[0.0]
    n, dof = lin.system.n_dofs, lin.load_dof
    c, p = pair(lin.system, 2.5e-5, HarmonicPointLoad(n, dof, 1e3, 200.0))
    c.advance(100)
    p.advance(100)
    u_before = c.u
    kept = u_before.copy()
    c.advance(10)
    p.advance(10)
    assert np.array_equal(u_before, kept)     # an old reference does not change under us
    for st in (c, p):                         # ...and editing the current state is honoured
        st.v[dof] += 1e-3
    assert rel(c.advance(100, record_dofs=dof), p.advance(100, record_dofs=dof)) < TOL


@needs_jit
def test_rejects_what_it_cannot_run(tracks):
    lin = tracks[0.0]
    n, dof = lin.system.n_dofs, lin.load_dof
    with pytest.raises(TypeError):
        fast.CompiledBatheStepper(lin.system, 1e-4, PointLoad(n, dof, Harmonic(1.0, 100.0)))
    st = fast.CompiledBatheStepper(lin.system, 1e-4, HarmonicPointLoad(n, dof, 1.0, 100.0))
    with pytest.raises(TypeError):
        st.force = PointLoad(n, dof, Harmonic(1.0, 100.0))
    with pytest.raises(ValueError):    # two cases for a one-case state
        st.force = HarmonicPointLoad(n, dof, [1.0, 2.0], [100.0, 200.0])
    with pytest.raises(ValueError):
        st.force = HarmonicPointLoad(n, n, 1.0, 100.0)
    with pytest.raises(ValueError):
        fast.CompiledBatheStepper(lin.system, 0.0, HarmonicPointLoad(n, dof, 1.0, 100.0))
    wide = DynamicSystem.with_diagonal_damping(np.ones((5, 8)), np.ones((5, 8)), np.zeros(8))
    assert "half-bandwidth 4" in fast.unsupported_reason(wide, HarmonicPointLoad(8, 0, 1.0, 1.0))


@needs_jit
def test_make_stepper_picks_the_compiled_one_for_harmonic_loads(tracks):
    lin = tracks[0.0]
    n, dof = lin.system.n_dofs, lin.load_dof
    st = make_stepper(lin.system, 1e-4, HarmonicPointLoad(n, dof, 1.0, 100.0), t0_s=0.5)
    assert isinstance(st, fast.CompiledBatheStepper) and st.t_s == 0.5
    # a load neither compiled stepper evaluates (a PointLoad of a Harmonic goes to compiled.py)
    plain = make_stepper(lin.system, 1e-4, PointLoad(n, dof, lambda t: np.sin(100.0 * t)))
    assert type(plain) is BatheStepper
    assert fast.warmup() >= 0.0 and fast.COMPILE_SECONDS == fast.warmup()


def test_without_jit_make_stepper_warns_once_and_uses_the_plain_stepper():
    code = """
import warnings
import numpy as np
from railpad_sim.solve.backends import fast
from railpad_sim.solve.system import DynamicSystem
from railpad_sim.solve.loads import HarmonicPointLoad
from railpad_sim.solve.stepper import make_stepper
assert not fast.AVAILABLE, fast.REASON
ab = np.array([[2.0, 2.0], [0.5, 0.0]])
system = DynamicSystem.with_diagonal_damping(ab, 10 * ab, np.ones(2))
warnings.simplefilter("always")
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    kinds = [type(make_stepper(system, 1e-3, HarmonicPointLoad(2, 0, 1.0, 5.0))).__name__
             for _ in range(2)]
msgs = [str(w.message) for w in caught if "compiled stepper unavailable" in str(w.message)]
print(kinds, len(msgs), msgs)
assert kinds == ["BatheStepper", "BatheStepper"], kinds
assert len(msgs) == 1, msgs
assert "RAILPAD_SIM_NO_JIT" in msgs[0] and "using the plain stepper" in msgs[0]
from railpad_sim.solve import streaming
from railpad_sim.solve.steady import SettlingCriteria
assert not streaming.COMPILED and streaming.warmup() is None, streaming.REASON
est = streaming.PointEstimator(100.0, 1.0, 2.5e-5, 0, SettlingCriteria(), compiled=True)
assert not est.compiled
steps = np.arange(1, 4001)
assert est.add(steps, np.sin(2 * np.pi * 100.0 * 2.5e-5 * steps)).settled
"""
    path = [ROOT] + ([os.environ["PYTHONPATH"]] if os.environ.get("PYTHONPATH") else [])
    env = dict(os.environ, RAILPAD_SIM_NO_JIT="1", PYTHONPATH=os.pathsep.join(path))
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
