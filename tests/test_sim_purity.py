"""testbed.sim never imports Hydra, omegaconf, matplotlib or the app (testbed.app).

Two checks: every ``import`` statement in testbed/sim (also those inside functions) by an AST
scan, and what importing each module really loads, in a fresh interpreter."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

import testbed.sim

SIM = Path(testbed.sim.__file__).resolve().parent
FORBIDDEN = ("hydra", "omegaconf", "matplotlib", "testbed.app")
MODULES = sorted(p.stem for p in SIM.glob("*.py") if p.stem != "__init__")


def _forbidden(name: str) -> bool:
    return any(name == f or name.startswith(f + ".") for f in FORBIDDEN)


def _imported_names(path: Path) -> list[str]:
    names = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolve against testbed.sim
                base = ["testbed", "sim"][: max(0, 3 - node.level)]
                names.append(".".join([*base, node.module or ""]).rstrip("."))
            else:
                names.append(node.module)
    return names


def test_the_scan_sees_every_module():
    assert {"world", "robot", "sensor", "odometry", "controller", "worlds", "simulate",
            "estimator"} <= set(MODULES)
    assert _forbidden("omegaconf.dictconfig") and _forbidden("testbed.app")
    assert not _forbidden("hydrax") and not _forbidden("testbed.sim")


@pytest.mark.parametrize("module", ["__init__", *MODULES])
def test_no_import_statement_names_the_app_side(module):
    names = _imported_names(SIM / f"{module}.py")
    assert names or module == "__init__", module
    bad = [n for n in names if _forbidden(n)]
    assert not bad, f"testbed/sim/{module}.py imports {bad}"


@pytest.mark.parametrize("module", MODULES)
def test_importing_loads_none_of_them(module):
    code = (f"import json, sys; import testbed.sim.{module}; "
            "print(json.dumps(sorted(sys.modules)))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, check=True)
    loaded = json.loads(proc.stdout)
    assert f"testbed.sim.{module}" in loaded
    bad = [m for m in loaded if _forbidden(m)]
    assert not bad, f"import testbed.sim.{module} loads {bad}"
