"""The architecture as the code has it: layers without upward arrows, no import cycles, every
subpackage saying what it holds and may import, no private names across modules, short
functions."""

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import grimp
import pytest

import semiactive

SRC = Path(semiactive.__file__).parent
ROOT = Path(__file__).resolve().parents[1]
LAYERS = ("core", "io", "models", "analysis", "control", "sim", "ident", "studies", "cli")
"""Bottom to top, as pyproject's import-linter contract orders them (``sim`` and ``ident`` side
by side)."""

COMPILED = {"sim/loop.py::run_chunk", "sim/batch.py::_block", "sim/vehicle_batch.py::_block"}
"""Compiled kernels exempt from the length limit (one loop each, kept whole for numba)."""


@pytest.fixture(scope="module")
def graph():
    return grimp.build_graph("semiactive")


def test_the_layers_contract_is_kept():
    """import-linter's ``lint-imports`` (beside this Python) on pyproject's contract."""
    exe = Path(sys.executable).parent / "lint-imports"
    out = subprocess.run([str(exe), "--no-cache"], cwd=ROOT, capture_output=True, text=True,
                         timeout=120)  # fmt: skip
    assert out.returncode == 0, out.stdout[-3000:]
    assert "1 kept, 0 broken" in out.stdout


def test_every_layer_is_a_subpackage_that_says_what_it_may_import():
    for name in LAYERS:
        doc = importlib.import_module(f"semiactive.{name}").__doc__ or ""
        assert "May import" in doc, f"semiactive.{name} does not say what it may import"
    found = {p.name for p in SRC.iterdir() if (p / "__init__.py").exists()}
    assert found - {"data"} == set(LAYERS)
    assert sorted(p.name for p in SRC.glob("*.py")) == ["__init__.py"]


def test_no_import_cycles(graph):
    """No module reaches itself through imports, inside functions included (Tarjan's strongly
    connected components of the module graph, each of size one)."""
    mods = sorted(m for m in graph.modules if m.startswith("semiactive."))
    edges = {m: sorted(d for d in graph.find_modules_directly_imported_by(m)
                       if d.startswith("semiactive.")) for m in mods}  # fmt: skip
    index, low, stack, on, cycles = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for m in mods:
        if m not in index:
            visit(m)
    assert cycles == []


def _modules():
    return sorted(SRC.rglob("*.py"))


def test_no_private_name_is_imported_across_modules():
    bad = []
    for path in _modules():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("semiactive"):
                bad += [f"{path.relative_to(SRC)}: {a.name}" for a in node.names
                        if a.name.startswith("_") and a.name != "__version__"]  # fmt: skip
    assert bad == []


def test_no_function_is_longer_than_120_lines_but_compiled_kernels():
    """Lines of code from the ``def`` to the end, the docstring not counted (a long docstring
    documents, it does not make the code harder to follow)."""
    long = []
    for path in _modules():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                n = node.end_lineno - node.lineno + 1
                first = node.body[0]
                if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                    n -= first.end_lineno - first.lineno + 1
                name = f"{path.relative_to(SRC)}::{node.name}"
                if n > 120 and name not in COMPILED:
                    long.append(f"{name} ({n} lines)")
    assert long == []


def test_the_version_is_one_number_everywhere():
    """pyproject's version is the citation's and the changelog's newest entry's (a sweep is
    resumed only by the version that started it, so the number must move with the code)."""
    import re
    import tomllib

    version = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    cff = re.search(r"^version: (\S+)$", (ROOT / "CITATION.cff").read_text(), re.M)
    newest = re.search(r"^## (\S+) \(", (ROOT / "CHANGELOG.md").read_text(), re.M)
    assert cff and newest and cff.group(1) == newest.group(1) == version
