"""Shared test helpers: the installed executables and an isolated ROS 2 environment."""
import json
import os
import signal

import pytest


def executable(name: str) -> str:
    """Path of an installed console script (next to the running Python, else on PATH)."""
    from railpad_sim.cli.sweep import executable as find
    from railpad_sim.errors import RailpadSimError
    try:
        return find(name)
    except RailpadSimError as exc:
        pytest.fail(str(exc))


@pytest.fixture
def exe():
    return executable


# Started as a background job of a shell without job control, this process (and so every child
# it starts) would ignore SIGINT: the tests that stop a child with SIGINT need it back.
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

# Every test process gets its own ROS domain and stays on this machine; set before rclpy
# starts. The id is claimed as `railpad-sim sweep` claims one (a lock file held for the
# process's life), so pytest-xdist workers and sweeps launched beside them never share one. A
# ROS_DOMAIN_ID set by the caller is kept, except in xdist workers (which would share it).
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
_DOMAIN_LOCK = None
if os.environ.get("PYTEST_XDIST_WORKER") or not os.environ.get("ROS_DOMAIN_ID"):
    from railpad_sim.cli.sweep import claim_domain
    _domain, _DOMAIN_LOCK = claim_domain(1 + os.getpid() % 100)
    os.environ["ROS_DOMAIN_ID"] = str(_domain)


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


def _warm_up_kernels(timeout_s: float = 900.0) -> None:
    """Compile the numba kernels once, in two processes, before the workers start
    (``railpad-sim warm-up``): in a fresh venv the two workers would otherwise compile the
    same kernels side by side, inside tests whose waits are not sized for a cold compile."""
    import subprocess

    from railpad_sim.cli.sweep import executable as find
    from railpad_sim.errors import RailpadSimError
    try:
        exe = find("railpad-sim")
    except RailpadSimError:
        return                      # not installed: the CLI tests fail and say so
    subprocess.run([exe, "warm-up", "--jobs", "2"], timeout=timeout_s, check=False)


#: test modules whose tests run ROS 2 nodes (or a recorded sweep that nodes made): marked
#: ``node`` as a whole; elsewhere a test that takes the ``exe`` fixture runs an installed
#: executable and is marked ``node`` too. Everything else is ``unit`` (``make test-fast``).
NODE_MODULES = {"test_analysis", "test_decay_sweep", "test_faults", "test_gaps",
                "test_nonlinear_front", "test_replay", "test_speed_sweep", "test_status",
                "test_sweep", "test_track_node", "test_lifecycle_node", "test_wheel_node",
                "test_signals"}


def pytest_collection_modifyitems(config, items):
    for item in items:
        module = item.module.__name__.rsplit(".", 1)[-1] if item.module else ""
        if module in NODE_MODULES or "exe" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.node)
        else:
            item.add_marker(pytest.mark.unit)


def pytest_configure(config):
    """In the controller of an xdist run (its workers have ``workerinput``): compile the
    kernels before the workers start."""
    if getattr(config.option, "numprocesses", None) and not hasattr(config, "workerinput") \
            and not config.option.collectonly:
        _warm_up_kernels()


def pytest_sessionfinish(session):
    """An xdist worker hands its fault log to the controller (pytest_testnodedown)."""
    if hasattr(session.config, "workeroutput"):
        session.config.workeroutput["faults"] = json.dumps(FAULTS)


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node, error):
    FAULTS.extend(tuple(f) for f in json.loads(node.workeroutput.get("faults", "[]")))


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
