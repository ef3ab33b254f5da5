"""A real sweep through the cache and the report: 2 variants x 3 seeds x 2 filter seeds on
``simple``; summary.csv recomputed independently from the runs' metrics.json; cache hits seen in
the runs' output; sweeps on different noise never paired; failed and missing jobs listed first.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

import testbed

ROOT = Path(testbed.__file__).resolve().parents[1]


def _env(cache_dir: Path) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    env["HYBRIDSLAM_CACHE_DIR"] = str(cache_dir)
    return env


def sweep(folder: Path, cache_dir: Path, *overrides, check=True):
    proc = subprocess.run(
        [sys.executable, "-m", "testbed.app.run", "-m", "world=simple", "variant.particles=15",
         "plots=false", "progress=false", "cache=true", f"hydra.sweep.dir={folder}",
         *overrides], cwd=folder.parent, env=_env(cache_dir), capture_output=True, text=True,
        timeout=300)
    if check and proc.returncode != 0:
        raise AssertionError(f"exit {proc.returncode}\n{proc.stdout}\n{proc.stderr}")
    return proc


def report(*args):
    return subprocess.run([sys.executable, "-m", "testbed.app.report", *map(str, args)],
                          capture_output=True, text=True, timeout=300,
                          env=_env(Path("/nonexistent")))


@pytest.fixture(scope="module")
def base_sweep(tmp_path_factory):
    """fastslam1 (outer loop) then fastslam2, seeds 0-2, filter seeds 0-1, one cache."""
    tmp = tmp_path_factory.mktemp("sweep")
    proc = sweep(tmp / "base", tmp / "cache", "variant=fastslam1,fastslam2", "seed=0,1,2",
                 "filter_seed=0,1")
    return tmp, proc


def _metrics(folder: Path) -> list[dict]:
    return [json.loads(p.read_text()) for p in sorted(folder.rglob("metrics.json"))]


@pytest.mark.sim
def test_the_cache_simulates_each_episode_once_and_the_second_variant_hits(base_sweep):
    tmp, proc = base_sweep
    runs = _metrics(tmp / "base")
    assert len(runs) == 12
    status = {(m["variant"], m["seed"], m["filter_seed"]): m["cache"] for m in runs}
    # fastslam1 runs first: its filter seed 0 simulates, everything after loads the episode
    assert [status[("fastslam1", s, 0)] for s in range(3)] == ["miss"] * 3
    assert all(status[("fastslam2", s, f)] == "hit" for s in range(3) for f in range(2))
    assert proc.stdout.count("episode cache: hit") == 9
    assert proc.stdout.count("episode cache: miss") == 3
    hits = [m for m in runs if m["cache"] == "hit"]
    assert all(m["physics_wall_s"] == 0.0 and m["simulation_skipped_wall_s"] > 0 for m in hits)
    assert all(m["waypoints_reached"] is True for m in runs)  # the stored outcome is reported
    assert all(m["filter_cpu_us_per_step"] > 0 for m in runs)
    # one episode per seed, shared by every variant and filter seed; filter seeds differ
    for s in range(3):
        of_seed = [m for m in runs if m["seed"] == s]
        assert len({m["episode_sha256"] for m in of_seed}) == 1
        assert len({m["episode_key"] for m in of_seed}) == 1
        fs1 = {m["filter_seed"]: m["rmse_pose_m"] for m in of_seed if m["variant"] == "fastslam1"}
        assert fs1[0] != fs1[1]
    assert len({m["condition_key"] for m in runs}) == 1


def _independent(runs, variant, metric, episodes):
    """Per-episode mean over filter seeds, in the given episode order."""
    return np.array([np.mean([m[metric] for m in runs if m["variant"] == variant
                              and m["episode_sha256"] == e]) for e in episodes])


@pytest.mark.sim
def test_summary_csv_agrees_with_the_runs(base_sweep):
    tmp, _ = base_sweep
    proc = report(tmp / "base", "--out", tmp / "rep1")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines()[0] == "jobs: all 12 jobs of the sweep(s) done"
    assert proc.stdout == (tmp / "rep1" / "summary.md").read_text()
    for kind in ("rmse", "paired", "nees", "runs", "pareto"):
        assert (tmp / "rep1" / "figures" / f"simple_{kind}.png").stat().st_size > 1000
    rows = list(csv.DictReader((tmp / "rep1" / "summary.csv").open()))
    runs = _metrics(tmp / "base")
    episodes = sorted({m["episode_sha256"] for m in runs})
    checked = 0
    for metric in ("rmse_pose_m", "rmse_landmarks_m"):
        base = _independent(runs, "fastslam1", metric, episodes)
        other = _independent(runs, "fastslam2", metric, episodes)
        for variant, x in (("fastslam1", base), ("fastslam2", other)):
            (row,) = [r for r in rows if r["variant"] == variant and r["metric"] == metric]
            assert int(row["n_episodes"]) == 3 and int(row["n_runs"]) == 6
            margin = stats.t.ppf(0.975, 2) * np.std(x, ddof=1) / np.sqrt(3)
            assert float(row["mean"]) == pytest.approx(np.mean(x), rel=1e-12)
            assert float(row["margin"]) == pytest.approx(margin, rel=1e-9)
            sd = np.sqrt(np.mean([np.var([m[metric] for m in runs if m["variant"] == variant
                                          and m["episode_sha256"] == e], ddof=1)
                                  for e in episodes]))
            assert float(row["filter_seed_sd"]) == pytest.approx(sd, rel=1e-9)
            checked += 1
        (row,) = [r for r in rows if r["variant"] == "fastslam2" and r["metric"] == metric]
        pct = (np.mean(base) - np.mean(other)) / np.mean(base) * 100
        assert float(row["percent_vs_baseline"]) == pytest.approx(pct, rel=1e-9)
        assert float(row["wilcoxon_p"]) == pytest.approx(
            stats.wilcoxon(base, other).pvalue, rel=1e-9)
        us = np.mean([m["filter_us_per_step"] for m in runs if m["variant"] == "fastslam2"])
        assert float(row["us_per_step"]) == pytest.approx(us, rel=1e-9)
    assert checked == 4


@pytest.mark.sim
def test_sweeps_on_different_noise_are_never_paired(base_sweep):
    tmp, _ = base_sweep
    # same seeds, same variants, other noise: other episodes and another condition
    sweep(tmp / "high", tmp / "cache", "variant=fastslam1,fastslam2", "seed=0,1",
          "noise=high")
    proc = report(tmp / "base", tmp / "high", "--out", tmp / "rep2", "--no-figures")
    assert proc.returncode == 0, proc.stderr
    rows = list(csv.DictReader((tmp / "rep2" / "summary.csv").open()))
    groups = {r["condition_key"] for r in rows}
    assert len(groups) == 2
    high = _metrics(tmp / "high")
    base = _metrics(tmp / "base")
    assert not {m["episode_sha256"] for m in high} & {m["episode_sha256"] for m in base}
    for r in rows:  # each group counts only its own episodes
        want = (2, 2) if r["condition_key"] == high[0]["condition_key"] else (3, 6)
        assert (int(r["n_episodes"]), int(r["n_runs"])) == want, r
    assert "noise=high" in proc.stdout


@pytest.mark.sim
def test_failed_and_missing_jobs_are_listed_on_the_first_line(base_sweep, tmp_path):
    tmp, _ = base_sweep
    # a real failure: the second job's threshold is out of range; the sweep stops there (the
    # job is refused before any work: its folder is marked failed with the error; the third
    # never started and is missing)
    proc = sweep(tmp_path / "bad", tmp / "cache", "variant=fastslam1",
                 "variant.resample_threshold=0.5,7,0.6", "seed=0", check=False)
    assert proc.returncode != 0
    marker = json.loads((tmp_path / "bad" / "1" / "run_status.json").read_text())
    assert marker["status"] == "failed" and "resample_threshold" in marker["error"]
    out = report(tmp_path / "bad", "--strict", "--no-figures")
    assert out.returncode == 1, out.stderr
    first = out.stdout.splitlines()[0]
    assert first.startswith("jobs: INCOMPLETE: 2 of 3 jobs failed or missing")
    assert "#1 failed" in first and "resample_threshold=7" in first
    assert "#2 missing" in first and "resample_threshold=0.6" in first
    # a killed job (folder left without metrics.json) and a job never started (no folder)
    copy = tmp_path / "copy"
    shutil.copytree(tmp / "base", copy)
    (copy / "4" / "metrics.json").unlink()
    shutil.rmtree(copy / "7")
    out = report(copy, "--no-figures")
    assert out.returncode == 0
    first = out.stdout.splitlines()[0]
    assert first.startswith("jobs: INCOMPLETE: 2 of 12 jobs failed or missing")
    assert "#4 failed" in first and "#7 missing" in first


def test_a_job_that_failed_after_writing_its_metrics_is_failed_not_data(base_sweep, tmp_path):
    """metrics.json is written before the plots; a job that raised there (or was killed) has
    it, but its run_status.json says how it ended: such a job is failed and enters no mean."""
    tmp, _ = base_sweep
    copy = tmp_path / "copy"
    shutil.copytree(tmp / "base", copy)
    marker = json.loads((copy / "4" / "run_status.json").read_text())
    (copy / "4" / "run_status.json").write_text(json.dumps(dict(marker, status="failed")))
    out = report(copy, "--no-figures", "--out", str(tmp_path / "r"))
    assert out.returncode == 0, out.stderr
    first = out.stdout.splitlines()[0]
    assert first.startswith("jobs: INCOMPLETE: 1 of 12 jobs failed or missing"), first
    assert "#4 failed" in first and "left out" not in first
    # without the sweep's multirun.yaml nothing lists it as failed: it is named as left out
    (copy / "multirun.yaml").unlink()
    out = report(copy, "--no-figures", "--out", str(tmp_path / "r2"))
    first = out.stdout.splitlines()[0]
    assert "1 run(s) left out of the means" in first and "4 failed" in first, first


@pytest.mark.sim
def test_every_run_records_the_code_that_made_it(base_sweep):
    # the filters' source digest (the reference cache's key) and the checkout's commit, so
    # that a report can tell two sweeps' code apart
    from testbed.app.evidence import git_provenance
    from testbed.app.reference import filter_code_version

    tmp, _ = base_sweep
    expected = {"filter_code_version": filter_code_version(), **git_provenance()}
    assert all({k: m[k] for k in expected} == expected for m in _metrics(tmp / "base"))


def test_git_provenance_is_none_outside_a_work_tree_top(tmp_path):
    from testbed.app.evidence import git_provenance

    none = {"git_commit": None, "git_dirty": None}
    assert git_provenance(tmp_path) == none
    # inside a work tree but not at its top (an installed package in someone's repository)
    assert git_provenance(ROOT / "testbed") == none
    if (ROOT / ".git").exists():
        head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"],
                              capture_output=True, text=True, check=True).stdout.strip()
        assert git_provenance(ROOT)["git_commit"] == head


def test_git_provenance_never_writes_the_index(tmp_path):
    # `git status` refreshed a stat-dirty index under index.lock: a commit the user made while
    # a run started could fail on the lock
    import os

    from testbed.app.evidence import git_provenance

    def git(*args):
        subprocess.run(["git", "-C", str(tmp_path), "-c", "user.name=t", "-c",
                        "user.email=t@t", *args], capture_output=True, check=True)

    git("init", "-q")
    (tmp_path / "a.txt").write_text("a\n")
    git("add", "a.txt")
    git("commit", "-q", "-m", "a")
    index = tmp_path / ".git" / "index"
    os.utime(index, (1_000_000, 1_000_000))
    os.utime(tmp_path / "a.txt", None)  # stat-dirty: a refresh would rewrite the index
    out = git_provenance(tmp_path)
    assert out["git_commit"] and out["git_dirty"] is False
    assert index.stat().st_mtime == 1_000_000
