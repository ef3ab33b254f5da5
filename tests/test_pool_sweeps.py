"""benchmarks/pool_sweeps.py: a rerun of one variant pooled with an older study's other runs,
only where every new episode and reference pool is the old one."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest
from test_report import _write

from testbed.app.report.runs import job_status, load_runs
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


def _as_sweeps(tmp_path):
    """_study's folders as Hydra sweeps: a multirun.yaml each, and each job's overrides."""
    for name, variants in (("old", "fastslam1,hybrid"), ("new", "hybrid")):
        (tmp_path / name / "multirun.yaml").write_text(
            "hydra:\n  overrides:\n    task: []\n  sweeper:\n    params:\n"
            f"      variant: {variants}\n      seed: 0,1,2\n")
        for mj in (tmp_path / name).glob("*/metrics.json"):
            m = json.loads(mj.read_text())
            (mj.parent / ".hydra").mkdir()
            (mj.parent / ".hydra" / "overrides.yaml").write_text(
                f"- variant={m['variant']}\n- seed={m['seed']}\n")


def test_the_pooled_folder_lists_its_jobs_so_its_report_checks_them(tmp_path):
    # the pooled report used to say UNCHECKED: no multirun.yaml was copied
    _study(tmp_path)
    _as_sweeps(tmp_path)
    line = pool_sweeps.pool([tmp_path / "old"], [tmp_path / "new"], {"hybrid"},
                            tmp_path / "pooled")
    assert line.endswith("all 6 pooled jobs listed by the sweeps' multirun.yaml)")
    status = job_status([tmp_path / "pooled"])
    assert status.expected == 6 and status.complete and not status.unchecked
    # the old sweep's copy lists its fastslam1 jobs only: the replaced ones are not pooled
    assert "variant: fastslam1\n" in (tmp_path / "pooled" / "old" / "multirun.yaml").read_text()
    # without multirun.yaml (test_the_rerun_replaces_the_old_runs_of_its_variant) it says so
    (tmp_path / "new" / "multirun.yaml").unlink()
    line = pool_sweeps.pool([tmp_path / "old"], [tmp_path / "new"], {"hybrid"},
                            tmp_path / "pooled2")
    assert line.endswith("jobs unchecked: a sweep has no multirun.yaml)")
    assert not list((tmp_path / "pooled2").rglob("multirun.yaml"))


@pytest.mark.parametrize("sweep, variant, refused", [("new", "hybrid", True),
                                                     ("old", "fastslam1", True),
                                                     ("old", "hybrid", False)])
def test_a_sweep_with_a_failed_job_is_refused_before_anything_is_copied(tmp_path, sweep,
                                                                         variant, refused):
    # a failed job of a pooled sweep silently changed the pooled mean; an old job of a
    # replaced variant does not matter, its runs are not pooled
    _study(tmp_path)
    _as_sweeps(tmp_path)
    job = next((tmp_path / sweep).glob(f"{variant}-1-*"))
    (job / "metrics.json").unlink()
    (job / "run_status.json").write_text('{"status": "failed", "error": "killed"}')
    args = ([tmp_path / "old"], [tmp_path / "new"], {"hybrid"}, tmp_path / "pooled")
    if not refused:
        assert "all 6 pooled jobs" in pool_sweeps.pool(*args)
        return
    with pytest.raises(SystemExit, match=rf"'{tmp_path / sweep}': jobs: INCOMPLETE: 1 of \d "
                       rf"jobs failed or missing: #\d failed \(variant={variant} seed=1\)"):
        pool_sweeps.pool(*args)
    assert not (tmp_path / "pooled").exists()


def test_added_runs_join_the_old_ones_and_a_repeat_is_refused(tmp_path):
    _study(tmp_path)
    for seed in range(3):  # FastSLAM 1.0 on another filter seed of the same episodes
        _write(tmp_path / "more", "fastslam1", seed, 9.0, filter_seed=7, condition="c2",
               episode=f"c1-episode-{seed}", reference_mc_pose_m=0.5 + seed)
    line = pool_sweeps.pool([tmp_path / "old"], [tmp_path / "new", tmp_path / "more"],
                            {"hybrid"}, tmp_path / "pooled", add={"fastslam1"})
    assert line.startswith("pooled 3 old and 6 new runs")
    (g,) = build_groups(load_runs([tmp_path / "pooled"]))
    assert sorted(len(rs) for rs in g.runs["fastslam1"].values()) == [2, 2, 2]
    # a new run of a kept run's variant, episode and filter seed: refused, nothing kept
    _write(tmp_path / "again", "fastslam1", 1, 9.0, filter_seed=1, condition="c2",
           episode="c1-episode-1", reference_mc_pose_m=1.5)
    with pytest.raises(SystemExit, match="make no report: two runs of fastslam1 on one episode"):
        pool_sweeps.pool([tmp_path / "old"], [tmp_path / "again"], {"hybrid"},
                         tmp_path / "pooled2", add={"fastslam1"})
    assert not (tmp_path / "pooled2").exists()
    # a run the report labels apart (another setting of the added variant) is no repeat
    _write(tmp_path / "other", "fastslam1", 1, 9.0, filter_seed=1, condition="c2",
           episode="c1-episode-1", reference_mc_pose_m=1.5)
    other = next((tmp_path / "other").iterdir())
    (other / ".hydra").mkdir()
    (other / ".hydra" / "overrides.yaml").write_text("- variant=fastslam1\n- seed=1\n"
                                                     "- variant.resample_threshold=0.5\n")
    pool_sweeps.pool([tmp_path / "old"], [tmp_path / "other"], {"hybrid"},
                     tmp_path / "pooled4", add={"fastslam1"})
    assert any("resample_threshold" in lab for g in build_groups(load_runs(
        [tmp_path / "pooled4"])) for lab in g.runs)
    with pytest.raises(SystemExit, match="neither a --replace nor an --add"):
        pool_sweeps.pool([tmp_path / "old"], [tmp_path / "more"], {"hybrid"},
                         tmp_path / "pooled3")
