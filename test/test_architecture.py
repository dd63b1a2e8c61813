"""The package's architecture: the import-linter contracts hold, no import cycle (imports inside
functions counted), in-function imports only for optional heavy dependencies, small modules."""
import ast
import os
import subprocess
import sys

import grimp
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PKG = os.path.join(ROOT, "railpad_sim")

#: the compiled kernels may be long (one numba function each, inlined helpers); every other
#: module stays under this many lines
MAX_LINES = 700
KERNELS = {"solve/backends/compiled.py", "solve/backends/fast.py"}
#: modules a function may import lazily: heavy or optional (plots, data frames, ROS message
#: packages, numba's internals, mcap's seeking reader), or a system library
LAZY_OK = ("matplotlib", "pandas", "rclpy", "std_msgs", "geometry_msgs", "diagnostic_msgs",
           "rosidl_runtime_py", "ament_index_python", "mcap", "mcap_ros2", "numba", "ctypes",
           "xml", "importlib")


def _graph():
    sys.path.insert(0, ROOT)
    try:
        return grimp.build_graph("railpad_sim", include_external_packages=False)
    finally:
        sys.path.remove(ROOT)


def _cycles(graph) -> list:
    """Strongly connected components of more than one module (Tarjan, iterative)."""
    index, low, on, stack, out = {}, {}, set(), [], []
    counter = 0
    for root in sorted(graph.modules):
        if root in index:
            continue
        work = [(root, iter(sorted(graph.find_modules_directly_imported_by(root))))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph.find_modules_directly_imported_by(w)))))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
    return out


def test_cycle_finder_finds_a_cycle():
    """The finder itself, on a graph with one cycle of three and a tail."""
    g = grimp.ImportGraph()
    for m in ("p", "p.a", "p.b", "p.c", "p.d"):
        g.add_module(m)
    for a, b in (("p.a", "p.b"), ("p.b", "p.c"), ("p.c", "p.a"), ("p.d", "p.a")):
        g.add_import(importer=a, imported=b)
    assert _cycles(g) == [["p.a", "p.b", "p.c"]]


def test_no_import_cycle():
    assert _cycles(_graph()) == []


def test_import_linter_contracts_hold():
    exe = os.path.join(os.path.dirname(sys.executable), "lint-imports")
    if not os.path.exists(exe):
        pytest.skip("import-linter not installed (requirements.txt installs it)")
    p = subprocess.run([exe, "--config", os.path.join(ROOT, ".importlinter")], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-2000:]
    assert "0 broken" in p.stdout


def _modules():
    for dirpath, _, files in os.walk(PKG):
        for f in files:
            if f.endswith(".py"):
                path = os.path.join(dirpath, f)
                yield os.path.relpath(path, PKG).replace(os.sep, "/"), path


def test_top_level_holds_only_init_and_errors():
    top = sorted(f for f in os.listdir(PKG) if f.endswith(".py"))
    assert top == ["__init__.py", "errors.py"]


def test_modules_are_small():
    long = {rel: n for rel, path in _modules()
            if (n := sum(1 for _ in open(path, encoding="utf-8"))) > MAX_LINES
            and rel not in KERNELS}
    assert long == {}


def test_imports_inside_functions_only_for_heavy_optional_dependencies():
    """An import inside a function defers a heavy or optional dependency, nothing else: not the
    package's own modules (the layers make every such import safe at the top)."""
    found = []
    for rel, path in _modules():
        if rel == "__init__.py":
            continue            # the package's lazy attribute access to the API (PEP 562)
        tree = ast.parse(open(path, encoding="utf-8").read())
        for fn in ast.walk(tree):
            if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            for node in ast.walk(fn):
                if isinstance(node, ast.ImportFrom):
                    name = "." if node.level else (node.module or "")
                elif isinstance(node, ast.Import):
                    name = node.names[0].name
                else:
                    continue
                if name.split(".")[0] not in LAZY_OK:
                    found.append(f"{rel}:{node.lineno} {name}")
    assert sorted(set(found)) == []
