"""benchmarks/pool_sweeps.py: a rerun of one variant pooled with an older study's other runs,
only where every new episode and reference pool is the old one."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest
from test_report import _write

from testbed.app.report.runs import load_runs
from testbed.app.report.tables import build_groups

SPEC = importlib.util.spec_from_file_location(
    "pool_sweeps", Path(__file__).resolve().parents[1] / "benchmarks" / "pool_sweeps.py")
pool_sweeps = importlib.util.module_from_spec(SPEC)
SPEC.loader.exec_module(pool_sweeps)


def _study(tmp_path):
    for seed in range(3):
        for variant, value in (("fastslam1", 1.0 + seed), ("hybrid", 3.0 + seed)):
            _write(tmp_path / "old", variant, seed, value, reference_mc_pose_m=0.5 + seed)
        # the rerun: another simulator version (condition), the same episodes and pools
        _write(tmp_path / "new", "hybrid", seed, 2.0 + seed, condition="c2",
               episode=f"c1-episode-{seed}", reference_mc_pose_m=0.5 + seed)


def test_the_rerun_replaces_the_old_runs_of_its_variant(tmp_path):
    _study(tmp_path)
    line = pool_sweeps.pool([tmp_path / "old"], [tmp_path / "new"], {"hybrid"},
                            tmp_path / "pooled")
    assert line.startswith("pooled 3 old and 3 new runs")
    (g,) = build_groups(load_runs([tmp_path / "pooled"]))
    hybrid = [r.metrics["rmse_pose_m"] for rs in g.runs["hybrid"].values() for r in rs]
    assert sorted(hybrid) == [2.0, 3.0, 4.0] and len(g.runs["fastslam1"]) == 3


@pytest.mark.parametrize("key, value, why", [("episode_sha256", "another", "episode"),
                                             ("reference_mc_pose_m", 9.0, "reference pool")])
def test_a_rerun_on_other_episodes_or_references_is_refused(tmp_path, key, value, why):
    _study(tmp_path)
    path = next((tmp_path / "new").glob("hybrid-1-*/metrics.json"))
    m = json.loads(path.read_text())
    m[key] = value
    path.write_text(json.dumps(m))
    with pytest.raises(SystemExit, match=f"seed 1: its {why} is not the old one"):
        pool_sweeps.pool([tmp_path / "old"], [tmp_path / "new"], {"hybrid"},
                         tmp_path / "pooled")
    assert not (tmp_path / "pooled").exists()
