"""A signal that lands inside an extension call: its KeyboardInterrupt can come out as another
exception (pybind11 in rclpy's deserialisation turns it into "TypeError: Unable to convert
function return value to a Python type"); the nodes' run loops still treat it as the
interruption (exit code of an interrupted run), not as a crash."""
import os
import signal

import pytest

rclpy = pytest.importorskip("rclpy")

from railpad_sim.ros import domain, entry  # noqa: E402
from railpad_sim.sweep.report import EXIT_INTERRUPTED  # noqa: E402


@pytest.fixture
def handlers():
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    yield
    for s, h in saved.items():
        signal.signal(s, h)
    domain._signalled = False


def run_with(exc_after_signal: bool):
    """entry._run on a node whose start() is cut short: by the handler's KeyboardInterrupt
    turned into a TypeError (exc_after_signal), or by a plain TypeError (a real error)."""
    from rclpy.node import Node
    finished = []

    class Cut(Node):
        complete = False

        def __init__(self):
            super().__init__("signal_test")

        def start(self, executor):
            if exc_after_signal:
                try:
                    domain._interrupt(signal.SIGTERM, None)
                except KeyboardInterrupt:
                    pass
            raise TypeError("Unable to convert function return value to a Python type!")

        def finish(self, interrupted=False):
            finished.append(interrupted)
            return EXIT_INTERRUPTED if interrupted else 0

    owned = not rclpy.ok()      # another test in this process may have initialised rclpy
    if owned:
        rclpy.init(domain_id=int(os.environ.get("ROS_DOMAIN_ID", "0")))
    try:
        return entry._run("sweep_node", Cut), finished
    finally:
        if owned:
            rclpy.shutdown()


def test_a_signal_turned_into_another_exception_is_an_interruption(handlers):
    code, finished = run_with(True)
    assert code == EXIT_INTERRUPTED and finished[0] is True


def test_the_same_exception_without_a_signal_is_an_error(handlers):
    with pytest.raises(TypeError, match="Unable to convert"):
        run_with(False)
