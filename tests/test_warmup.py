"""Compile ahead (hybridslam.warmup): a warm-up process fills an empty numba cache so that the
filter compiles nothing, starts nothing once the cache is warm, and fails harmlessly.

The cold cache is a fresh ``NUMBA_CACHE_DIR``, which numba reads at import: the checks run in
a Python process of their own.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

from hybridslam.warmup import CompileAhead

SCRIPT = textwrap.dedent("""
    import json, sys
    from numba.core import event
    from hybridslam.warmup import CompileAhead, kernels_cached
    from hybridslam.estimators import run_variant
    from hybridslam.synthetic import simulate_episode, square_world
    import numpy as np

    # 300 particles: a block of 10 steps draws 6000 normals, past normals.FAST_FROM, so the
    # compiled ziggurat must be in the cache too
    spec = {"proposal": "fastslam1", "particles": 300}
    out = {"cold": kernels_cached(spec)}
    bad = CompileAhead({"proposal": "no_such_proposal"})
    out["bad_started"] = bad.started
    bad.wait()
    ahead = CompileAhead(spec)
    out["started"] = ahead.started
    ahead.wait()
    out["warm"] = kernels_cached(spec)
    out["second_started"] = CompileAhead(spec).started
    compiled = []

    class Compiles(event.Listener):
        def on_start(self, e):
            pass

        def on_end(self, e):
            fn = e.data["dispatcher"].py_func
            if fn.__module__.startswith("hybridslam"):
                compiled.append(fn.__qualname__)

    event.register("numba:compile", Compiles())
    rng = np.random.default_rng(9)
    landmarks, waypoints = square_world(40, 70, rng)
    run_variant(simulate_episode(landmarks, waypoints, rng).window(0, 800), spec, 1)
    out["compiled_by_the_filter"] = compiled
    print(json.dumps(out))
""")


def test_a_warm_up_fills_an_empty_cache_and_the_filter_then_compiles_nothing(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    proc = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["cold"] is False and out["started"] is True
    assert out["warm"] is True and out["second_started"] is False
    assert out["compiled_by_the_filter"] == []
    # the failed warm-up said so in one line and changed nothing else
    assert out["bad_started"] is True
    assert "compile ahead: the warm-up failed" in proc.stderr
    assert "no_such_proposal" in proc.stderr


def test_nothing_starts_when_disabled_or_for_a_baseline():
    assert not CompileAhead({"proposal": "fastslam1"}, enabled=False).started
    assert not CompileAhead({"kind": "ekf_slam"}).started
    assert CompileAhead({"kind": "ekf_slam"}).wait() == 0.0


def test_the_ziggurat_marks_a_warm_cache_only_where_something_compiles_it(monkeypatch):
    # with unknown tables the fast path never runs, nothing compiles the ziggurat, and a mark
    # on it would start a warm-up on every run
    from hybridslam import normals
    from hybridslam.warmup import marking_kernels

    spec = {"proposal": "fastslam1"}
    assert normals._decode in marking_kernels(spec)
    monkeypatch.setattr(normals, "_TABLES_SHA256", "0" * 64)
    assert normals._decode not in marking_kernels(spec)
