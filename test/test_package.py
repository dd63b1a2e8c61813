"""The package builds with colcon as a ROS 2 ament_python package and is found by ament_index."""
import os
import shutil
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXECUTABLES = ["railpad-sim", "track_node", "sweep_node", "replay_node"]


def test_core_imports_no_rclpy():
    code = ("import sys, railpad_sim.cli, railpad_sim.receptance, railpad_sim.stepper, "
            "railpad_sim.config; assert 'rclpy' not in sys.modules, 'core imported rclpy'")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


@pytest.mark.skipif(shutil.which("colcon") is None and not os.path.exists(
    os.path.join(os.path.dirname(sys.executable), "colcon")), reason="colcon not installed")
def test_colcon_build_installs_executables_and_index(tmp_path):
    colcon = shutil.which("colcon") or os.path.join(os.path.dirname(sys.executable), "colcon")
    src = tmp_path / "ws" / "src" / "railpad_sim"
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(
        ".git", "build", "install", "log", "*.egg-info", "__pycache__", ".pytest_cache"))
    ws = tmp_path / "ws"
    env = dict(os.environ)
    p = subprocess.run([colcon, "build", "--packages-select", "railpad_sim"], cwd=ws, env=env,
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stdout + p.stderr
    lib = ws / "install" / "railpad_sim" / "lib" / "railpad_sim"
    for name in EXECUTABLES:
        assert (lib / name).exists(), f"{name} missing from {lib}: ros2 run could not find it"
    share = ws / "install" / "railpad_sim" / "share"
    assert (share / "ament_index" / "resource_index" / "packages" / "railpad_sim").exists()
    code = ("from ament_index_python.packages import get_package_share_directory as g; "
            "import os; d = g('railpad_sim'); "
            "assert os.path.isfile(os.path.join(d, 'config', 'track.yaml')); "
            "assert os.path.isfile(os.path.join(d, 'package.xml')); print(d)")
    env["AMENT_PREFIX_PATH"] = os.pathsep.join(
        [str(ws / "install" / "railpad_sim"), env.get("AMENT_PREFIX_PATH", sys.prefix)])
    q = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert q.returncode == 0, q.stderr
    assert str(ws / "install") in q.stdout
