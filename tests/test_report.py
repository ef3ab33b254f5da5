"""hybridslam-report on hand-written runs: pairing on episode_sha256 only, conditions never
pooled, filter seeds averaged within an episode, malformed inputs named (exit 2)."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from scipy.stats import wilcoxon

from testbed.app.report import main, report
from testbed.app.report.runs import ReportError, load_runs
from testbed.app.report.tables import build_groups


def _write(folder, variant, seed, value, filter_seed=None, episode=None, condition="c1",
           **extra):
    fs = seed if filter_seed is None else filter_seed
    d = folder / f"{variant}-{seed}-{fs}-{condition}"
    d.mkdir(parents=True)
    m = {"variant": variant, "seed": seed, "filter_seed": fs, "particles": 100,
         "world": "webmap", "episode_sha256": episode or f"{condition}-episode-{seed}",
         "condition_key": condition, "rmse_pose_m": value,
         "rmse_landmarks_m": value / 2 if isinstance(value, float) else None,
         "nees_pose_median": 3.0, "filter_us_per_step": 50.0, **extra}
    (d / "metrics.json").write_text(json.dumps(m))


def _rows(tmp_path, *args):
    report([tmp_path / "runs"], tmp_path / "out", *args, figures=False)
    return list(csv.DictReader((tmp_path / "out" / "summary.csv").open()))


def test_filter_seeds_are_averaged_within_an_episode_before_pairing(tmp_path):
    base = {0: [2.0, 2.2], 1: [3.0, 3.4], 2: [4.0, 4.0], 3: [5.0, 5.5], 4: [6.0, 6.1]}
    other = {0: [1.0, 1.4], 1: [2.5, 2.9], 2: [3.9, 3.7], 3: [4.0, 4.4], 4: [6.1, 5.9]}
    for variant, values in (("fastslam1", base), ("ga_fastslam", other)):
        for seed, vs in values.items():
            for fs, v in enumerate(vs):
                _write(tmp_path / "runs", variant, seed, v, filter_seed=fs)
    rows = {r["variant"]: r for r in _rows(tmp_path) if r["metric"] == "rmse_pose_m"}
    b = np.array([np.mean(v) for v in base.values()])
    o = np.array([np.mean(v) for v in other.values()])
    assert float(rows["fastslam1"]["mean"]) == pytest.approx(b.mean())
    assert (int(rows["ga_fastslam"]["n_episodes"]), int(rows["ga_fastslam"]["n_runs"])) == (5, 10)
    assert float(rows["ga_fastslam"]["percent_vs_baseline"]) == pytest.approx(
        (b.mean() - o.mean()) / b.mean() * 100)
    assert float(rows["ga_fastslam"]["wilcoxon_p"]) == pytest.approx(wilcoxon(b, o).pvalue)
    sd = np.sqrt(np.mean([np.var(v, ddof=1) for v in other.values()]))
    assert float(rows["ga_fastslam"]["filter_seed_sd"]) == pytest.approx(sd)


def test_runs_sharing_a_seed_but_not_an_episode_are_never_paired(tmp_path, capsys):
    for seed in range(4):
        _write(tmp_path / "runs", "fastslam1", seed, 1.0 + seed)
        # e.g. a closed loop: the same seed, another episode
        _write(tmp_path / "runs", "ga_fastslam", seed, 0.5, episode=f"closed-{seed}")
    assert main([str(tmp_path / "runs"), "--no-figures"]) == 0
    out = capsys.readouterr().out
    assert "UNPAIRED (no episode in common with the baseline, never compared): ga_fastslam" in out
    rows = {r["variant"]: r for r in csv.DictReader((tmp_path / "runs" / "summary.csv").open())
            if r["metric"] == "rmse_pose_m"}
    assert rows["ga_fastslam"]["paired"] == "False"
    assert rows["ga_fastslam"]["wilcoxon_p"] == "" and rows["ga_fastslam"][
        "percent_vs_baseline"] == ""


def test_conditions_are_separate_groups(tmp_path):
    for seed in range(3):  # the same seeds and world under two noise conditions
        for cond, v in (("low", 1.0), ("high", 3.0)):
            _write(tmp_path / "runs", "fastslam1", seed, v + seed, condition=cond)
            _write(tmp_path / "runs", "fastslam2", seed, v, condition=cond)
    groups = build_groups(load_runs([tmp_path / "runs"]))
    assert len(groups) == 2 and len({g.name for g in groups}) == 2
    rows = [r for r in _rows(tmp_path) if r["metric"] == "rmse_pose_m"]
    assert {(r["condition_key"], r["variant"], r["n_episodes"]) for r in rows} == {
        (c, v, "3") for c in ("low", "high") for v in ("fastslam1", "fastslam2")}
    high = {r["variant"]: float(r["mean"]) for r in rows if r["condition_key"] == "high"}
    assert high == {"fastslam1": pytest.approx(4.0), "fastslam2": pytest.approx(3.0)}


@pytest.mark.parametrize("setup, word", [
    ("empty", "no finished run (metrics.json)"),
    ("bad_json", "not readable JSON"),
    ("not_object", "not an object of metrics"),
    ("not_number", "metric rmse_pose_m = 'abc' is not a number"),
    ("no_sha", "episode_sha256"),
    ("duplicate", "two runs of fastslam1 on one episode with filter seed 0"),
])
def test_bad_inputs_exit_2_naming_the_problem(tmp_path, capsys, setup, word):
    (tmp_path / "x").mkdir()
    if setup == "bad_json":
        (tmp_path / "x" / "metrics.json").write_text("{not json")
    elif setup == "not_object":
        (tmp_path / "x" / "metrics.json").write_text("[1, 2]")
    elif setup == "not_number":
        _write(tmp_path, "fastslam1", 0, "abc")
    elif setup == "no_sha":
        (tmp_path / "x" / "metrics.json").write_text(json.dumps(
            {"variant": "fastslam1", "seed": 0, "particles": 10}))
    elif setup == "duplicate":
        _write(tmp_path / "a", "fastslam1", 0, 1.0)
        _write(tmp_path / "b", "fastslam1", 0, 1.0)
    assert main([str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert word in err and err.count("\n") == 1
    if setup in ("not_object", "not_number"):
        assert "metrics.json" in err  # the file is named


def test_without_multirun_yaml_the_first_line_says_jobs_are_unchecked(tmp_path, capsys):
    _write(tmp_path / "runs", "fastslam1", 0, 1.0)
    assert main([str(tmp_path / "runs"), "--no-figures", "--strict"]) == 0
    assert capsys.readouterr().out.startswith("jobs: UNCHECKED: no multirun.yaml")


def test_load_runs_rejects_a_missing_folder(tmp_path):
    with pytest.raises(ReportError, match="not a directory"):
        load_runs([tmp_path / "nope"])


def test_closed_loop_runs_pair_on_their_set_up_never_with_open_loop_runs(tmp_path):
    base, other = [0.30, 0.50, 0.20, 0.40, 0.60], [0.20, 0.45, 0.25, 0.10, 0.30]
    for seed in range(5):
        # each estimator steered its own episode; the set-up (episode_key) is shared
        for variant, v in (("fastslam1", base[seed]), ("ekf_slam", other[seed])):
            _write(tmp_path / "runs", variant, seed, v, episode=f"{variant}-data-{seed}",
                   steer_by="estimate", episode_key=f"setup-{seed}")
        # an open-loop run whose data hash happens to equal a set-up key never joins them
        _write(tmp_path / "runs", "fastslam2", seed, 9.0, episode=f"setup-{seed}",
               steer_by="truth")
    rows = {r["variant"]: r for r in _rows(tmp_path) if r["metric"] == "rmse_pose_m"}
    assert rows["ekf_slam"]["paired"] == "True" and int(rows["ekf_slam"]["n_episodes"]) == 5
    assert float(rows["ekf_slam"]["wilcoxon_p"]) == pytest.approx(
        wilcoxon(base, other).pvalue)
    assert rows["fastslam2"]["paired"] == "False"


def test_a_closed_loop_run_without_an_episode_key_is_named(tmp_path, capsys):
    _write(tmp_path / "runs", "fastslam1", 0, 0.3, steer_by="estimate")
    assert main([str(tmp_path / "runs"), "--no-figures"]) == 2
    assert "no episode_key" in capsys.readouterr().err


def test_the_terminal_names_at_most_ten_missing_jobs_and_counts_them_all(tmp_path):
    from testbed.app.report.runs import JobStatus

    status = JobStatus(expected=40, missing=[(tmp_path, n, [f"seed={n}"]) for n in range(25)])
    short, full = status.line(limit=10), status.line()
    assert short.startswith("jobs: INCOMPLETE: 25 of 40") and full.startswith(short[:30])
    assert "#9 missing" in short and "#10 missing" not in short and "15 more" in short
    assert all(f"#{n} missing (seed={n})" in full for n in range(25))


def test_log_axes_label_plain_numbers_at_1_2_and_5_only():
    """Figures' log axes (the Pareto plot's cost, the particles study): matplotlib's default
    labels every minor tick of a short log axis as ``3 x 10^2`` and the labels overlap."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from testbed.app.report.figures import _plain_log_ticks

    fig, ax = plt.subplots()
    ax.set_xscale("log")
    _plain_log_ticks(ax.xaxis)
    major, minor = ax.xaxis.get_major_formatter(), ax.xaxis.get_minor_formatter()
    plt.close(fig)
    assert [major(v, 0) for v in (100.0, 1000.0)] == ["100", "1000"]
    assert [minor(v, 0) for v in (200.0, 300.0, 500.0, 700.0, 2000.0, 5000.0, 0.05)] == \
        ["200", "", "500", "", "2000", "5000", "0.05"]


def test_the_nees_figure_averages_one_row_per_run_so_its_band_holds():
    # R runs of a consistent filter: pose NEES ~ chi2_3 at every row, 16 rows per time bin.
    # Averaging one row per run, the ANEES lies in nees_band(3, R) about 95 % of the times; a
    # filter 2x overconfident falls outside at most of them (averaging every row of a bin
    # would squeeze both inside the band)
    from hybridslam.metrics import nees_band
    from testbed.app.report.figures import anees_at

    rng = np.random.default_rng(3)
    runs, rows = 20, 960
    t = np.linspace(0.0, 96.0, rows)
    times = np.linspace(0.8, 95.2, 60)
    lo, hi = nees_band(3, runs)

    def share_in_band(scale):
        series = [(t, scale * rng.chisquare(3, rows)) for _ in range(runs)]
        a = anees_at(series, times)
        return np.mean((a >= lo) & (a <= hi))

    assert share_in_band(1.0) > 0.85
    assert share_in_band(2.0) < 0.1
    # the row nearest each time, and nothing past a run's end
    short = (np.array([0.0, 1.0, 2.0]), np.array([1.0, 10.0, 100.0]))
    np.testing.assert_array_equal(anees_at([short], [0.4, 0.6, 2.0, 2.5]),
                                  [1.0, 10.0, 100.0, np.nan])


def test_the_nees_band_counts_episodes_not_the_filter_seeds_that_share_them():
    # 3 filter seeds of one episode share its noise: here their NEES are identical. The mean
    # over E episodes then lies in nees_band(3, E) about 95 % of the times, while the band of
    # 3E runs, as if the seeds were independent, is too narrow for it
    from hybridslam.metrics import nees_band
    from testbed.app.report.figures import episode_anees_at

    rng = np.random.default_rng(4)
    episodes, rows = 20, 960
    t = np.linspace(0.0, 96.0, rows)
    times = np.linspace(0.8, 95.2, 60)
    data = []
    for _ in range(episodes):
        nees = rng.chisquare(3, rows)
        data.append([(t, nees)] * 3)
    anees, n = episode_anees_at(data, times)
    assert np.all(n == episodes)

    def share(band):
        return np.mean((anees >= band[0]) & (anees <= band[1]))

    assert share(nees_band(3, episodes)) > 0.85
    assert share(nees_band(3, 3 * episodes)) < 0.85
    # an episode that ended early leaves the later times' count
    short = [(np.array([0.0, 1.0]), np.array([3.0, 6.0]))]
    long = [(np.array([0.0, 1.0, 2.0]), np.array([1.0, 2.0, 4.0]))] * 2
    a, n = episode_anees_at([short, long], [0.1, 1.9, 2.0])
    np.testing.assert_array_equal(n, [2, 1, 1])
    np.testing.assert_allclose(a, [2.0, 4.0, 4.0])


def test_a_run_is_labelled_by_its_marker_not_by_a_rewritten_hydra_folder(tmp_path):
    # a resume refused because the sweep was relaunched in another order has already had
    # Hydra rewrite .hydra/overrides.yaml of the folder; the run's own marker says what it is
    _write(tmp_path / "runs", "fastslam1", 100, 1.0)
    d = next((tmp_path / "runs").iterdir())
    (d / ".hydra").mkdir()
    (d / ".hydra" / "overrides.yaml").write_text("- seed=101\n- variant=fastslam1\n")
    (d / "run_status.json").write_text(json.dumps(
        {"status": "complete", "overrides": ["seed=100", "variant=fastslam1", "resume=true"]}))
    (run,) = load_runs([tmp_path / "runs"])
    assert run.overrides == ["seed=100", "variant=fastslam1"]  # run control left out
    (d / "run_status.json").unlink()  # older runs without a marker: Hydra's file
    (run,) = load_runs([tmp_path / "runs"])
    assert run.overrides == ["seed=101", "variant=fastslam1"]


def test_distances_to_different_posterior_references_are_never_pooled(tmp_path):
    ref = {"rmse_pose_ref_m": 1.0, "reference_particles": 10000, "reference_seed": 0}
    for seed in range(3):
        _write(tmp_path / "runs", "fastslam1", seed, 1.0, **ref)
        _write(tmp_path / "runs", "ga_fastslam", seed, 1.0, **ref, reference_runs=1)
    assert len(build_groups(load_runs([tmp_path / "runs"]))) == 1    # runs=1 is the default
    _write(tmp_path / "runs", "dead_reckoning", 0, 9.0)            # no reference: never refused
    assert len(build_groups(load_runs([tmp_path / "runs"]))) == 1
    _write(tmp_path / "runs", "pso_fastslam", 0, 1.0, **ref, reference_runs=8)
    with pytest.raises(ReportError, match=r"different posterior references .*pso_fastslam"):
        build_groups(load_runs([tmp_path / "runs"]))


def test_a_key_some_runs_set_and_others_leave_at_default_splits_the_labels(tmp_path):
    for seed in range(3):
        _write(tmp_path / "a", "fastslam1", seed, 1.0)
        _write(tmp_path / "b", "fastslam1", seed, 2.0)
    for d in (tmp_path / "b").iterdir():
        (d / ".hydra").mkdir()
        (d / ".hydra" / "overrides.yaml").write_text("- variant.resample_threshold=0.5\n")
    g = build_groups(load_runs([tmp_path / "a", tmp_path / "b"]))[0]
    assert sorted(g.runs) == ["fastslam1", "fastslam1 resample_threshold=0.5"]


def test_one_label_at_two_particle_counts_is_split_not_averaged(tmp_path):
    # a partner recalibrated in its conf file between two sweeps: the same variant name and
    # overrides, another particle count
    for seed in range(3):
        _write(tmp_path / "a", "fastslam1_eq_rm", seed, 1.0, particles=1000)
        _write(tmp_path / "b", "fastslam1_eq_rm", seed, 2.0, particles=1500, filter_seed=7)
    for d in [*(tmp_path / "a").iterdir(), *(tmp_path / "b").iterdir()]:
        (d / ".hydra").mkdir()
        (d / ".hydra" / "overrides.yaml").write_text("- variant=fastslam1_eq_rm\n")
    g = build_groups(load_runs([tmp_path / "a", tmp_path / "b"]))[0]
    assert sorted(g.runs) == ["fastslam1_eq_rm@1000", "fastslam1_eq_rm@1500"]


def test_a_job_marked_running_is_running_only_while_its_process_lives(tmp_path):
    import os
    import socket
    import subprocess
    import sys

    from testbed.app.report.runs import _ended

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    for name, pid, host, want in (("live", os.getpid(), socket.gethostname(), "running"),
                                  ("dead", dead.pid, socket.gethostname(), "killed"),
                                  ("elsewhere", os.getpid(), "another-host", "killed"),
                                  ("old", None, None, "killed")):
        job = tmp_path / name
        job.mkdir()
        marker = {"status": "running"} | ({"pid": pid, "host": host} if pid else {})
        (job / "run_status.json").write_text(json.dumps(marker))
        assert _ended(job) == want, name
    (tmp_path / "live" / "run_status.json").write_text('{"status": "interrupted"}')
    assert _ended(tmp_path / "live") == "interrupted"


def _snapshot(folder):
    """{relative path: (bytes, mtime_ns)} of every file below ``folder``."""
    return {p.relative_to(folder): (p.read_bytes(), p.stat().st_mtime_ns)
            for p in sorted(folder.rglob("*")) if p.is_file()}


def _two_episodes(tmp_path, variants=("fastslam1", "ga_fastslam"), **extra):
    for seed in range(3):
        for i, variant in enumerate(variants):
            _write(tmp_path / "runs", variant, seed, 1.0 + seed + i, **extra)


def test_a_metric_no_run_has_is_named_with_the_keys_near_it_and_nothing_written(tmp_path,
                                                                                capsys):
    # a typo of rmse_pose_m used to report every label as UNPAIRED, exit 0, over the old csv
    _two_episodes(tmp_path)
    assert main([str(tmp_path / "runs"), "--no-figures", "--out", str(tmp_path / "out")]) == 0
    before = _snapshot(tmp_path / "out")
    capsys.readouterr()
    assert main([str(tmp_path / "runs"), "--metric", "rmse_pose", "--no-figures",
                 "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "no run has the metric 'rmse_pose'" in err and "rmse_pose_m" in err
    assert err.count("\n") == 1 and _snapshot(tmp_path / "out") == before


def test_a_baseline_no_group_has_is_an_error_naming_its_labels(tmp_path, capsys):
    _two_episodes(tmp_path)
    assert main([str(tmp_path / "runs"), "--baseline", "fastslam_one", "--no-figures"]) == 2
    err = capsys.readouterr().err
    assert "baseline 'fastslam_one'" in err and "its labels: fastslam1, ga_fastslam" in err
    # a label or a variant asked for is taken; without --baseline and without fastslam1 a
    # group falls back to its first label, and its header says so
    assert main([str(tmp_path / "runs"), "--baseline", "ga_fastslam", "--no-figures"]) == 0
    assert "baseline ga_fastslam; 3 paired episodes" in capsys.readouterr().out
    _two_episodes(tmp_path / "other", variants=("ga_fastslam", "pso_fastslam"))
    assert main([str(tmp_path / "other" / "runs"), "--no-figures"]) == 0
    assert ("baseline ga_fastslam (no fastslam1 in this group: its first label); 3 paired"
            in capsys.readouterr().out)


@pytest.mark.parametrize("key, value, args", [
    ("aligned_on", "landmarks", ["--metric", "aligned_on"]),      # a string key of every run
    ("rm_acceptance", "high", ["--metric", "rm_acceptance"]),     # outside runs.NUMERIC
    ("rmse_pose_m", float("inf"), []),                            # not finite
    ("filter_seed", "0", []),                                     # read for the duplicates
    ("variant", ["fastslam1"], []),                               # not a string
    ("episode_sha256", None, []),            # what runs pair on: a null paired every such run
    ("seed", None, []),
    ("seed", 1.5, []),
])
def test_a_value_the_report_reads_that_is_not_a_number_is_named(tmp_path, capsys, key, value,
                                                                  args):
    _two_episodes(tmp_path, rm_acceptance=0.4)
    path = next((tmp_path / "runs").glob("fastslam1-1-*/metrics.json"))
    m = json.loads(path.read_text())
    m[key] = value
    path.write_text(json.dumps(m))
    assert main([str(tmp_path / "runs"), "--no-figures", *args]) == 2
    err = capsys.readouterr().err
    assert f"'{path}': " in err and f"{key} = {value!r} is not a " in err
    assert err.count("\n") == 1


@pytest.mark.parametrize("content, word", [
    ("", "is empty"),
    ("step,t,foo\n1,0.1,2\n", "lacks the column(s) nees_pose"),
    ("step,t,nees_pose,nees_position\n1,0.1,abc,2\n", "line 2: a cell is not a number"),
    ("step,t,nees_pose,nees_position\n1,0.1,2\n", "line 2: 3 cells"),
])
def test_a_malformed_nees_csv_is_named(tmp_path, capsys, content, word):
    _two_episodes(tmp_path)
    path = next((tmp_path / "runs").glob("fastslam1-1-*")) / "nees.csv"
    path.write_text(content)
    assert main([str(tmp_path / "runs"), "--no-figures"]) == 2
    err = capsys.readouterr().err
    assert f"'{path}'" in err and word in err and err.count("\n") == 1


def test_an_empty_cell_of_nees_csv_is_a_step_without_a_value(tmp_path):
    # evidence.write_nees_csv writes a non-finite NEES as an empty cell
    _two_episodes(tmp_path)
    for d in (tmp_path / "runs").iterdir():
        (d / "nees.csv").write_text("step,t,nees_pose,nees_position\n0,0.1,,\n1,0.2,2.0,1.0\n"
                                    "2,0.3,100.0,1.0\n")
    rows = _rows(tmp_path)
    assert {float(r["nees_in_band"]) for r in rows} == {0.5}


def test_a_bad_input_in_a_later_group_leaves_the_previous_report_as_it_was(tmp_path, capsys):
    # the figures of the first group used to be rewritten before the second group's
    # nees.csv failed, leaving new figures beside old tables
    for cond in ("c1", "c2"):
        for seed in range(3):
            for i, variant in enumerate(("fastslam1", "ga_fastslam")):
                _write(tmp_path / "runs", variant, seed, 1.0 + seed + i, condition=cond)
    for d in (tmp_path / "runs").iterdir():
        (d / "nees.csv").write_text("step,t,nees_pose,nees_position\n0,0.1,2.0,1.0\n"
                                    "1,0.2,3.0,1.5\n")
    out = tmp_path / "out"
    assert main([str(tmp_path / "runs"), "--out", str(out)]) == 0
    before = _snapshot(out)
    assert any(p.parts[0] == "figures" for p in before)
    capsys.readouterr()
    (next((tmp_path / "runs").glob("ga_fastslam-2-*-c2")) / "nees.csv").write_text("")
    assert main([str(tmp_path / "runs"), "--out", str(out)]) == 2
    assert "nees.csv' is empty" in capsys.readouterr().err
    assert _snapshot(out) == before


def test_runs_of_one_episode_scored_against_different_references_are_refused(tmp_path):
    # the same reference settings, but another reference (other code, another cache) on one
    # episode: its fingerprint, the reference's own truth error and Monte Carlo error, differs
    ref = {"rmse_pose_ref_m": 1.0, "reference_particles": 10000, "reference_seed": 0,
           "reference_runs": 8}
    for seed in range(3):
        fp = {"reference_rmse_pose_m": 0.5 + seed, "reference_mc_pose_m": 0.2 + seed}
        _write(tmp_path / "runs", "fastslam1", seed, 1.0, **ref, **fp)
        _write(tmp_path / "runs", "ga_fastslam", seed, 1.0, **ref, **fp)
        _write(tmp_path / "runs", "dead_reckoning", seed, 9.0)   # no reference: never refused
    assert len(build_groups(load_runs([tmp_path / "runs"]))) == 1
    _write(tmp_path / "runs", "pso_fastslam", 1, 1.0, **ref, reference_rmse_pose_m=1.5,
           reference_mc_pose_m=1.3)
    with pytest.raises(ReportError, match=r"two runs of episode c1-episode-1 scored against "
                       r"different posterior references .*pso_fastslam"):
        build_groups(load_runs([tmp_path / "runs"]))


def test_the_documented_main_table_commands_work(tmp_path):
    # docs/results.md, "How the tables are made": the comparison and equal_compute presets
    # both run fastslam1 and fastslam2 on seeds 100-129 with filter seed 0, so one report of
    # both sweeps is two runs of one label, episode and filter seed: an error
    import shlex
    from pathlib import Path

    from testbed.app.report import equal_compute

    text = (Path(__file__).resolve().parents[1] / "docs" / "results.md").read_text()
    start = text.index("    hybridslam-run -m +experiment=equal_compute hydra/launcher=joblib\n")
    block = text[start:text.index("\n\n", start)].splitlines()[1:]
    assert block and all(line.startswith("    ") for line in block)
    for preset in ("comparison", "equal_compute"):
        for seed in range(100, 103):
            for variant in ("fastslam1", "fastslam2"):
                _write(tmp_path / "multirun" / preset / "DATE" / "TIME", variant, seed,
                       1.0 + seed % 7, filter_seed=0)
    for line in block:
        argv = shlex.split(line.split("#")[0].replace("multirun/", f"{tmp_path}/multirun/"))
        if argv[0] == "hybridslam-report":
            assert main([*argv[1:], "--no-figures"]) == 0, line
        else:
            assert argv[:3] == ["python", "-m", "testbed.app.report.equal_compute"], line
            assert equal_compute.main(argv[3:]) == 0, line


def test_a_sweep_without_a_finished_run_names_its_jobs(tmp_path, capsys):
    # every job failed or never ran: the error said only "no metrics.json below ..."
    sweep = tmp_path / "sweep"
    sweep.mkdir()
    (sweep / "multirun.yaml").write_text(
        "hydra:\n  overrides:\n    task: []\n  sweeper:\n    params:\n      seed: 0,1\n")
    (sweep / "0" / ".hydra").mkdir(parents=True)
    (sweep / "0" / ".hydra" / "overrides.yaml").write_text("- seed=0\n")
    (sweep / "0" / "run_status.json").write_text(json.dumps(
        {"status": "failed", "error": "boom", "started": False, "overrides": ["seed=0"]}))
    assert main([str(sweep), "--no-figures"]) == 2
    err = capsys.readouterr().err
    assert "no finished run (metrics.json) below" in err
    assert "#0 failed" in err and "#1 missing" in err
