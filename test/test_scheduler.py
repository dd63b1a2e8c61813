"""The sweep's scheduler without DDS: a fake clock, a fake port and synthetic sample batches.

The batches are exact sines, ``y = y0 + P1 A sin(2 pi f0 t + phi)``: the estimator's least-
squares fit of ``y0 + a sin + b cos`` reproduces a sine of the fitted frequency to rounding, so
the results' amplitude and phase are checked to 1e-9 relative (a few hundred samples of float64
sums).
"""
import math

import numpy as np
import pytest

from railpad_sim.io.config import default_config_path, load_section
from railpad_sim.io.wire.samples import SampleBatch as Batch  # the batch type (no DDS used)
from railpad_sim.sweep import scheduler as sc
from railpad_sim.sweep.config import SweepConfig
from railpad_sim.sweep.points import HarmonicPoint, Phase
from railpad_sim.sweep.simulation import LoadCommand
from railpad_sim.sweep.status import KEYS, sweep_status

DT = 2.5e-5
AMPLITUDE_M = 2e-9            # per N of P1 = 1 N
PHASE_DEG = -40.0


class FakeClock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


class FakePort:
    def __init__(self):
        self.sent, self.results, self.lines = [], [], []
        self.listening = True
        self.delivered = 0

    def send(self, track, command):
        self.sent.append((track.name, command))

    def result(self, track, point, result):
        self.results.append((track.name, point.index, result))

    def log(self, severity, text):
        self.lines.append((severity, text))

    def subscribed(self, track):
        return self.listening

    def text(self):
        return "\n".join(t for _, t in self.lines)


def config(loads=(0.0,), freqs=(200.0,), namespaces=("/a",), **flat):
    return SweepConfig.from_flat({"static_loads_N": list(loads), "frequency.list_Hz": list(freqs),
                                  "track_namespaces": list(namespaces), **flat})


class Node:
    """A simulated track_node: applies commands, emits exact sine batches from rest."""

    def __init__(self, sweep, track, step=0):
        self.sweep, self.track = sweep, track
        self.step = step
        self.command = LoadCommand(0.0, 0.0, 0.0)
        self.load_start = 0

    def apply(self, cmd):
        self.command, self.load_start = cmd, self.step

    def emit(self, n=400):
        steps = self.step + 1 + np.arange(n)
        c = self.command
        y = np.full(n, 1e-4 * (1 + c.static_load_N / 1e5))
        if c.frequency_Hz > 0:
            t = (steps - self.load_start) * DT
            y = y + c.amplitude_N * AMPLITUDE_M * np.sin(2 * np.pi * c.frequency_Hz * t
                                                         + math.radians(PHASE_DEG))
        b = Batch(self.step + 1, DT, self.load_start, c, y)
        self.step += n
        self.sweep.on_batch(self.track, b)


def setup(cfg, restart=True, node_class=None, **node_values):
    clock, port = FakeClock(), FakePort()
    sweep = sc.Sweep(cfg, port, clock)
    values = dict(load_section(default_config_path(), "track_node"))
    values.update({"command.restart_from_rest": restart, **node_values})
    for track in sweep.tracks:
        track.describe(values, "live", cfg.settling)
    sweep.ready()
    nodes = {t.name: (node_class or Node)(sweep, t) for t in sweep.tracks}
    return sweep, port, clock, nodes


def drive(sweep, port, clock, nodes, until=lambda: False, ticks=2000, dt=0.05):
    """Tick, deliver sent commands to their nodes, let every live node emit."""
    for _ in range(ticks):
        if sweep.complete or until():
            return
        clock.t += dt
        for name, cmd in port.sent[port.delivered:]:
            if nodes.get(name) is not None:
                nodes[name].apply(cmd)
        port.delivered = len(port.sent)
        for node in nodes.values():
            if node is not None:
                node.emit()
        sweep.tick()
    raise AssertionError("the sweep did not end:\n" + port.text())


# ---------------------------------------------------------------------------------- tests
def test_point_is_not_frequency_only_and_has_an_explicit_phase():
    p = HarmonicPoint(3, 50e3, 200.0, 2.0)
    assert p.command() == LoadCommand(50e3, 2.0, 200.0) and p.label() == "P0 50 kN, 200 Hz"
    assert isinstance(Phase.SETTLE, Phase) and {ph.value for ph in Phase} == {"settle", "measure"}


def test_queue_results_and_eta_on_one_node():
    sweep, port, clock, nodes = setup(config(loads=(0.0, 50e3), freqs=(200.0, 300.0)))
    drive(sweep, port, clock, nodes)
    assert sorted(i for _, i, _ in port.results) == [0, 1, 2, 3]
    for _, _, r in port.results:
        assert r["settled"] and r["amplitude_m_per_N"] == pytest.approx(AMPLITUDE_M, rel=1e-9)
        # the phase of the displacement relative to the load's sine
        assert r["phase_deg"] == pytest.approx(PHASE_DEG, abs=1e-6)
    # one command per point (restart_from_rest: no static settle), in order
    assert [c for _, c in port.sent] == [p.command() for p in sweep.points]
    assert sweep.retries == 0 and not sweep.failed
    assert sweep.eta_s() == 0.0


def test_two_nodes_share_the_queue_by_static_load():
    sweep, port, clock, nodes = setup(config(loads=(0.0, 50e3), freqs=(200.0, 250.0, 300.0),
                                             namespaces=("/a", "/b")))
    drive(sweep, port, clock, nodes)
    by_node = {}
    for name, i, _ in port.results:
        by_node.setdefault(name, set()).add(sweep.points[i].static_load_N)
    assert by_node == {"/a": {0.0}, "/b": {50e3}}      # no node re-linearises


def test_silent_node_hands_its_point_over_and_answers_again():
    cfg = config(freqs=(200.0, 250.0, 300.0), namespaces=("/a", "/b"), point_timeout_s=2.0)
    sweep, port, clock, nodes = setup(cfg)
    drive(sweep, port, clock, nodes, until=lambda: len(port.sent) >= 2)
    quiet = nodes["/a"]
    nodes["/a"] = None                                  # /a stops answering mid-point
    drive(sweep, port, clock, nodes, until=lambda: sweep.retries > 0)
    assert "track_node /a is not answering" in port.text()
    nodes["/a"] = quiet
    drive(sweep, port, clock, nodes)
    assert sorted(i for _, i, _ in port.results) == [0, 1, 2] and not sweep.failed
    assert "track_node /a is answering again" in port.text()


def test_attempts_exhausted_fail_the_point_with_the_reason():
    cfg = config(freqs=(200.0,), point_timeout_s=1.0, point_attempts=2)
    sweep, port, clock, nodes = setup(cfg)
    drive(sweep, port, clock, nodes, until=lambda: len(port.sent) >= 1)
    nodes["/a"].apply = lambda cmd: None                # takes no command: old load goes on
    drive(sweep, port, clock, nodes)
    assert list(sweep.failed) == [0]
    assert "ignores the command" in sweep.failed[0] and "tried 2 time(s)" in sweep.failed[0]
    assert sweep.retries == 1 and len(port.sent) == 2 * sc.MAX_SENDS


def test_own_stall_is_not_charged_to_the_nodes():
    cfg = config(freqs=(200.0,), point_timeout_s=1.0)
    sweep, port, clock, nodes = setup(cfg)
    nodes["/a"].emit()
    sweep.tick()
    assert len(port.sent) == 1
    clock.t += 10.0                                     # the sweep itself did not run
    sweep.tick()
    assert "did not run for 10.0 s" in port.text() and sweep.retries == 0
    assert "not answering" not in port.text()
    drive(sweep, port, clock, nodes)
    assert [i for _, i, _ in port.results] == [0]


def test_no_node_at_all_fails_after_attempts_times_timeout():
    cfg = config(freqs=(200.0, 300.0), point_timeout_s=1.0, point_attempts=2)
    sweep, port, clock, _ = setup(cfg)
    for _ in range(60):
        clock.t += 0.1
        sweep.tick()
    assert sorted(sweep.failed) == [0, 1] and sweep.complete
    assert "no track_node answered within 1 s" in sweep.failed[0]


def test_a_foreign_command_is_seen_at_once_and_the_point_resent():
    """Issue 16 item 8: another participant's command used to stall the point until the
    timeout (30 s); the next batch under it now names it and the point is sent again."""
    cfg = config(freqs=(200.0, 300.0), point_timeout_s=30.0)
    sweep, port, clock, nodes = setup(cfg)
    node = nodes["/a"]
    drive(sweep, port, clock, nodes, until=lambda: node.command.frequency_Hz == 200.0)
    assert sweep.tracks[0].run.last_match is not None and not port.results   # measuring
    t0 = clock.t
    node.apply(LoadCommand(0.0, 5.0, 77.0))             # a foreign command takes effect
    drive(sweep, port, clock, nodes)
    assert "a load command this sweep did not send took effect" in port.text()
    assert "f0 77 Hz" in port.text() and sweep.foreign_commands == 1
    assert sorted(i for _, i, _ in port.results) == [0, 1] and not sweep.failed
    assert clock.t - t0 < 1.0                           # fake seconds: ticks, not a timeout
    r = {i: res for _, i, res in port.results}[0]
    assert r["amplitude_m_per_N"] == pytest.approx(AMPLITUDE_M, rel=1e-9)


def test_a_repeated_foreign_command_fails_the_point_with_the_reason():
    cfg = config(freqs=(200.0,), point_attempts=2)
    sweep, port, clock, nodes = setup(cfg)
    node = nodes["/a"]
    own = node.apply
    node.apply = lambda cmd: (own(cmd), own(LoadCommand(0.0, 5.0, 77.0)))   # always overridden
    drive(sweep, port, clock, nodes)
    assert "commanded by another participant; tried 2 time(s)" in sweep.failed[0]


def test_a_lift_off_static_load_fails_at_once_without_a_command():
    """Issue 16 item 8: a static load that lifts the rail off its pads used to cost three sends
    and point_attempts tries (18.7 s a point); the node's model refuses it before any send."""
    cfg = config(loads=(-1e6, 0.0), freqs=(200.0, 300.0))
    sweep, port, clock, nodes = setup(cfg)
    drive(sweep, port, clock, nodes)
    assert sorted(sweep.failed) == [0, 1] and sorted(i for _, i, _ in port.results) == [2, 3]
    assert all("would reject it: static_load_N = -1000000.0 is not allowed" in why
               for why in sweep.failed.values())
    assert all(c.static_load_N == 0.0 for _, c in port.sent) and sweep.retries == 0


class FailingNode(Node):
    """Stands paused, its ~/status naming the failed step, at the first step under 300 Hz; a
    new command restarts it (command.restart_from_rest), as the real node does."""

    failure = ""
    reports = 0

    def apply(self, cmd):
        super().apply(cmd)
        self.failure = ""
        if cmd.frequency_Hz == 300.0:
            self.reports += 1
            self.failure = f"time step 1 did not converge (at step {self.step + 1})"

    def emit(self, n=400):
        self.sweep.on_step_failure(self.track, self.failure)     # the status, every tick
        if not self.failure:
            super().emit(n)


def test_a_failed_step_fails_its_point_at_once_and_the_node_goes_on():
    """Issue 16: a track_node paused by a time step that did not converge used to cost its
    point point_timeout_s per attempt; its ~/status names the failure, the point fails at once
    with it (no retry: the same command fails again) and the next point runs. A failure in the
    first status seen (before the sweep) is a baseline, not a point's."""
    cfg = config(freqs=(200.0, 300.0, 400.0), point_timeout_s=30.0)
    sweep, port, clock, nodes = setup(cfg, node_class=FailingNode)
    t0 = clock.t
    drive(sweep, port, clock, nodes)
    assert sorted(sweep.failed) == [1] and sorted(i for _, i, _ in port.results) == [0, 2]
    assert "track_node /a: time step 1 did not converge" in sweep.failed[1]
    assert nodes["/a"].reports == 1 and sweep.retries == 0
    assert clock.t - t0 < 5.0                           # fake seconds: ticks, not a timeout
    track = sweep.tracks[0]
    fresh, fresh_port, _, _ = setup(cfg)
    fresh.on_step_failure(fresh.tracks[0], "an old failure (at step 9)")   # the baseline
    assert not fresh.failed and fresh.tracks[0].step_failure == "an old failure (at step 9)"
    assert track.step_failure == ""


def test_gaps_and_restarts_are_counted():
    sweep, port, clock, nodes = setup(config())
    track = sweep.tracks[0]
    cmd = LoadCommand(0.0, 0.0, 0.0)
    for first, n in ((1, 100), (101, 100), (206, 95), (301, 50), (1, 30)):
        sweep.on_batch(track, Batch(first, DT, 0, cmd, np.full(n, 1e-3)))
    assert sweep.lost_samples == 5 and track.restarts == 1


def test_samples_lost_mid_point_measure_it_again():
    """Issue 31 item 5: a stalled sweep_node (its queue overflowed: samples lost) published
    the point it was measuring as "did not settle", NaN, and counted it done. A hole in a
    point's samples now sends it again (an attempt), and its result is that of a whole stream."""
    cfg = config(freqs=(200.0, 300.0), point_attempts=3)
    sweep, port, clock, nodes = setup(cfg)
    node = nodes["/a"]
    # measuring: 400 samples of the point (of the ~800 that four periods take) arrived
    drive(sweep, port, clock, nodes, until=lambda: node.command.frequency_Hz == 200.0)
    run = sweep.tracks[0].run
    assert run.estimator is not None and not port.results
    node.step += 5000                               # 5000 samples never arrive
    sent = len(port.sent)
    drive(sweep, port, clock, nodes)
    assert "5000 sample(s) of the point lost" in port.text()
    assert port.sent[sent][1].frequency_Hz == 200.0          # the point sent again
    assert sweep.attempts[0] == 2 and sweep.retries == 1 and not sweep.failed
    r = {i: res for _, i, res in port.results}
    assert sorted(r) == [0, 1] and all(res["settled"] for res in r.values())
    assert r[0]["amplitude_m_per_N"] == pytest.approx(AMPLITUDE_M, rel=1e-9)
    assert sweep.lost_samples == 5000


def test_status_counts_and_levels():
    cfg = config(loads=(-1e6, 0.0), freqs=(200.0,))
    sweep, port, clock, nodes = setup(cfg)
    st = sweep_status(sweep, clock())
    assert st.level == 0 and tuple(st.as_dict()) == KEYS
    drive(sweep, port, clock, nodes)
    v = sweep_status(sweep, clock(), recorder_dropped=3).as_dict()
    assert (v["points"], v["points_done"], v["points_failed"], v["points_pending"]) == \
        ("2", "1", "1", "0")
    assert v["recorder_dropped"] == "3"
    st = sweep_status(sweep, clock(), recorder_dropped=3)
    assert st.level == 2 and "1 point(s) failed" in st.message and "3 message(s)" in st.message
