"""Shared test helpers: the installed executables and an isolated ROS 2 environment."""
import os

import pytest


def executable(name: str) -> str:
    """Path of an installed console script (next to the running Python, else on PATH)."""
    from railpad_sim.errors import RailpadSimError
    from railpad_sim.sweep_launch import executable as find
    try:
        return find(name)
    except RailpadSimError as exc:
        pytest.fail(str(exc))


@pytest.fixture
def exe():
    return executable


# Every test run gets its own ROS domain and stays on this machine; set before rclpy starts.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))


def one_line_error(node: str, arg: str, code: int) -> str:
    """Start the installed ``node`` with ``-p arg``; assert it exits with ``code`` after exactly
    one stderr line (no traceback); return that line."""
    import subprocess
    p = subprocess.run([executable(node), "--ros-args", "-p", arg], capture_output=True,
                       text=True, timeout=60)
    assert p.returncode == code, p.stdout + p.stderr
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    return lines[0]


#: the fault-injection suite's log (test_faults.py): (input, survived, data lost)
FAULTS: list = []


def record_fault(what: str, survived: bool, lost: str = "nothing"):
    """One injected fault: what was tried, whether everything running survived it, and what
    data was lost (``"nothing"`` unless it was)."""
    FAULTS.append((what, survived, lost))


def pytest_terminal_summary(terminalreporter):
    if not FAULTS:
        return
    survived = sum(1 for _, ok, _ in FAULTS if ok)
    lost = [f for f in FAULTS if f[2] != "nothing"]
    terminalreporter.section("fault injection")
    for what, ok, data in FAULTS:
        terminalreporter.write_line(f"{'survived' if ok else 'FAILED  '}  {what}; lost: {data}")
    terminalreporter.write_line(f"{len(FAULTS)} inputs tried, {survived} faults survived, "
                                f"{len(lost)} with data lost")
