"""The speed sweep's points without DDS: a fake clock and port (test_scheduler's) and a fake
track_node that runs wheel passes as the real one streams them - a pass replaces the fixed
load's samples, its batches are step-numbered from 1, the last one is final.

The contact force of a fake pass is an exact function of the step, so every result is checked
against the same numbers computed here from the whole array (peak and DAF exactly: a max of
the same floats; RMS to 1e-12 relative: the mean of the same values summed in another order).
"""
import math

import numpy as np
import pytest

from railpad_sim.errors import ConfigError
from railpad_sim.io.config import default_config_path, load_section
from railpad_sim.io.wire import results as wire_results
from railpad_sim.io.wire.wheels import WheelCommand, WheelSamples
from railpad_sim.sweep import scheduler as sc
from railpad_sim.sweep.config import SweepConfig
from railpad_sim.sweep.passes import PassCollector, PassPoint
from railpad_sim.sweep.status import sweep_status
from test_scheduler import FakeClock, FakePort
from test_scheduler import Node as LoadNode

DISTANCE_M = 0.3            # the fake node's wheel.distance_m: 600 steps of 25 us at 20 m/s
D = 0.6                     # pad spacing (the packaged track)


def config(loads=(50e3,), speeds=(20.0, 30.0), namespaces=("/a",), **flat):
    return SweepConfig.from_flat({"static_loads_N": list(loads), "speeds_m_s": list(speeds),
                                  "track_namespaces": list(namespaces), **flat})


def force(cmd: WheelCommand, steps: np.ndarray) -> np.ndarray:
    """The fake pass's contact force at ``steps`` (N): the static load and a sleeper-passing
    ripple of 5 %, plus a slow rise (a unique peak)."""
    t = steps * 2.5e-5
    return cmd.static_load_N * (1 + 0.05 * np.sin(2 * np.pi * cmd.speed_m_s / D * t)
                                + 0.01 * t)


class PassNode(LoadNode):
    """A fake track_node that also runs wheel passes (one batch of ``per_batch`` steps a tick);
    ``drop``: numbers of batches (1, 2, ... counted over all passes) never delivered;
    ``short``: passes (by id) that end early (as an aborted one does)."""

    per_batch = 200

    def __init__(self, sweep, track):
        super().__init__(sweep, track)
        self.pass_id, self.running, self.wheel_batches = 0, None, 0
        self.drop, self.short = set(), set()
        self.silent_ticks = 0            # ticks without any batch after taking a command
        self.steps = None                # the steps of its passes (None: its track's plan)
        self.delay_ticks = 0             # ticks of fixed-load batches before the next pass

    def apply(self, cmd):
        if not isinstance(cmd, WheelCommand):
            return super().apply(cmd)
        if self.running is not None:     # replaced: the old pass ends here (its final batch)
            old, pid, done, _ = self.running
            self.running = [old, pid, done, done]
            self._emit_pass(0)
        self.pass_id += 1
        n = self.steps or self.track.planned_pass(cmd)[1]
        if self.pass_id in self.short:
            n //= 2
        self.running = [cmd, self.pass_id, 0, n]
        self.waiting, self.delay_ticks = self.delay_ticks, 0

    def emit(self, n=400):
        if self.silent_ticks > 0:
            self.silent_ticks -= 1
            return
        if self.running is None or self.waiting > 0:
            self.waiting = max(0, getattr(self, "waiting", 0) - 1)
            return super().emit(n)
        self._emit_pass(self.per_batch)

    def _emit_pass(self, most):
        cmd, pid, done, total = self.running
        k = min(most, total - done)
        steps = done + 1 + np.arange(k)
        final = done + k == total
        self.running = None if final else [cmd, pid, done + k, total]
        self.wheel_batches += 1
        if self.wheel_batches in self.drop:
            return
        col = np.zeros((k, 1))
        b = WheelSamples(pass_id=pid, first_step=done + 1, dt_s=2.5e-5,
                         static_load_N=cmd.static_load_N, speed_m_s=cmd.speed_m_s,
                         start_m=6.0 if cmd.start_m == 0 else cmd.start_m, pad_spacing_m=D,
                         final=final, x_m=col + 6.0, contact_force_N=force(cmd, steps)[:, None],
                         wheel_displacement_m=col, rail_displacement_m=col)
        self.sweep.on_wheel_batch(self.track, b)


def setup(cfg):
    from test_scheduler import setup as setup_load
    return setup_load(cfg, node_class=PassNode, **{"wheel.distance_m": DISTANCE_M})


def drive(sweep, port, clock, nodes, until=lambda: False, ticks=4000, dt=0.05):
    from test_scheduler import drive as drive_load
    drive_load(sweep, port, clock, nodes, until, ticks, dt)


def expected(cmd: WheelCommand) -> dict:
    n = int(math.ceil(DISTANCE_M / cmd.speed_m_s / 2.5e-5 - 1e-9))
    F = force(cmd, np.arange(1, n + 1))
    return {"steps": n, "peak_contact_force_N": F.max(), "rms_contact_force_N":
            math.sqrt(np.mean(F * F)), "dynamic_amplification": F.max() / cmd.static_load_N}


def check(result: dict, cmd: WheelCommand):
    ref = expected(cmd)
    assert result["steps"] == ref["steps"] and result["complete"]
    assert result["peak_contact_force_N"] == ref["peak_contact_force_N"]
    assert result["dynamic_amplification"] == ref["dynamic_amplification"]
    assert result["rms_contact_force_N"] == pytest.approx(ref["rms_contact_force_N"], rel=1e-12)
    assert result["losses_of_contact"] == 0 and result["start_m"] == 6.0
    assert result["speed_m_s"] == cmd.speed_m_s and result["static_load_N"] == cmd.static_load_N
    assert result["sleeper_passing_Hz"] == pytest.approx(cmd.speed_m_s / D)


# -------------------------------------------------------------------------------- tests
def test_speed_points_are_passes_and_the_receptance_default_is_unchanged():
    cfg = config(loads=(50e3, 100e3), speeds=(20.0, 30.0, 40.0))
    assert cfg.kind == "speed" and cfg.frequencies_Hz == ()
    pts = cfg.points()
    assert [(p.static_load_N, p.speed_m_s) for p in pts] == \
        [(p, v) for p in (50e3, 100e3) for v in (20.0, 30.0, 40.0)]
    assert all(isinstance(p, PassPoint) and p.index == i for i, p in enumerate(pts))
    assert pts[0].command() == WheelCommand(50e3, 20.0, 0.0) and pts[0].label() == \
        "P 50 kN, 20 m/s"
    assert pts[0].results is wire_results.PASS and pts[0].stream == "wheel_pass"
    default = SweepConfig.from_flat(load_section(default_config_path(), "sweep_node"))
    assert default.kind == "receptance" and len(default.points()) == 500
    assert SweepConfig.from_flat({"speeds_m_s": []}).kind == "receptance"


@pytest.mark.parametrize("flat, text", [
    ({"speeds_m_s": [20.0, 0.0]}, "speeds_m_s = [20.0, 0.0] is not allowed: a list of numbers "
                                  "from 0.1 to 150 (m/s)"),
    ({"speeds_m_s": [float("nan")]}, "speeds_m_s = [nan] is not allowed"),
    ({"speeds_m_s": "20"}, "speeds_m_s = '20' is not allowed"),
    ({"speeds_m_s": [20.0], "static_loads_N": [0.0, 50e3]},
     "static_loads_N = [0.0, 50000.0] is not allowed: a non-empty list of numbers from 1 to "
     "1e+06 (N) (static wheel loads of a speed sweep)"),
    ({"speeds_m_s": [20.0], "pass.start_m": -1.0}, "pass.start_m = -1.0 is not allowed"),
])
def test_bad_speed_sweep_parameters_name_field_value_and_range(flat, text):
    with pytest.raises(ConfigError) as exc:
        SweepConfig.from_flat({"static_loads_N": [50e3], **flat})
    assert text in str(exc.value) and "\n" not in str(exc.value)


def test_a_speed_sweep_sends_wheel_commands_and_reports_each_pass():
    cfg = config(loads=(50e3, 100e3), speeds=(20.0, 30.0))
    sweep, port, clock, nodes = setup(cfg)
    drive(sweep, port, clock, nodes)
    assert [c for _, c in port.sent] == [p.command() for p in sweep.points]   # one send each
    assert sorted(i for _, i, _ in port.results) == [0, 1, 2, 3] and not sweep.failed
    for _, i, r in port.results:
        check(r, sweep.points[i].command())
        assert set(r) == set(wire_results.PASS_FIELDS)
    assert sweep.retries == 0 and "peak 5" in port.text() and "(x 1.05" in port.text()
    assert "2 static wheel loads x 2 speeds" in sweep.describe()
    v = sweep_status(sweep, clock()).as_dict()
    assert (v["points_done"], v["points_unsettled"]) == ("4", "0")


def test_a_lost_batch_runs_the_pass_again():
    sweep, port, clock, nodes = setup(config(speeds=(20.0,)))
    nodes["/a"].drop = {2}                          # the second batch of the first pass
    drive(sweep, port, clock, nodes)
    assert sweep.retries == 1 and not sweep.failed and len(port.sent) == 2
    assert "wheel pass 1: 200 sample(s) lost (steps 201..400 never arrived)" in port.text()
    (_, _, r), = port.results
    check(r, WheelCommand(50e3, 20.0))
    # counted as lost samples, as the load point's are (diagnostics, report)
    assert sweep.lost_samples == 200 and sweep.tracks[0].lost_samples == 200


def test_a_lost_first_or_final_batch_runs_the_pass_again():
    sweep, port, clock, nodes = setup(config(speeds=(20.0, 40.0)))
    # pass 1's first batch (the second: a retry, the node ends pass 1: batch 3, empty, final);
    # pass 2 (batches 4-6) complete; pass 3 (40 m/s, 300 steps: 7, 8) loses its last
    nodes["/a"].drop = {1, 8}
    drive(sweep, port, clock, nodes)
    text = port.text()
    assert "wheel pass 1: its first 200 step(s) never arrived" in text
    assert "the final batch of the point's wheel pass never arrived" in text
    assert sweep.retries == 2 and not sweep.failed
    assert sweep.lost_samples == 200    # the first batch; a lost final batch is a timeout
    for _, i, r in port.results:
        check(r, sweep.points[i].command())


def test_a_pass_that_ends_short_runs_again_and_old_passes_are_ignored():
    sweep, port, clock, nodes = setup(config(speeds=(20.0,)))
    nodes["/a"].short = {1}
    drive(sweep, port, clock, nodes)
    assert "wheel pass 1 ended after 300 of 600 steps" in port.text()
    assert sweep.retries == 1 and len(port.results) == 1
    check(port.results[0][2], WheelCommand(50e3, 20.0))


def test_a_node_building_its_pass_is_not_sent_the_command_again():
    # while a pass is built (the static solve) the node publishes nothing: a resend would
    # replace it, so none goes out however long that takes within the timeout
    sweep, port, clock, nodes = setup(config(speeds=(20.0,), point_timeout_s=30.0))
    node = nodes["/a"]
    own = node.apply
    node.apply = lambda cmd: (own(cmd), setattr(node, "silent_ticks", 200))   # 10 s quiet
    drive(sweep, port, clock, nodes)
    assert len(port.sent) == 1 and sweep.retries == 0 and len(port.results) == 1


def test_a_node_that_never_runs_the_pass_times_out_and_fails():
    sweep, port, clock, nodes = setup(config(speeds=(20.0,), point_timeout_s=1.0,
                                             point_attempts=2))
    node = nodes["/a"]
    drive(sweep, port, clock, nodes, until=lambda: port.sent)
    node.apply = lambda cmd: setattr(node, "silent_ticks", 10**6)    # gone quiet
    drive(sweep, port, clock, nodes)
    assert list(sweep.failed) == [0] and "tried 2 time(s)" in sweep.failed[0]
    assert "not answering: no samples under the command" in port.text()


def test_a_node_that_ignores_wheel_commands_fails_the_point_with_the_reason():
    sweep, port, clock, nodes = setup(config(speeds=(20.0,), point_attempts=2))
    nodes["/a"].apply = lambda cmd: None            # keeps stepping its fixed load
    drive(sweep, port, clock, nodes)
    assert "ignores the command" in sweep.failed[0] and len(port.sent) == 2 * sc.MAX_SENDS


def test_a_pass_that_does_not_fit_fails_at_once_without_a_command():
    sweep, port, clock, nodes = setup(config(speeds=(20.0,), **{"pass.start_m": 500.0}))
    drive(sweep, port, clock, nodes)
    assert not port.sent and "would reject it: start_m = 500.0 is not allowed" in \
        sweep.failed[0]


def test_collector_takes_only_the_pass_of_its_command():
    cmd = WheelCommand(50e3, 20.0)
    c = PassCollector(cmd, min_pass_id=3, planned_steps=2)

    def batch(pid, first, n, final, load=50e3):
        z = np.zeros((n, 1))
        return WheelSamples(pid, first, 2.5e-5, load, 20.0, 6.0, D, final, z, z + load, z, z)
    assert not c.add(batch(2, 1, 2, True)).matched                  # before the command
    assert not c.add(batch(3, 1, 2, True, load=60e3)).matched       # another command's
    got = c.add(batch(4, 1, 1, False))
    assert got.matched and got.result is None and not got.retry
    assert not c.add(batch(5, 7, 1, False)).matched     # another pass, not from its start
    got = c.add(batch(4, 2, 1, True))
    assert got.result["steps"] == 2 and got.result["dynamic_amplification"] == 1.0
    assert got.result["peak_contact_force_N"] == 50e3 and got.result["complete"]


def test_without_the_nodes_own_parameters_the_planned_steps_are_not_checked():
    # a parameters file (no get_parameters answer) need not hold the node's wheel.distance_m:
    # the pass the node runs is taken whatever its length
    clock, port = FakeClock(), FakePort()
    cfg = config(speeds=(20.0,))
    sweep = sc.Sweep(cfg, port, clock)
    values = dict(load_section(default_config_path(), "track_node"))
    track = sweep.tracks[0]
    track.describe(values, "yaml", cfg.settling)
    assert track.planned_pass(WheelCommand(50e3, 20.0)) == ("", None)
    sweep.ready()
    node = PassNode(sweep, track)
    node.steps = 600                                      # what the node itself runs
    drive(sweep, port, clock, {"/a": node})
    assert port.results and port.results[0][2]["steps"] == 600 and not sweep.failed


def test_a_resend_that_replaced_a_started_pass_waits_for_the_new_one():
    # the node took the command but its first pass batch comes late while fixed-load batches
    # (sent before it took it) still arrive: the sweep sends again, the node aborts the first
    # pass for the second; the first's short end is no failure, the second pass is the result
    sweep, port, clock, nodes = setup(config(speeds=(20.0,)))
    nodes["/a"].delay_ticks = 60                    # 3 s of fixed-load batches first
    drive(sweep, port, clock, nodes)
    assert len(port.sent) == 2 and sweep.retries == 0 and not sweep.failed
    (_, _, r), = port.results
    check(r, WheelCommand(50e3, 20.0))
    assert "ended after" not in port.text()
