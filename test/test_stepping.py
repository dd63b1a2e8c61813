"""The node's stepping thread (railpad_sim.ros.stepping, no rclpy): chunks beside callbacks,
synchronised on events only."""
import threading

import pytest

from railpad_sim.ros.stepping import Stepping


def test_chunks_run_when_due_and_callbacks_never_beside_them():
    inside, done, order = threading.Event(), threading.Event(), []
    release = threading.Event()

    def chunk():
        order.append("chunk")
        inside.set()
        release.wait(10)
        done.set()
    s = Stepping(chunk, wake=lambda: None)
    s.start()
    try:
        s.due()
        assert inside.wait(10)
        assert not s.try_locked(lambda: order.append("tried"))     # a chunk steps
        got = []
        t = threading.Thread(target=lambda: got.append(s.run_exclusive(
            lambda: order.append("callback") or 7)))
        t.start()
        release.set()
        t.join(10)
        assert got == [7] and order == ["chunk", "callback"]
        assert done.is_set() and s.try_locked(lambda: order.append("tried"))
        assert order[-1] == "tried"
    finally:
        s.stop()


def test_an_error_in_a_chunk_wakes_the_executor_and_is_raised_there():
    woken = threading.Event()

    def chunk():
        raise RuntimeError("kernel failed")
    s = Stepping(chunk, wake=woken.set)
    s.start()
    s.check()                      # nothing yet
    s.due()
    assert woken.wait(10)
    with pytest.raises(RuntimeError, match="kernel failed"):
        s.check()
    s.stop()
