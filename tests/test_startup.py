"""Start-up cost of the command-line tools: every ``hybridslam-run`` process (each job of a
sweep launched by joblib, submitit or Ray, each bad command line) pays its imports, so the
entry point must not pull in the heavy parts of scipy that a run does not need."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import testbed.app.config as app_config

ROOT = Path(app_config.__file__).resolve().parents[2]
#: about a second each at start-up on a 2 GHz core; imported where they are used
HEAVY = ("scipy.stats", "scipy.optimize")


def test_the_entry_point_imports_neither_scipy_stats_nor_scipy_optimize():
    code = ("import sys, testbed.app.run; "
            f"print(' '.join(m for m in {HEAVY!r} if m in sys.modules))")
    path = os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])
    env = dict(os.environ, PYTHONPATH=path)
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          timeout=120, check=True)
    assert proc.stdout.strip() == "", f"imported at start-up: {proc.stdout.strip()}"
