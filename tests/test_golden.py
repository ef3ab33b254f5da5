"""Golden metrics: every case of ``tests/golden/cases.py`` gives, bit for bit, the metrics
recorded in ``tests/golden/metrics.json`` (timings and paths aside). A refactoring or a speed-up
must not change a number; a change meant to alter one re-records that case and says why."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "golden"))
import cases as golden_cases  # noqa: E402

GOLDEN = golden_cases.load_golden()


@pytest.fixture(scope="module")
def fresh(tmp_path_factory):
    """Runs every case once, in order (the replays read the episodes the sim cases wrote), in a
    child process with the numerical libraries' CPU dispatch pinned (cases.pinned_env)."""
    workdir = tmp_path_factory.mktemp("golden")
    out = workdir / "fresh.json"
    proc = golden_cases.run_pinned(["--dump", str(out), str(workdir)], timeout=1800)
    assert proc.returncode == 0, f"the golden cases failed:\n{proc.stdout}\n{proc.stderr}"
    return json.loads(out.read_text())


def test_the_pinned_child_takes_the_baseline_code_path(tmp_path):
    code = ("import numpy; from numpy._core._multiarray_umath import __cpu_dispatch__, "
            "__cpu_features__; print(sum(__cpu_features__[f] for f in __cpu_dispatch__))")
    proc = subprocess.run([sys.executable, "-c", code], env=golden_cases.pinned_env(),
                          capture_output=True, text=True, check=True)
    assert proc.stdout.strip() == "0"


def _differences(expected, actual, path=""):
    if isinstance(expected, dict) and isinstance(actual, dict):
        out = []
        for key in sorted(set(expected) | set(actual)):
            if key not in actual or key not in expected:
                out.append(f"{path}{key}: only in {'golden' if key in expected else 'fresh'}")
            else:
                out += _differences(expected[key], actual[key], f"{path}{key}.")
        return out
    if isinstance(expected, float) and isinstance(actual, float):
        same = expected == actual or (math.isnan(expected) and math.isnan(actual))
    else:
        same = expected == actual
    return [] if same else [f"{path.rstrip('.')}: golden {expected!r}, fresh {actual!r}"]


@pytest.mark.sim
@pytest.mark.parametrize("name", sorted(GOLDEN))
def test_golden_metrics_unchanged(name, fresh, request):
    if name.startswith("mrclam/"):
        request.getfixturevalue("mrclam_dir")  # skips (fails on CI) without the dataset
    assert name in fresh, f"case {name} is in the golden set but no longer defined"
    diff = _differences(GOLDEN[name], fresh[name])
    assert not diff, f"{name} changed:\n  " + "\n  ".join(diff)


def test_every_case_is_recorded(tmp_path):
    missing = set(golden_cases.cases(tmp_path)) - set(GOLDEN)
    assert not missing, f"cases without golden metrics (record them): {sorted(missing)}"
