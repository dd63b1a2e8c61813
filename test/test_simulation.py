"""TrackSimulation: load-command transitions, exactly as documented (ROS-free)."""
import numpy as np
import pytest

from railpad_sim.errors import LoadRejected
from railpad_sim.model.track import Geometry
from railpad_sim.solve.track_config import TrackConfig
from railpad_sim.sweep.simulation import LoadCommand, TrackSimulation

DT = 2.5e-5


@pytest.fixture
def sim():
    return TrackSimulation(TrackConfig(geometry=Geometry(bays=40)), DT)


def test_harmonic_change_keeps_the_factors(sim):
    sim.apply(LoadCommand(50e3, 100.0, 200.0))
    n = sim.n_refactorizations
    sim.advance(100)
    stepper = sim.stepper
    assert sim.apply(LoadCommand(50e3, 300.0, 350.0)) is False
    assert sim.stepper is stepper and sim.n_refactorizations == n
    assert sim.load_start_step == sim.step == 100


def test_new_static_load_relinearises_and_keeps_the_rail_state(sim):
    sim.apply(LoadCommand(0.0, 500.0, 150.0))
    sim.advance(333)
    before = sim.node_displacement_m()
    v_before = sim.model.node_displacements_m(sim.stepper.v)
    assert sim.apply(LoadCommand(80e3, 500.0, 150.0)) is True
    # total displacement and velocity carry over unchanged
    np.testing.assert_allclose(sim.node_displacement_m(), before, rtol=0, atol=1e-15)
    np.testing.assert_allclose(sim.model.node_displacements_m(sim.stepper.v), v_before, atol=1e-15)
    assert sim.linear.static.static_load_N == 80e3
    # ... and the track rings down to the new static equilibrium
    sim.apply(LoadCommand(80e3, 0.0, 0.0))
    y = sim.advance(40000)
    assert y[-1] == pytest.approx(sim.linear.static.u_m[sim.linear.load_dof], rel=1e-6)


@pytest.mark.parametrize("bad", [
    LoadCommand(float("nan"), 0, 0), LoadCommand(0, float("inf"), 10), LoadCommand(0, 1, -1),
    LoadCommand(0, 1, 1.0 / (10 * DT)), LoadCommand(-1e6, 0, 0)])
def test_rejected_command_changes_nothing(sim, bad):
    good = LoadCommand(20e3, 10.0, 100.0)
    sim.apply(good)
    sim.advance(10)
    u, stepper = sim.stepper.u.copy(), sim.stepper
    with pytest.raises(LoadRejected, match="is not allowed"):
        sim.apply(bad)
    assert sim.command == good and sim.stepper is stepper
    np.testing.assert_array_equal(sim.stepper.u, u)


def test_reset_and_exact_time(sim):
    sim.apply(LoadCommand(30e3, 100.0, 100.0))
    sim.advance(1234)
    assert sim.t_s == 1234 * DT and sim.step == 1234
    sim.reset()
    assert sim.step == 0 and sim.t_s == 0.0
    np.testing.assert_allclose(sim.node_displacement_m(),
                               sim.model.node_displacements_m(sim.linear.static.u_m))
    np.testing.assert_allclose(sim.pad_force_N(), sim.linear.static.preload_N)


@pytest.mark.parametrize("compiled", [True, False])
def test_restart_from_rest_makes_a_command_independent_of_history(compiled, monkeypatch):
    """With restart_from_rest the samples under a command are those of a track that starts at
    rest under it, whatever ran before: the same P0 (factors kept) or another (refactored)."""
    if not compiled:
        monkeypatch.setattr("railpad_sim.solve.backends.fast.AVAILABLE", False)
        monkeypatch.setattr("railpad_sim.solve.backends.fast.REASON", "disabled by this test")
        monkeypatch.setattr("railpad_sim.solve.backends.jit._warned", {"disabled by this test"})
    cfg = TrackConfig(geometry=Geometry(bays=40))
    target = LoadCommand(60e3, 1.0, 230.0)
    fresh = TrackSimulation(cfg, DT, restart_from_rest=True)
    fresh.apply(target)
    reference = fresh.advance(3000) - fresh.linear.static.u_m[fresh.linear.load_dof]
    for before in (LoadCommand(60e3, 500.0, 170.0), LoadCommand(0.0, 500.0, 170.0)):
        sim = TrackSimulation(cfg, DT, restart_from_rest=True)
        sim.apply(before)
        sim.advance(777)
        sim.apply(target)
        assert sim.load_start_step == 777
        y = sim.advance(3000) - sim.linear.static.u_m[sim.linear.load_dof]
        np.testing.assert_allclose(y, reference, rtol=0, atol=1e-9 * np.abs(reference).max())
        assert (type(sim.stepper).__name__ == "CompiledBatheStepper") == compiled
    # without it the previous motion carries over and shows in the response
    sim = TrackSimulation(cfg, DT)
    sim.apply(LoadCommand(60e3, 500.0, 170.0))
    sim.advance(777)
    sim.apply(target)
    y = sim.advance(3000) - sim.linear.static.u_m[sim.linear.load_dof]
    assert np.abs(y - reference).max() > 10 * np.abs(reference).max()


def test_restart_from_rest_starts_at_the_static_equilibrium():
    sim = TrackSimulation(TrackConfig(geometry=Geometry(bays=40)), DT, restart_from_rest=True)
    sim.apply(LoadCommand(0.0, 1000.0, 300.0))
    sim.advance(500)
    sim.apply(LoadCommand(40e3, 0.0, 0.0))
    np.testing.assert_array_equal(sim.stepper.u, 0.0)
    np.testing.assert_array_equal(sim.stepper.v, 0.0)
    y = sim.advance(200)
    np.testing.assert_allclose(y, sim.linear.static.u_m[sim.linear.load_dof], rtol=1e-12)
    np.testing.assert_allclose(sim.pad_force_N(), sim.linear.static.preload_N, rtol=1e-12)


@pytest.mark.parametrize("cmd, field", [
    (LoadCommand(0.0, 1.0, 5e-324), "frequency_Hz"),      # 1 / (f dt) overflowed to a crash
    (LoadCommand(0.0, 1.0, 1e-3), "frequency_Hz"),        # 4e7 steps per period
    (LoadCommand(0.0, 1e308, 100.0), "amplitude_N"),      # every later sample NaN
    (LoadCommand(1e308, 1.0, 100.0), "static_load_N"),
    (LoadCommand(0.0, True, 100.0), "amplitude_N"),
])
def test_out_of_range_commands_are_rejected_with_their_range(sim, cmd, field):
    from railpad_sim.sweep.simulation import check_command
    reason = check_command(cmd, DT, 20)
    assert reason is not None and reason.startswith(f"{field} = ") and "not allowed" in reason
    before = sim.command
    with pytest.raises(LoadRejected, match=field):
        sim.apply(cmd)
    assert sim.command == before and np.all(np.isfinite(sim.advance(10)))


def test_the_frequency_limits_follow_the_step():
    from railpad_sim.sweep.simulation import (
        MAX_STEPS_PER_PERIOD,
        check_command,
        frequency_limits_Hz,
    )
    low, high = frequency_limits_Hz(DT, 20)
    assert high == pytest.approx(2000.0) and low == pytest.approx(1 / (MAX_STEPS_PER_PERIOD * DT))
    assert check_command(LoadCommand(0.0, 1.0, low * 1.01), DT, 20) is None
    assert check_command(LoadCommand(0.0, 1.0, 0.0), DT, 20) is None


def test_warm_up_compiles_the_models_kernel_and_changes_nothing():
    """``warm_up`` (track_node's start-up, before "ready") runs the kernel of this very model on
    a throwaway simulation: afterwards the stepper's kernel is compiled for its band shape (the
    absorbing ends' banded damping: a fused kernel of its own) and this simulation steps on
    bit for bit as a twin that was never warmed up."""
    import dataclasses
    cfg = TrackConfig(geometry=Geometry(bays=40, ends="absorbing"))
    cmd = LoadCommand(20e3, 1.0, 300.0)
    x = np.array([0.0, 0.6, 3.0])
    sims = []
    for warm in (True, False):
        sim = TrackSimulation(cfg, DT, command=cmd, restart_from_rest=True)
        sim.record_at(x)
        if warm:
            sim.warm_up()
            assert sim.step == 0 and sim.command == cmd
            np.testing.assert_array_equal(sim.stepper.u, 0.0)
            kernel = getattr(sim.stepper, "_advance", None)    # the compiled kernel
            if kernel is not None:
                assert kernel.signatures, type(sim.stepper).__name__
        sim.advance(150)
        sims.append(sim)
    warm, cold = sims
    assert warm.step == cold.step == 150
    y, y_cold = warm.advance(200), cold.advance(200)
    np.testing.assert_array_equal(y, y_cold)
    np.testing.assert_array_equal(warm.transfer_m, cold.transfer_m)
    # mid-run too: the state, the command and the recording stay
    warm.apply(dataclasses.replace(cmd, frequency_Hz=250.0))
    u, v = warm.stepper.u.copy(), warm.stepper.v.copy()
    warm.warm_up()
    np.testing.assert_array_equal(warm.stepper.u, u)
    np.testing.assert_array_equal(warm.stepper.v, v)
    assert warm.step == 350 and warm.command.frequency_Hz == 250.0
    assert warm.transfer_x_m.tolist() == x.tolist()
