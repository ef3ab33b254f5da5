"""Every benchmark script imports only what the project still has.

The scripts are run by hand (they print the figures of docs/), so nothing else notices when a
refactor moves a name they import; ``real_data_figure.py`` once imported a function from a
module it had left, and the README's MRCLAM table went stale behind it. Read statically from
each script's syntax tree: importing the scripts would run some of them.
"""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

BENCHMARKS = sorted((Path(__file__).resolve().parents[1] / "benchmarks").rglob("*.py"))
PROJECT = ("hybridslam", "testbed")


def _project_imports(path: Path):
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module \
                and node.module.split(".")[0] in PROJECT:
            yield node.lineno, node.module, [a.name for a in node.names]
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] in PROJECT:
                    yield node.lineno, a.name, []


@pytest.mark.parametrize("path", BENCHMARKS, ids=lambda p: p.name)
def test_a_benchmark_imports_names_that_exist(path):
    missing = []
    for line, module, names in _project_imports(path):
        try:
            mod = importlib.import_module(module)
        except ImportError as err:
            missing.append(f"line {line}: module {module} ({err})")
            continue
        missing += [f"line {line}: {module}.{n}" for n in names
                    if n != "*" and not hasattr(mod, n)
                    and importlib.util.find_spec(f"{module}.{n}") is None]
    assert not missing, f"{path.name} imports what the project no longer has: {missing}"


def test_the_check_reads_the_scripts():
    assert len(BENCHMARKS) > 20
    found = list(_project_imports(next(p for p in BENCHMARKS if p.name == "real_data_figure.py")))
    assert ("testbed.app.sources", ["episode_from_dataset"]) in [(m, n) for _, m, n in found]
