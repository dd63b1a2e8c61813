"""track_node's stepping (railpad_sim.sweep.track_runner) against a fake clock and no DDS:
pacing, holds, the settle watch, a failed step, the command inbox, wheel passes and the rate
warning. The fake clock moves only when a test moves it, or by a fixed cost per step taken."""
from types import SimpleNamespace

import numpy as np
import pytest

from railpad_sim.errors import LoadRejected
from railpad_sim.io.wire.wheels import WheelCommand
from railpad_sim.solve.bathe import StepConvergenceError
from railpad_sim.sweep import track_runner as tr
from railpad_sim.sweep.simulation import LoadCommand
from railpad_sim.sweep.track_pacing import RATE_WARN_EVERY_S, RateWarning, paced_steps
from railpad_sim.sweep.track_settings import ALL_GROUPS
from railpad_sim.sweep.track_status import ERROR as LEVEL_ERROR

DT = 2.5e-5


class FakeClock:
    def __init__(self):
        self.t = 100.0

    def monotonic(self):
        return self.t

    def perf_counter(self):
        return self.t


class FakeSim:
    """What the runner uses of a TrackSimulation; a sample is its step number; each step costs
    ``cost`` s of the fake clock."""

    def __init__(self, clock, cost=1e-6):
        self.clock, self.cost, self.dt_s = clock, cost, DT
        self.step = self.load_start_step = 0
        self.command = LoadCommand(0.0, 0.0, 0.0)
        self.transfer_x_m = np.empty(0)
        self.pads = self.stepper = self.model = None
        self.restart_from_rest = False
        self.config = SimpleNamespace(pad_dynamics=SimpleNamespace(dynamic_model="linearised"))
        self.fail_at: int | None = None
        self.on_advance = None          # called after each stepper call

    @property
    def t_s(self):
        return self.step * DT

    def advance(self, k):
        if self.fail_at is not None and self.step + k >= self.fail_at:
            raise StepConvergenceError(self.fail_at, self.fail_at * DT, 0, 1.0, 1, 1e-12)
        y = np.arange(self.step + 1, self.step + k + 1, dtype=float)
        self.step += k
        self.clock.t += k * self.cost
        if self.on_advance is not None:
            self.on_advance(self)
        return y

    def apply(self, cmd):
        if cmd.frequency_Hz < 0:
            raise LoadRejected(f"frequency_Hz = {cmd.frequency_Hz!r} is not allowed: >= 0")
        self.command, self.load_start_step = cmd, self.step
        return False

    def reset(self):
        self.step = self.load_start_step = 0

    def node_displacement_m(self):
        return np.zeros(3)

    def pad_force_N(self):
        return np.zeros(2)


class Port:
    """Records what the runner does."""

    def __init__(self):
        self.batches, self.wheel, self.clocks, self.n_arrays = [], [], [], 0
        self.statuses, self.factors, self.logs, self.mirrored = [], [], [], []

    def samples(self, b):
        self.batches.append(b)

    def transfer(self, b):
        raise AssertionError("no transfer positions here")

    def wheel_samples(self, b):
        self.wheel.append(b)

    def clock(self, step, dt_s):
        self.clocks.append(step)

    def arrays(self, d, f):
        self.n_arrays += 1

    def health(self, st):
        self.statuses.append(st)

    def real_time_factor(self, achieved):
        self.factors.append(achieved)

    def log(self, severity, text):
        self.logs.append((severity, text))

    def load_in_force(self, cmd):
        self.mirrored.append(cmd)

    def logged(self, text, severity=None):
        return [t for s, t in self.logs if text in t and severity in (None, s)]

    def steps(self):
        return np.concatenate([b.steps for b in self.batches]) if self.batches else np.zeros(0)


def flat(**values):
    out = {}
    for g in ALL_GROUPS:
        out.update(g().to_flat())
    out.update({k.replace("__", "."): v for k, v in values.items()})
    return out


def runner(sim=None, clock=None, **values):
    clock = clock or FakeClock()
    sim = sim or FakeSim(clock)
    port = Port()
    return tr.TrackRunner(sim, flat(**values), port, clock=clock), sim, clock, port


# -- pacing ------------------------------------------------------------------------------------
def test_paced_steps_follow_the_anchor_and_run_flat_out_far_behind():
    assert paced_steps(1.0, 0.5, DT, 0, 0, 1e9, 0.05) == (20000, False)
    assert paced_steps(1.0, 0.5, DT, 100, 20000, 1e9, 0.05) == (100, False)
    assert paced_steps(0.2, 0.5, DT, 0, 0, 2000.0, 0.05) == (100, False)   # the speed caps it
    assert paced_steps(10.0, 1.0, DT, 0, 0, 2000.0, 0.05) == (100, True)   # > 50 chunks behind


@pytest.mark.parametrize("rtf", [0.5, 2.0])
def test_pacing_takes_the_steps_of_the_elapsed_fake_time(rtf):
    run, sim, clock, port = runner(real_time_factor=rtf)
    t0 = clock.t
    for k in range(1, 41):
        clock.t = t0 + 0.05 * k
        run.tick()
    # after the speed estimate has caught up, simulated time is rtf x the wall time exactly
    assert sim.step == int(round(40 * 0.05 * rtf / DT))
    assert np.array_equal(port.steps(), np.arange(1, sim.step + 1))     # gap-free


def test_paused_time_and_held_time_are_not_caught_up():
    run, sim, clock, port = runner(real_time_factor=1.0)
    for _ in range(20):
        clock.t += 0.05
        run.tick()
    assert run.pause().startswith("paused at step")
    stood = sim.step
    clock.t += 30.0
    run.tick()
    assert sim.step == stood
    run.resume()
    t0 = clock.t
    for k in range(1, 21):
        clock.t = t0 + 0.05 * k
        run.tick()
    # 1 s of wall time after the resume: 1 s of steps, not the 31 s since the pause
    assert sim.step - stood == int(round(1.0 / DT))


def test_step_service_takes_its_steps_while_paused():
    run, sim, clock, port = runner(real_time_factor=0.0, step__count=50)
    assert run.step() == (False, "step is only allowed while paused")
    run.pause()
    ok, text = run.step()
    assert ok and "stepping 50" in text
    clock.t += 0.05
    run.tick()
    assert sim.step == 50 and run.steps_requested == 0 and port.clocks[-1] == 50


def test_publishing_follows_the_wall_rates():
    run, sim, clock, port = runner(real_time_factor=1.0, publish__clock_rate_Hz=100.0,
                                   publish__array_rate_Hz=20.0, chunk_period_s=0.001)
    t0 = clock.t
    while clock.t < t0 + 1.0 - 1e-9:
        clock.t += 0.001
        run.tick()
    assert 95 <= len(port.clocks) <= 101 and 19 <= port.n_arrays <= 21
    run.pause()             # forced: both at once
    assert port.clocks[-1] == sim.step


# -- the rate warning --------------------------------------------------------------------------
def test_rate_warning_comes_once_then_only_on_a_material_change():
    w = RateWarning()
    assert "cannot reach real_time_factor 1" in w.check(1.0, 0.4, 0.0)
    assert w.check(1.0, 0.5, 10.0) == "" and w.check(1.0, 0.3, 20.0) == ""
    assert w.check(1.0, 0.1, 30.0) == ""                      # moved, but too soon
    assert w.check(1.0, 0.1, RATE_WARN_EVERY_S + 1.0) != ""   # moved 4x, later
    assert w.check(1.0, 0.12, 2 * RATE_WARN_EVERY_S) == ""    # not moved
    assert w.check(2.0, 0.12, 2 * RATE_WARN_EVERY_S) != ""    # a new wanted factor: at once
    assert w.check(2.0, 1.99, 3 * RATE_WARN_EVERY_S) == ""    # reached


def test_a_node_that_cannot_keep_up_warns_once():
    clock = FakeClock()
    sim = FakeSim(clock, cost=1e-4)         # 0.25 x real time at most
    run, _, _, port = runner(sim, clock, real_time_factor=1.0)
    for _ in range(200):                    # 200 status windows of 1 s
        for _ in range(20):
            clock.t += 0.05
            run.tick()
        run.status_window()
    assert len(port.logged("cannot reach real_time_factor 1", tr.WARN)) == 1
    assert 0.1 < port.factors[-1] < 0.5


# -- load commands -----------------------------------------------------------------------------
def test_the_last_command_wins_and_the_others_count_as_superseded():
    run, sim, clock, port = runner(real_time_factor=0.0)
    a, b, c = (LoadCommand(0.0, 1.0, f) for f in (100.0, 200.0, 300.0))
    for cmd in (a, b, c):
        run.command_arrived(cmd)
    assert run.apply_waiting()
    assert sim.command == c and port.mirrored == [c]
    assert run.inbox.counts(clock.t)["commands_superseded"] == 2
    # a rejected last one: the one before it takes effect, the rejection is a warning
    run.command_arrived(a)
    run.command_arrived(LoadCommand(0.0, 1.0, -5.0))
    run.apply_waiting()
    assert sim.command == a
    assert port.logged("load command rejected, previous load stays: frequency_Hz", tr.WARN)
    assert not port.logged("rejected", tr.ERROR)


def test_a_command_takes_effect_mid_chunk_and_cuts_the_batch():
    run, sim, clock, port = runner(real_time_factor=0.0, publish__samples_per_message=100000)
    cmd = LoadCommand(0.0, 1.0, 150.0)

    def send_once(s):
        if s.step >= 1000 and not port.mirrored and not run.inbox:
            run.command_arrived(cmd)
    sim.on_advance = send_once
    clock.t += 0.05
    run.tick()
    before = [b for b in port.batches if b.command != cmd]
    after = [b for b in port.batches if b.command == cmd]
    assert before and after
    switch = after[0].load_start_step
    assert 1000 <= switch <= 1000 + tr.PIECE_STEPS
    assert before[-1].steps[-1] == switch and after[0].steps[0] == switch + 1
    assert np.array_equal(port.steps(), np.arange(1, sim.step + 1))


def test_a_flood_is_counted_and_logged_at_most_every_few_seconds():
    run, sim, clock, port = runner(real_time_factor=0.0)
    for k in range(300):
        clock.t += 0.001
        run.command_arrived(LoadCommand(0.0, 1.0, 100.0 + k))
    run.apply_waiting()
    counts = run.inbox.counts(clock.t)
    assert counts["command_floods"] == 1 and counts["command_flood_now"]
    assert counts["commands_superseded"] == 299
    run.commands_lost(7)
    run.apply_waiting()             # within the report interval: not again
    assert len(port.logged("load_command flood:", tr.WARN)) == 1
    clock.t += 10.0
    run.status_window()
    assert len(port.logged("load_command flood:", tr.WARN)) == 2
    assert "7 lost by the middleware" in port.logged("load_command flood:")[-1]
    assert run.inbox.counts(clock.t)["commands_lost"] == 7


# -- a failed step -----------------------------------------------------------------------------
def test_a_failed_step_pauses_until_a_command_restarts_from_rest():
    run, sim, clock, port = runner(real_time_factor=0.0, command__restart_from_rest=True)
    sim.fail_at = 1500
    clock.t += 0.05
    run.tick()
    assert run.paused and run.failed and sim.step < 1500
    assert port.logged("did not converge", tr.ERROR)
    stood = sim.step
    clock.t += 0.05
    run.tick()
    assert sim.step == stood            # paused: nothing past the failure
    run.status_window()
    assert port.statuses[-1].level == LEVEL_ERROR
    sim.fail_at = None
    run.command_arrived(LoadCommand(0.0, 1.0, 100.0))
    run.apply_waiting()
    assert not run.paused and not run.failed
    assert port.logged("stepping resumed after the failed step")
    clock.t += 0.05
    run.tick()
    assert sim.step > stood


# -- the settle watch and holds (a real simulation) ---------------------------------------------
@pytest.fixture(scope="module")
def settle_case():
    from railpad_sim.io.config import load_track_config
    from railpad_sim.solve.linear import linearise
    from railpad_sim.solve.static import solve_static
    from railpad_sim.solve.steady import SettlingCriteria, batched_steady_state
    model = load_track_config().model()
    cmd = LoadCommand(50e3, 1.0, 400.0)
    (core,) = batched_steady_state(linearise(model, solve_static(model, cmd.static_load_N)),
                                   [cmd.frequency_Hz], DT, SettlingCriteria(tolerance=1e-5))
    return cmd, int(np.rint(core.periods / (cmd.frequency_Hz * DT)))


def real_runner(**values):
    from railpad_sim.io.config import default_config_path, load_section
    from railpad_sim.sweep import track_changes
    f = flat(**values)
    f.update({k: v for k, v in load_section(default_config_path(), "track_node").items()
              if k.startswith(("track.", "rail.", "pad.", "sleeper.", "ballast."))})
    f.update(flat(**values))
    clock = FakeClock()
    sim = track_changes.build(f)
    advance = sim.advance

    def timed(k):
        clock.t += k * 1e-6
        return advance(k)
    sim.advance = timed
    port = Port()
    return tr.TrackRunner(sim, f, port, clock=clock), sim, clock, port


def test_the_settle_watch_ends_the_batch_where_the_point_settles(settle_case):
    cmd, after = settle_case
    run, sim, clock, port = real_runner(real_time_factor=0.0, command__restart_from_rest=True,
                                        publish__samples_per_message=100000,
                                        publish__end_batch_when_settled=True,
                                        settling__tolerance=1e-5)
    run.command_arrived(cmd)
    run.apply_waiting()
    while sim.step < after + 500:
        clock.t += 0.05
        run.tick()
    under = [b for b in port.batches if b.command == cmd]
    ends = [b.steps[-1] for b in under]
    decided = under[0].load_start_step + after
    assert decided <= next(e for e in ends if e >= decided) < decided + tr.WATCH_PIECE_STEPS


def test_a_hold_starts_where_the_point_settles_and_ends_by_time_or_command(settle_case):
    cmd, after = settle_case
    run, sim, clock, port = real_runner(real_time_factor=0.0, command__restart_from_rest=True,
                                        publish__samples_per_message=100000,
                                        command__hold_when_settled_s=4.0,
                                        settling__tolerance=1e-5)
    run.command_arrived(cmd)
    run.apply_waiting()
    start = sim.step
    for _ in range(1000):
        if run.holding:
            break
        clock.t += 0.05
        run.tick()
    held_at = sim.step
    assert start + after <= held_at < start + after + tr.WATCH_PIECE_STEPS
    for _ in range(70):                 # 3.5 s: held, simulated time stands
        clock.t += 0.05
        run.tick()
    assert sim.step == held_at and port.clocks[-1] == held_at
    clock.t += 0.6                      # the hold is over: stepping goes on
    run.tick()
    assert sim.step > held_at and not run.holding
    # the next command watches afresh; a command during its hold ends that at once, from the
    # next step (gap-free)
    run.command_arrived(LoadCommand(0.0, 1.0, 450.0))
    run.apply_waiting()
    for _ in range(1000):
        if run.holding:
            break
        clock.t += 0.05
        run.tick()
    assert run.holding, "the second point never held"
    held_at = sim.step
    third = LoadCommand(0.0, 1.0, 610.0)
    run.command_arrived(third)
    run.apply_waiting()                  # the node's guard condition: steps at once
    assert sim.step > held_at and sim.load_start_step == held_at
    got = [b for b in port.batches if b.command == third]
    assert got[0].steps[0] == held_at + 1


# -- wheel passes ------------------------------------------------------------------------------
class FakePass:
    """What the runner uses of a PassSession: ``n_steps`` steps, then finished."""

    made: list = []

    def __init__(self, config, dt_s, params, cmd, pass_id):
        if cmd.speed_m_s <= 0:
            raise LoadRejected(f"speed_m_s = {cmd.speed_m_s!r} is not allowed: > 0")
        self.command, self.pass_id, self.dt_s = cmd, pass_id, dt_s
        self.step, self.n_steps, self.state, self.pending = 0, 3000, "running", 0
        self.spec = SimpleNamespace(wheels=SimpleNamespace(n_wheels=1, start_m=0.0),
                                    pad_model="linearised")
        self.engine = SimpleNamespace(end_m=10.0)
        self.end_reason = ""
        FakePass.made.append(self)

    @property
    def running(self):
        return self.state == "running"

    @property
    def t_s(self):
        return self.step * self.dt_s

    def advance(self, n):
        n = min(n, self.n_steps - self.step)
        self.step += n
        self.pending += n
        if self.step == self.n_steps:
            self.state, self.end_reason = "finished", "the end"
        return n

    def take_batch(self):
        if not self.pending and self.running:
            return None
        b, self.pending = (self.pass_id, self.pending, not self.running), 0
        return b

    def abort(self, reason):
        if self.running:
            self.state, self.end_reason = "aborted", reason

    def fail(self, reason):
        self.state = "failed"

    def node_displacement_m(self):
        return np.zeros(3)

    def pad_force_N(self):
        return np.zeros(2)

    def status_values(self):
        return [("wheel_pass", self.state), ("wheel_pass_id", self.pass_id)]

    def describe_end(self):
        return f"wheel pass {self.pass_id} {self.state} after {self.step} steps"


def test_the_first_wheel_pass_waits_for_its_compile_in_the_background(monkeypatch):
    monkeypatch.setattr(tr, "PassSession", FakePass)
    clock = FakeClock()
    sim = FakeSim(clock)
    port = Port()
    jobs, compiled, woken = [], [], []
    run = tr.TrackRunner(sim, flat(real_time_factor=0.0), port, clock=clock,
                         wake=lambda: woken.append(1),
                         warm_pass=lambda s, p: compiled.append(s),
                         background=jobs.append)
    clock.t += 0.05
    run.tick()
    fixed = sim.step
    run.wheel_command(WheelCommand(80e3, -1.0))           # rejected: a warning, no compile
    assert port.logged("wheel command rejected: speed_m_s", tr.WARN) and not jobs
    run.wheel_command(WheelCommand(80e3, 30.0))
    assert len(jobs) == 1 and not compiled and run.holding
    assert port.logged("waits for the wheel-pass kernels")
    assert port.statuses[-1].as_dict()["holding"] == "true"
    for _ in range(10):                 # nothing steps while the kernels compile
        clock.t += 0.05
        run.tick()
    assert sim.step == fixed and FakePass.made[-1].step == 0
    jobs[0]()                           # the background compile ends: the node is woken
    assert compiled == [sim] and woken
    run.apply_waiting()
    assert not run.holding and port.logged("wheel-pass kernels ready")
    while run.wheel_pass.running:
        clock.t += 0.05
        run.tick()
    assert run.wheel_pass.step == 3000 and port.wheel[-1][2]          # the final batch
    assert port.logged("wheel pass 1 finished after 3000 steps", tr.INFO)
    assert sim.step == fixed            # the fixed load stood still, and steps on
    clock.t += 0.05
    run.tick()
    assert sim.step > fixed
    # the next pass starts at once: compiled once per process
    run.wheel_command(WheelCommand(80e3, 30.0))
    assert len(jobs) == 1 and not run.holding and run.stepped is run.wheel_pass


def test_reset_aborts_a_pass_waiting_for_its_compile(monkeypatch):
    monkeypatch.setattr(tr, "PassSession", FakePass)
    clock = FakeClock()
    sim = FakeSim(clock)
    port = Port()
    jobs: list = []
    run = tr.TrackRunner(sim, flat(real_time_factor=0.0), port, clock=clock,
                         warm_pass=lambda s, p: None, background=jobs.append)
    run.wheel_command(WheelCommand(80e3, 30.0))
    assert run.holding
    run.reset()
    assert not run.holding and run.wheel_pass.state == "aborted"
    assert port.wheel[-1][2]            # its final (empty) batch went out
    clock.t += 0.05
    run.tick()
    assert sim.step > 0


def test_without_a_compile_a_pass_starts_at_once(monkeypatch):
    monkeypatch.setattr(tr, "PassSession", FakePass)
    run, sim, clock, port = runner(real_time_factor=0.0)
    run.wheel_command(WheelCommand(80e3, 30.0))
    assert not run.holding and run.stepped is run.wheel_pass


# -- the start-up compile notice ---------------------------------------------------------------
def test_a_compile_is_announced_before_it_runs_and_a_loaded_kernel_is_not():
    from railpad_sim.solve.backends import jit
    if not jit.AVAILABLE:
        pytest.skip(jit.REASON)
    import numba
    events = []

    @numba.njit(cache=False)
    def kernel(x):
        return x + 1.0
    with jit.on_first_compile(lambda: events.append("compiling")) as compiled:
        events.append(kernel(1.0))
    assert events == ["compiling", 2.0] and compiled
    with jit.on_first_compile(lambda: events.append("again")) as compiled:
        kernel(2.0)                     # compiled already: no event
    assert not compiled and "again" not in events
