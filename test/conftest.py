"""Shared test helpers: the installed executables and an isolated ROS 2 environment."""
import os
import shutil
import sys

import pytest


def executable(name: str) -> str:
    """Path of an installed console script (next to the running Python, else on PATH)."""
    here = os.path.join(os.path.dirname(sys.executable), name)
    if os.path.exists(here):
        return here
    found = shutil.which(name)
    if not found:
        pytest.fail(f"executable {name!r} is not installed: pip install the package first")
    return found


@pytest.fixture
def exe():
    return executable


# Every test run gets its own ROS domain and stays on this machine; set before rclpy starts.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))
