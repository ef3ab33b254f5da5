"""hybridslam-report: the paired comparison of a sweep's runs."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.stats import wilcoxon

from testbed.app.report import ReportError, compare, group_runs, load_runs, main


def _write(folder, variant, seed, particles=100, **metrics):
    d = folder / f"{variant}-{particles}-{seed}"
    d.mkdir(parents=True)
    m = {"variant": variant, "seed": seed, "particles": particles, "world": "webmap",
         "nees_pose_median": 3.0, "filter_us_per_step": 50.0, **metrics}
    (d / "metrics.json").write_text(json.dumps(m))


def _sweep(tmp_path, base, other, extra_seed_for_other=False):
    for seed, (b, o) in enumerate(zip(base, other, strict=True)):
        _write(tmp_path, "fastslam1", seed, rmse_pose_m=b, rmse_landmarks_m=b)
        _write(tmp_path, "ga_pso_fastslam", seed, rmse_pose_m=o, rmse_landmarks_m=o)
    if extra_seed_for_other:
        _write(tmp_path, "ga_pso_fastslam", 99, rmse_pose_m=0.0, rmse_landmarks_m=0.0)


def test_paired_table_numbers(tmp_path):
    base = [2.0, 3.0, 4.0, 5.0, 6.0, 7.0]
    other = [1.0, 2.5, 3.9, 4.0, 6.1, 5.0]
    _sweep(tmp_path, base, other, extra_seed_for_other=True)
    res = compare(group_runs(load_runs(tmp_path)), "fastslam1",
                  ("rmse_pose_m", "rmse_pose_aligned_m"))
    assert len(res["pairs"]) == 6 and res["dropped"] == {"ga_pso_fastslam": 1}
    rows = {r["variant"]: r for r in res["rows"]["rmse_pose_m"]}
    assert rows["fastslam1"]["mean"] == pytest.approx(4.5)
    expected = (np.mean(base) - np.mean(other)) / np.mean(base) * 100
    assert rows["ga_pso_fastslam"]["percent_vs_baseline"] == pytest.approx(expected)
    assert rows["ga_pso_fastslam"]["wilcoxon_p"] == pytest.approx(wilcoxon(base, other).pvalue)
    assert res["rows"]["rmse_pose_aligned_m"] is None  # not in these runs


def test_cli_writes_markdown_and_particle_counts_split_groups(tmp_path, capsys):
    _sweep(tmp_path / "runs", [1.0, 2.0, 3.0], [1.5, 2.5, 3.5])
    for seed in range(3):
        _write(tmp_path / "runs", "fastslam1", seed, particles=800, rmse_pose_m=0.5,
               rmse_landmarks_m=0.5)
    out = tmp_path / "table.md"
    assert main([str(tmp_path / "runs"), "--baseline", "fastslam1@100", "--out", str(out)]) == 0
    text = out.read_text()
    assert text == capsys.readouterr().out
    assert "fastslam1@800" in text and "| fastslam1@100 |" in text
    assert "| fastslam1@800 | 0.500 ± 0.000 | +75.0 % |" in text  # (2.0 - 0.5) / 2.0


@pytest.mark.parametrize("setup, word", [
    ("empty", "no metrics.json"),
    ("bad_json", "not readable JSON"),
    ("no_baseline", "baseline"),
    ("duplicate", "two runs"),
])
def test_bad_sweeps_exit_2_naming_the_problem(tmp_path, capsys, setup, word):
    if setup == "bad_json":
        (tmp_path / "x").mkdir()
        (tmp_path / "x" / "metrics.json").write_text("{not json")
    elif setup == "no_baseline":
        _write(tmp_path, "fastslam2", 0, rmse_pose_m=1.0)
    elif setup == "duplicate":
        _write(tmp_path / "a", "fastslam1", 0, rmse_pose_m=1.0)
        _write(tmp_path / "b", "fastslam1", 0, rmse_pose_m=1.0)
    assert main([str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert word in err and err.count("\n") == 1


def test_load_runs_rejects_a_missing_folder(tmp_path):
    with pytest.raises(ReportError, match="not a directory"):
        load_runs(tmp_path / "nope")
