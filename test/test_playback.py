"""The replay's pacing (railpad_sim.sweep.playback) on a fake clock: every message at its log
time scaled by the rate, loops on one grid, a stop honoured. Exact: the fake clock only moves by
the waits asked for."""
import pytest

from railpad_sim.sweep.playback import play


class FakeClock:
    def __init__(self, t0=100.0, stop_after=None):
        self.t, self.waits, self.stop_after = t0, [], stop_after

    def __call__(self):
        return self.t

    def wait(self, seconds):
        self.waits.append(seconds)
        if seconds > 0:
            self.t += seconds
        return self.stop_after is not None and self.t >= self.stop_after


LOG_NS = [1_000_000_000, 1_002_800_000, 1_105_000_000, 2_000_000_000]   # uneven gaps


def _messages():
    return [("pub", i, t) for i, t in enumerate(LOG_NS)]


@pytest.mark.parametrize("rate", [0.5, 1.0, 2.0, 4.0])
def test_each_message_goes_out_at_its_log_time_over_the_rate(rate):
    clock, sent = FakeClock(), []
    n = play(_messages, lambda pub, data: sent.append((clock(), data)), LOG_NS[0], rate,
             (LOG_NS[-1] - LOG_NS[0]) / 1e9 / rate, False, clock, clock.wait)
    assert n == 4 and [d for _, d in sent] == [0, 1, 2, 3]
    due = [100.0 + (t - LOG_NS[0]) / 1e9 / rate for t in LOG_NS]
    assert [t for t, _ in sent] == pytest.approx(due, abs=1e-12)


def test_a_late_message_goes_out_at_once_and_the_grid_is_kept():
    """A publish that takes longer than the gap to the next message: no wait (<= 0), and the
    one after is back on the grid (deadlines from the start, not from the last publish)."""
    clock, sent = FakeClock(), []

    def slow_publish(pub, data):
        sent.append(clock())
        if data == 0:
            clock.t += 0.05             # 50 ms in publish; the next is due 2.8 ms after
    play(_messages, slow_publish, LOG_NS[0], 1.0, 1.0, False, clock, clock.wait)
    assert clock.waits[1] < 0
    assert sent[1] == pytest.approx(100.05) and sent[2] == pytest.approx(100.105)


def test_loops_stay_on_one_grid_until_stopped():
    span = (LOG_NS[-1] - LOG_NS[0]) / 1e9 / 2.0
    clock, sent = FakeClock(stop_after=100.0 + 2.6 * span), []
    n = play(_messages, lambda pub, data: sent.append(clock()), LOG_NS[0], 2.0, span, True,
             clock, clock.wait)
    assert n is None                            # stopped in the third pass
    one = [(t - LOG_NS[0]) / 1e9 / 2.0 for t in LOG_NS]
    grid = [100.0 + k * span + o for k in range(3) for o in one]
    # stop at 2.6 spans: the wait for the third pass's last message (due at 3 spans) sees it
    assert sent == pytest.approx(grid[:len(sent)], abs=1e-12) and len(sent) == 11
