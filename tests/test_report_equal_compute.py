"""The equal-compute report on hand-written runs: each method against its FastSLAM partners on
the episodes they share, statistics recomputed here independently."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import wilcoxon
from test_report import _write

from testbed.app.report.equal_compute import calibration, count_at_time, main, partners
from testbed.app.report.runs import load_runs
from testbed.app.report.tables import build_groups

RNG = np.random.default_rng(3)
TRUTH = {v: RNG.uniform(2, 6, size=(6, 2)) for v in
         ("fastslam1_rm", "fastslam1_eq_rm", "fastslam2_eq_rm", "smoothing")}


def _sweep(tmp_path, drop_partner_episode=False):
    for v, table in TRUTH.items():
        for seed, values in enumerate(table):
            if drop_partner_episode and v == "fastslam1_eq_rm" and seed == 5:
                continue
            for fs, value in enumerate(values):
                _write(tmp_path / "runs", v, seed, float(value), filter_seed=fs,
                       rmse_pose_ref_m=float(value) / 2,
                       filter_cpu_us_per_step=100.0 + fs + 10.0 * (v == "fastslam2_eq_rm"),
                       ancestors_final=2.0, nees_pose_median=4.0 + fs)
    return tmp_path / "runs"


def test_each_method_meets_its_partners_on_shared_episodes(tmp_path, capsys):
    runs = _sweep(tmp_path, drop_partner_episode=True)
    g = build_groups(load_runs([runs]))[0]
    assert partners(g, "fastslam1_rm") == {"fastslam1": "fastslam1_eq_rm",
                                           "fastslam2": "fastslam2_eq_rm"}
    assert main([str(runs), "--target", "smoothing"]) == 0
    out = capsys.readouterr().out
    method = TRUTH["fastslam1_rm"].mean(axis=1)
    fs1 = TRUTH["fastslam1_eq_rm"].mean(axis=1)
    # FastSLAM 1.0's partner lacks episode 5: that comparison uses episodes 0-4 only
    row = next(line for line in out.splitlines() if "| truth |" in line
               and "fastslam1_eq_rm" in line)
    cells = [c.strip() for c in row.split("|")]
    assert cells[3] == "5"
    assert cells[4].startswith(f"{method[:5].mean():.2f} ± ")
    assert cells[5].startswith(f"{fs1[:5].mean():.2f} ± ")
    assert cells[7] == f"{int(np.sum(method[:5] < fs1[:5]))}/5"
    assert float(cells[8]) == pytest.approx(wilcoxon(fs1[:5], method[:5]).pvalue, rel=5e-3)
    fs2_row = next(line for line in out.splitlines() if "| reference |" in line
                   and "fastslam2_eq_rm" in line)
    assert fs2_row.split("|")[3].strip() == "6"
    # the partner's CPU time as a multiple of the method's: 110.5 against 100.5 us
    assert cells[9] == "1.00" and fs2_row.split("|")[9].strip() == f"{110.5 / 100.5:.2f}"
    # the cost table: the target first, the ratio of truth means to it
    cost = next(line for line in out.splitlines() if line.startswith("| fastslam1_rm | 12 |"))
    ratio = TRUTH["fastslam1_rm"].mean() / TRUTH["smoothing"].mean()
    assert cost.rstrip(" |").endswith(f"{ratio:.2f}")
    assert "| 4.5 |" in cost  # median of the runs' NEES medians (4 and 5)


def test_a_target_no_run_has_is_exit_2_and_one_runs_have_is_listed_once(tmp_path, capsys):
    runs = _sweep(tmp_path)
    assert main([str(runs), "--target", "smoothng"]) == 2
    err = capsys.readouterr().err
    assert "--target 'smoothng' is no label" in err and "smoothing" in err
    assert main([str(runs), "--target", "fastslam1_eq_rm"]) == 0  # a partner as the target
    out = capsys.readouterr().out
    assert sum(line.startswith("| fastslam1_eq_rm |") for line in out.splitlines()) == 1


def test_without_partners_it_says_so(tmp_path, capsys):
    for seed in range(3):
        _write(tmp_path / "runs", "fastslam1", seed, 1.0 + seed)
    assert main([str(tmp_path / "runs")]) == 0
    assert "no method with an equal-compute partner" in capsys.readouterr().out


def test_a_missing_folder_is_exit_2(tmp_path, capsys):
    assert main([str(tmp_path / "nothing")]) == 2
    assert "nothing" in capsys.readouterr().err


def test_one_shared_episode_gives_a_whole_row_without_a_test(tmp_path, capsys):
    for v in ("fastslam1_rm", "fastslam1_eq_rm"):
        _write(tmp_path / "runs", v, 0, 2.0 if v == "fastslam1_rm" else 1.5,
               filter_cpu_us_per_step=80.0 if v == "fastslam1_rm" else 60.0)
    assert main([str(tmp_path / "runs")]) == 0
    row = next(line for line in capsys.readouterr().out.splitlines() if "| truth |" in line)
    assert [c.strip() for c in row.split("|")[1:-1]] == [
        "fastslam1_rm", "truth", "1", "2.00", "1.50", "fastslam1_eq_rm", "0/1", "n/a", "0.75"]


def test_count_at_time_interpolates_in_log_log_and_extrapolates_along_the_ends():
    # time = 2 M^0.8 between the points: any time inside maps back to its M exactly
    counts = [100, 400, 1600]
    times = [2 * m ** 0.8 for m in counts]
    m, inside = count_at_time(counts, times, 2 * 800 ** 0.8)
    assert inside and m == pytest.approx(800)
    m, inside = count_at_time(counts, times, 2 * 6400 ** 0.8)  # beyond: the last segment's line
    assert not inside and m == pytest.approx(6400)
    m, inside = count_at_time(counts[::-1], times[::-1], 2 * 50 ** 0.8)  # order does not matter
    assert not inside and m == pytest.approx(50)
    # noise that makes a larger M look faster is flattened, not followed backwards
    m, _ = count_at_time([100, 200, 400], [10.0, 9.0, 40.0], 20.0)
    assert 200 < m < 400
    assert count_at_time([100], [50.0], 100.0) == (pytest.approx(200.0), False)


def test_calibrate_puts_each_partner_at_its_methods_time_in_these_runs(tmp_path, capsys):
    # FastSLAM 1.0 at M = 100 and its partner at M = 400 cost 100 and 200 us: time grows as
    # sqrt(M) between them, so the method's 150 us asks for M = 100 * 1.5^2 = 225 (scaling the
    # partner's count by the time ratio alone would say 300)
    for v, m, cpu in (("fastslam1", 100, 100.0), ("fastslam1_eq_rm", 400, 200.0),
                      ("fastslam1_rm", 100, 150.0)):
        for seed in range(3):
            _write(tmp_path / "runs", v, seed, 1.0 + seed, particles=m,
                   filter_cpu_us_per_step=cpu)
    g = build_groups(load_runs([tmp_path / "runs"]))[0]
    (row,) = calibration(g)
    assert (row["partner"], row["particles"], row["suggested"]) == ("fastslam1_eq_rm", 400, 225)
    assert row["cpu_ratio"] == pytest.approx(4 / 3) and row["inside"] and row["points"] == 2
    assert main([str(tmp_path / "runs"), "--calibrate"]) == 0
    out = capsys.readouterr().out
    assert "| fastslam1_eq_rm | fastslam1_rm | 400 | 1.33 | 225 | 2 |" in out
    assert "| truth |" not in out  # the comparison itself is not printed


def test_the_cpu_ratio_uses_the_episodes_the_accuracy_uses(tmp_path, capsys):
    # the method also ran an episode its partner lacks, slowly: the row's time ratio must come
    # from the shared episodes, like its accuracy, not from every run of either
    for seed in range(4):
        for v in ("fastslam1_rm", "fastslam1_eq_rm"):
            if v == "fastslam1_eq_rm" and seed == 3:
                continue
            cpu = 1000.0 if seed == 3 else (100.0 if v == "fastslam1_rm" else 80.0)
            _write(tmp_path / "runs", v, seed, 1.0 + seed + (v == "fastslam1_rm"),
                   filter_seed=0, filter_cpu_us_per_step=cpu)
    assert main([str(tmp_path / "runs")]) == 0
    row = next(line for line in capsys.readouterr().out.splitlines() if "| truth |" in line)
    cells = [c.strip() for c in row.split("|")]
    assert cells[3] == "3" and cells[9] == "0.80"


def test_a_metric_some_runs_lack_is_left_out_with_a_note(tmp_path, capsys):
    runs = _sweep(tmp_path)
    # one run of the method without its reference distance (as a run whose reference failed)
    path = next(p for p in runs.rglob("metrics.json") if "fastslam1_rm-2-0" in str(p))
    import json
    m = json.loads(path.read_text())
    m["rmse_pose_ref_m"] = None
    path.write_text(json.dumps(m))
    assert main([str(runs)]) == 0
    out = capsys.readouterr().out
    assert not any("| reference |" in line and "fastslam1_eq_rm" in line
                   for line in out.splitlines())
    assert ("fastslam1_rm against fastslam1_eq_rm: rmse_pose_ref_m left out, 1 of their 24 "
            "runs lack it") in out
    assert any("| truth |" in line and "fastslam1_eq_rm" in line for line in out.splitlines())


def test_cpu_times_from_different_sweep_folders_are_noted(tmp_path, capsys):
    # the method and its partners in one sweep: no note; the FastSLAM 1.0 partner moved to
    # another sweep (another period of a drifting machine): its ratio is noted, the other not
    runs = _sweep(tmp_path)
    assert main([str(runs)]) == 0
    assert "sweep folders" not in capsys.readouterr().out
    (tmp_path / "later").mkdir()
    for d in runs.glob("fastslam1_eq_rm-*"):
        d.rename(tmp_path / "later" / d.name)
    assert main([str(runs), str(tmp_path / "later")]) == 0
    notes = [line for line in capsys.readouterr().out.splitlines() if "sweep folders" in line]
    assert len(notes) == 1 and notes[0].startswith(
        "- fastslam1_rm against fastslam1_eq_rm: CPU times from 2 sweep folders")
    assert str(tmp_path / "later") in notes[0] and "within one sweep" in notes[0]
    assert main([str(runs), str(tmp_path / "later"), "--calibrate"]) == 0
    assert "- fastslam1_eq_rm for fastslam1_rm: CPU times from 2 sweep folders" in (
        capsys.readouterr().out)
