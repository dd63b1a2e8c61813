"""The package as a user installs it: its declared dependencies, and a colcon workspace whose
executables run from ``install/railpad_sim/lib/railpad_sim`` (where ``ros2 run`` finds them),
with a Python environment that does not hold railpad_sim itself."""
import ast
import importlib.metadata
import json
import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGE = "railpad_sim"
EXECUTABLES = ["railpad-sim", "track_node", "track_lifecycle_node", "sweep_node",
               "replay_node"]
SCRIPTS = set(EXECUTABLES)


def test_core_imports_no_rclpy():
    code = ("import sys, railpad_sim.cli.main, railpad_sim.solve.receptance, "
            "railpad_sim.solve.stepper, "
            "railpad_sim.io.config, railpad_sim.io.recording, railpad_sim.cli.analyze; "
            "assert 'rclpy' not in sys.modules, 'core imported rclpy'")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def _imported_distributions() -> set:
    """The distributions (lower-case names) of every module railpad_sim needs: those it imports
    outside a ``try`` (an import only ever tried, with a fallback, e.g. rosidl_runtime_py, is
    optional: neither required nor checked)."""
    required = set()

    def names(node):
        if isinstance(node, ast.Import):
            return [a.name.split(".")[0] for a in node.names]
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            return [node.module.split(".")[0]]
        return []
    for folder, _, files in os.walk(os.path.join(ROOT, PACKAGE)):
        for name in files:
            if not name.endswith(".py"):
                continue
            tree = ast.parse(open(os.path.join(folder, name)).read())
            tried = {id(n) for t in ast.walk(tree) if isinstance(t, ast.Try)
                     for stmt in t.body for n in ast.walk(stmt)}
            required.update(top for n in ast.walk(tree) if id(n) not in tried
                            for top in names(n))
    dists = importlib.metadata.packages_distributions()
    out = set()
    for top in required - set(sys.stdlib_module_names) - {PACKAGE, "__future__"}:
        assert top in dists, f"railpad_sim imports {top!r}, which no installed distribution has"
        names_ = {d.lower() for d in dists[top]}
        ros = {d for d in names_ if d.startswith("ros-")}   # a ROS wheel (with the egg-info of
        out.update(ros or names_)                           # its own build inside)
    return out


def test_optional_imports_are_not_required(monkeypatch):
    """rosidl_runtime_py is imported with a fallback (replay_node): not required of setup.py
    even where it is installed (a sourced ROS installation, as under colcon test)."""
    real = importlib.metadata.packages_distributions()
    monkeypatch.setattr(importlib.metadata, "packages_distributions", lambda: {
        **real, "rosidl_runtime_py": ["ros-rosidl-runtime-py"]})
    imported = _imported_distributions()
    assert "ros-rosidl-runtime-py" not in imported
    assert {"numpy", "ros-rclpy"} <= imported


def _requirement_names(requirements) -> dict:
    """name (lower case) -> requirement text."""
    return {re.split(r"[<>=!~;\[ ]", r, maxsplit=1)[0].strip().lower(): r
            for r in requirements}


def test_every_imported_distribution_is_declared():
    """pip install . must bring every module the code imports (setup.py's install_requires, read
    back from the installed metadata), and package.xml must name each for rosdep; the
    mcap-ros2-support pin is the one private_api.py was written for. (The ROS 2 packages come
    from the ROS installation or requirements.txt's wheels, so setup.py leaves them out.)"""
    from railpad_sim.io.private_api import MCAP_ROS2_SUPPORTED
    imported = _imported_distributions()
    assert {"numpy", "mcap", "mcap-ros2-support", "numba", "ros-rclpy"} <= imported, imported
    requires = _requirement_names(importlib.metadata.requires(PACKAGE) or [])
    exec_depends = {e.text.strip() for e in ET.parse(os.path.join(ROOT, "package.xml")).getroot()
                    if e.tag in ("exec_depend", "depend")}
    with open(os.path.join(ROOT, "requirements.txt")) as fh:
        wheels = _requirement_names(line.strip() for line in fh
                                    if line.strip() and not line.startswith("#"))
    for dist in sorted(imported):
        if dist.startswith("ros-"):
            key = dist[4:].replace("-", "_")
        else:
            assert dist in requires, f"setup.py's install_requires lacks {dist}"
            key = "python3-" + {"pyyaml": "yaml"}.get(dist, dist)
        assert key in exec_depends, f"package.xml lacks <exec_depend>{key}</exec_depend>"
        assert dist in wheels, f"requirements.txt lacks {dist}"
    import mcap_ros2
    from packaging.requirements import Requirement
    from packaging.specifiers import SpecifierSet
    for spec in (requires["mcap-ros2-support"], wheels["mcap-ros2-support"]):
        assert Requirement(spec).specifier == SpecifierSet(MCAP_ROS2_SUPPORTED), spec
    assert mcap_ros2.__version__ in SpecifierSet(MCAP_ROS2_SUPPORTED)


def test_private_apis_are_pinned_to_the_tested_releases():
    """constraints.txt pins each distribution whose private API private_api.py uses, to the
    release installed (and tested) here, inside the supported range; make install uses it."""
    from packaging.specifiers import SpecifierSet

    from railpad_sim.io.private_api import MCAP_ROS2_SUPPORTED, PINNED
    pins = {}
    for line in open(os.path.join(ROOT, "constraints.txt")):
        line = line.split("#", 1)[0].strip()
        if line:
            name, _, version = line.partition("==")
            pins[name.strip().lower()] = version.strip()
    assert set(PINNED) <= set(pins), pins
    for name in PINNED:
        assert importlib.metadata.version(name) == pins[name], name
    assert pins["mcap-ros2-support"] in SpecifierSet(MCAP_ROS2_SUPPORTED)
    makefile = open(os.path.join(ROOT, "Makefile")).read()
    assert "-c constraints.txt" in makefile


# ------------------------------------------------------------------------- colcon workspace
def shadow_venv(venv: str, dst: str) -> str:
    """A virtual environment at ``dst`` that holds everything ``venv`` holds (symbolic links)
    except railpad_sim: its package, metadata, ament index entry, share folder and scripts."""
    def excluded(rel):
        base = os.path.basename(rel)
        return (base == PACKAGE or (base.startswith(PACKAGE + "-") and base.endswith(".dist-info"))
                or (rel.startswith("bin" + os.sep) and base in SCRIPTS))
    real = {"bin"}                  # folders rebuilt entry by entry (they hold an exclusion)
    for root, dirs, files in os.walk(venv):
        for name in dirs + files:
            rel = os.path.relpath(os.path.join(root, name), venv)
            if excluded(rel):
                parts = rel.split(os.sep)
                real.update(os.sep.join(parts[:i]) for i in range(1, len(parts)))
        dirs[:] = [d for d in dirs if not os.path.islink(os.path.join(root, d))]

    def build(rel):
        src, out = os.path.join(venv, rel), os.path.join(dst, rel)
        os.makedirs(out, exist_ok=True)
        for name in os.listdir(src):
            r = os.path.normpath(os.path.join(rel, name))
            s = os.path.join(src, name)
            if excluded(r):
                continue
            if r in real:
                build(r)
            elif r == "pyvenv.cfg":
                shutil.copy(s, os.path.join(out, name))
            elif rel == "bin" and not name.startswith("python"):
                continue            # scripts whose shebang names the other venv
            elif os.path.islink(s) and not os.path.isabs(os.readlink(s)):
                os.symlink(os.readlink(s), os.path.join(out, name))    # lib64 -> lib
            else:
                os.symlink(s, os.path.join(out, name))
    build("")
    colcon = os.path.join(dst, "bin", "colcon")
    with open(colcon, "w") as fh:
        fh.write(f"#!{os.path.join(dst, 'bin', 'python')}\nimport sys\n"
                 "from colcon_core.command import main\nsys.exit(main())\n")
    os.chmod(colcon, 0o755)
    return dst


colcon_available = pytest.mark.skipif(
    importlib.util.find_spec("colcon_core") is None, reason="colcon not installed")


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    """A colcon workspace with railpad_sim built in it, on a venv without railpad_sim; returns
    (workspace, run) where ``run(cmd)`` runs ``cmd`` with ``install/setup.bash`` sourced."""
    tmp = tmp_path_factory.mktemp("colcon")
    venv = shadow_venv(sys.prefix, str(tmp / "venv"))
    # the workspace's own environment: nothing inherited from a sourced install (under
    # colcon test, PYTHONPATH holds install/railpad_sim, which is not the venv's)
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("AMENT_", "COLCON_", "PYTHON", "CMAKE_PREFIX"))
           and k not in ("VIRTUAL_ENV",)}
    env.update(VIRTUAL_ENV=venv, AMENT_PREFIX_PATH=venv,
               PATH=os.pathsep.join([os.path.join(venv, "bin"), "/usr/bin", "/bin"]))
    check = subprocess.run([os.path.join(venv, "bin", "python"), "-c", "import railpad_sim"],
                           cwd=str(tmp), env=env, capture_output=True, text=True)
    assert check.returncode != 0, "the workspace's venv must not hold railpad_sim"
    ws = tmp / "ws"
    shutil.copytree(ROOT, ws / "src" / PACKAGE, ignore=shutil.ignore_patterns(
        ".git", ".venv", "build", "install", "log", "out", "*.egg-info", "__pycache__",
        ".pytest_cache"))

    def run(cmd: str, timeout=600, cwd=None):
        return subprocess.run(["bash", "-c", f"source {ws}/install/setup.bash && {cmd}"],
                              cwd=str(cwd or tmp), env=env, capture_output=True, text=True,
                              timeout=timeout)
    p = subprocess.run(["colcon", "build", "--packages-select", PACKAGE], cwd=ws, env=env,
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stdout + p.stderr
    return ws, run


@colcon_available
def test_colcon_build_installs_executables_and_index(workspace):
    ws, run = workspace
    lib = ws / "install" / PACKAGE / "lib" / PACKAGE
    for name in EXECUTABLES:
        assert (lib / name).exists(), f"{name} missing from {lib}: ros2 run could not find it"
    share = ws / "install" / PACKAGE / "share"
    assert (share / "ament_index" / "resource_index" / "packages" / PACKAGE).exists()
    for f in ("launch/sweep.launch.py", "launch/track.launch.py",
              "launch/track_lifecycle.launch.py", "config/track.yaml",
              "config/railpad_sim.rviz", "config/foxglove_layout.json", "package.xml"):
        assert (share / PACKAGE / f).is_file(), f
    q = run("python -c 'from ament_index_python.packages import get_package_share_directory "
            "as g; import railpad_sim; print(g(\"railpad_sim\")); print(railpad_sim.__file__)'")
    assert q.returncode == 0, q.stderr
    share_dir, module = q.stdout.split()
    assert share_dir.startswith(str(ws / "install")) and module.startswith(str(ws / "install"))
    # package data: the vehicle library ships with the installed package
    v = run(f"{lib / 'railpad-sim'} vehicle manchester_passenger y25_freight_wagon --json")
    assert v.returncode == 0, v.stderr
    names = [d["name"] for d in json.loads(v.stdout)["vehicles"]]
    assert names == ["manchester_passenger", "y25_freight_wagon"]


@colcon_available
def test_sweep_in_a_colcon_workspace(workspace, tmp_path):
    """What ``ros2 run railpad_sim railpad-sim sweep --out o`` runs: the workspace's own
    railpad-sim, which finds track_node and sweep_node beside it (not on PATH); then analyze."""
    ws, run = workspace
    exe = ws / "install" / PACKAGE / "lib" / PACKAGE / "railpad-sim"
    out = tmp_path / "o"
    p = run(f"{exe} sweep --out {out} --load 0 --freq 100 200 --timeout 60", cwd=tmp_path)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "sweep finished: 2 of 2 points" in p.stderr, p.stderr
    for name in ("sweep.mcap", "receptance.png", "receptance.csv"):
        assert (out / name).is_file(), name
    a = run(f"{exe} analyze {out / 'sweep.mcap'} --json", cwd=tmp_path)
    assert a.returncode == 0, a.stderr
    assert '"settled": true' in a.stdout


@colcon_available
def test_colcon_test_runs_the_workspace_executables(workspace):
    """``colcon test`` runs the suite from the source folder with the workspace sourced: the
    tests that start executables find them under install/railpad_sim/lib/railpad_sim."""
    ws, run = workspace
    tests = ["test/test_cli.py::test_static_json_reproduces_table1_row",
             "test/test_track_node.py::test_signals_end_the_node_cleanly"]
    p = run(f"cd {ws} && colcon test --packages-select {PACKAGE} --pytest-args "
            + " ".join(tests) + f" && colcon test-result --test-result-base build/{PACKAGE}")
    assert p.returncode == 0, p.stdout + p.stderr
    assert re.search(r"\b3 tests, 0 errors, 0 failures", p.stdout), p.stdout


@colcon_available
def test_colcon_test_of_this_file_in_a_sourced_workspace(workspace):
    """This file's own tests under ``colcon test``, as a ROS user runs them: install/setup.bash
    sourced, so PYTHONPATH holds install/railpad_sim and rosidl_runtime_py may be installed;
    the workspace fixture (a workspace built from inside one) and the dependency checks pass."""
    ws, run = workspace
    tests = [f"test/test_package.py::{name}" for name in (
        "test_every_imported_distribution_is_declared", "test_optional_imports_are_not_required",
        "test_colcon_build_installs_executables_and_index")]
    p = run(f"cd {ws} && echo PYTHONPATH=$PYTHONPATH && colcon test --packages-select {PACKAGE} "
            f"--pytest-args {' '.join(tests)} && "
            f"colcon test-result --test-result-base build/{PACKAGE}")
    assert re.search(r"PYTHONPATH=\S*install/railpad_sim", p.stdout), p.stdout
    assert p.returncode == 0, p.stdout + p.stderr
    assert re.search(r"\b3 tests, 0 errors, 0 failures", p.stdout), p.stdout


def test_the_version_is_written_in_package_xml_only():
    """setup.py, the installed metadata and ``railpad_sim.__version__`` (source tree and
    installed copy) all give package.xml's version, and no other file writes it."""
    import railpad_sim
    version = ET.parse(os.path.join(ROOT, "package.xml")).getroot().findtext("version").strip()
    assert re.fullmatch(r"\d+\.\d+\.\d+", version), version
    assert railpad_sim.__version__ == version
    assert importlib.metadata.version(PACKAGE) == version, "reinstall: pip install ."
    p = subprocess.run([sys.executable, "setup.py", "--version"], cwd=ROOT, capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 0 and p.stdout.split()[-1] == version, p.stdout + p.stderr
    installed = subprocess.run([sys.executable, "-c", "import railpad_sim; "
                                "print(railpad_sim.__file__, railpad_sim.__version__)"],
                               cwd="/", capture_output=True, text=True, timeout=60)
    where, got = installed.stdout.split()
    assert os.path.dirname(where) != os.path.join(ROOT, PACKAGE), "not the installed copy"
    assert got == version, installed.stdout
    for name in ("setup.py", os.path.join("railpad_sim", "__init__.py")):
        with open(os.path.join(ROOT, name)) as fh:
            assert version not in fh.read(), f"{name} writes the version {version} itself"
