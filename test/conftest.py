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
