"""The navigation tables: totals per estimator, and pooled and within-condition rank
correlations of outcomes with accuracy and consistency."""

from __future__ import annotations

import json

import numpy as np
import pytest

from testbed.app.report.navigation import (
    load_navigation,
    main,
    nees_inconsistency,
    predictor_table,
    totals_table,
)
from testbed.app.report.runs import ReportError


def _runs(folder):
    return load_navigation([folder])[1]


def _write(folder, variant, seed, rmse, nees, collisions):
    folder.mkdir(parents=True)
    (folder / ".hydra").mkdir()
    (folder / ".hydra" / "overrides.yaml").write_text(f"- variant={variant}\n- seed={seed}\n")
    m = {"variant": variant, "seed": seed, "particles": 1, "episode_sha256": f"{variant}{seed}",
         "rmse_pose_m": rmse, "rmse_landmarks_m": rmse, "nees_position_median": nees,
         "goal_share": 1.0 / (1.0 + collisions), "collision_events": collisions,
         "contact_time_s": 0.5 * collisions, "min_clearance_m": 1.0 - 0.1 * collisions,
         "path_length_ratio": 1.0, "goals_total": 3, "goals_declared": 3,
         "goals_reached": 3 - min(collisions, 3), "replans": 2 + collisions,
         "planning_wall_s": 1.0, "total_wall_s": 11.0, "goal_errors_m": [0.2, 0.4, None]}
    (folder / "metrics.json").write_text(json.dumps(m))


def test_collisions_rise_with_error_within_every_forest_but_not_with_nees(tmp_path):
    # three estimators on four forests: collisions follow the RMSE order within each forest;
    # NEES is consistent (2) for the worst one and far off for the others, in a rotating order
    for seed in range(4):
        for i, v in enumerate(("a", "b", "c")):
            _write(tmp_path / f"{v}{seed}", v, seed, rmse=0.1 * (i + 1) + seed,
                   nees=(2.0, 20.0, 200.0)[(i + seed) % 3], collisions=i)
    rows = {(r["outcome"], r["predictor"]): r for r in predictor_table(_runs(tmp_path))}
    r = rows[("collision_events", "rmse_pose_m")]
    assert r["conditions"] == 4 and r["kendall_tau_mean"] == pytest.approx(1.0)
    assert (r["tau_pos"], r["tau_neg"]) == (4, 0)
    assert rows[("goal_share", "rmse_pose_m")]["kendall_tau_mean"] == pytest.approx(-1.0)
    # pooled over forests the RMSE is dominated by the forest (seed), the within-forest order
    # is what the table tells apart
    assert rows[("collision_events", "nees_inconsistency")]["tau_pos"] < 4
    # path_length_ratio never varies: no condition can be ranked
    assert rows[("path_length_ratio", "rmse_pose_m")]["conditions"] == 0


def test_the_command_prints_a_table_and_names_an_empty_folder(tmp_path, capsys):
    _write(tmp_path / "run" / "a0", "a", 0, 0.1, 2.0, 0)
    _write(tmp_path / "run" / "b0", "b", 0, 0.2, 5.0, 1)
    assert main([str(tmp_path / "run"), "--figure", str(tmp_path / "nav.png")]) == 0
    assert (tmp_path / "nav.png").stat().st_size > 10_000
    out = capsys.readouterr().out
    assert "| collision_events | rmse_pose_m |" in out and "## Totals" in out
    assert "| a | 1 | 3 / 3 / 3 | 0 |" in out
    (tmp_path / "empty").mkdir()
    assert main([str(tmp_path / "empty")]) == 2
    assert "no finished run (metrics.json)" in capsys.readouterr().err


def test_totals_add_up_the_runs(tmp_path):
    for seed in range(4):
        for i, v in enumerate(("a", "b")):
            _write(tmp_path / f"{v}{seed}", v, seed, rmse=0.1, nees=2.0, collisions=i * seed % 2)
    rows = {r["variant"]: r for r in totals_table(_runs(tmp_path))}
    assert rows["a"]["runs"] == 4 and rows["a"]["goals_total"] == 12
    assert rows["a"]["runs_with_contact"] == 0 and rows["b"]["runs_with_contact"] == 2
    assert rows["b"]["goals_reached"] == 10 and rows["b"]["contact_time_s"] == 1.0
    assert rows["b"]["replans"] == 10
    assert rows["a"]["planning_adds_mean"] == 0.1
    assert abs(rows["a"]["claim_error_median_m"] - 0.3) < 1e-12


def test_nees_inconsistency_is_zero_at_the_median_a_consistent_run_has():
    # a run's median NEES over its steps: chi2_2's median (2 ln 2) for a consistent position
    # estimate, not its mean 2; a filter 1.44x overconfident has a median near 2
    rng = np.random.default_rng(0)
    consistent = float(np.median(np.sum(rng.standard_normal((20_000, 2)) ** 2, axis=1)))
    overconfident = 1.44 * consistent
    assert nees_inconsistency({"nees_position_median": consistent}) < 0.02
    assert (nees_inconsistency({"nees_position_median": overconfident})
            > nees_inconsistency({"nees_position_median": consistent}) + 0.3)
    assert nees_inconsistency({"nees_position_median": 2 * np.log(2)}) == pytest.approx(0.0)
    # the pose fallback has 3 degrees of freedom
    assert nees_inconsistency({"nees_pose_median": 2.366}) == pytest.approx(0.0, abs=1e-3)
    assert np.isnan(nees_inconsistency({"nees_position_median": 0.0}))
    assert np.isnan(nees_inconsistency({}))


def test_runs_without_overrides_are_grouped_by_forest_not_pooled(tmp_path):
    # no .hydra/overrides.yaml: the condition is the run's episode_key (the seed in it),
    # never condition_key, which is the same for every forest of one generator
    for seed in range(3):
        for i, v in enumerate(("a", "b", "c")):
            folder = tmp_path / f"{v}{seed}"
            _write(folder, v, seed, rmse=0.1 * (i + 1), nees=2.0, collisions=i)
            (folder / ".hydra" / "overrides.yaml").unlink()
            m = json.loads((folder / "metrics.json").read_text())
            m.update(episode_key=f"forest{seed}", condition_key="forests")
            (folder / "metrics.json").write_text(json.dumps(m))
    rows = {(r["outcome"], r["predictor"]): r for r in predictor_table(_runs(tmp_path))}
    assert rows[("collision_events", "rmse_pose_m")]["conditions"] == 3


def test_runs_of_two_conditions_are_refused_not_pooled(tmp_path, capsys):
    # a forest navigation sweep and a webmap sweep used to share the estimators' rows
    for seed in range(2):
        for i, v in enumerate(("a", "b")):
            _write(tmp_path / "forest" / f"{v}{seed}", v, seed, 0.1, 2.0, i)
            _write(tmp_path / "webmap" / f"{v}{seed}", v, seed, 0.1, 2.0, i)
    for path in (tmp_path / "webmap").rglob("metrics.json"):
        m = json.loads(path.read_text())
        m.update(world="webmap", condition_key="w" * 64)
        path.write_text(json.dumps(m))
    assert len(totals_table(_runs(tmp_path / "forest"))) == 2
    with pytest.raises(ReportError, match=r"the runs hold 2 conditions .*webmap, 4 runs"):
        load_navigation([tmp_path])
    assert main([str(tmp_path / "forest"), str(tmp_path / "webmap")]) == 2
    err = capsys.readouterr().err
    assert "report each sweep (condition) apart" in err and err.count("\n") == 1


def test_the_first_line_names_the_failed_and_missing_jobs(tmp_path, capsys):
    sweep = tmp_path / "sweep"
    for seed in range(3):
        _write(sweep / str(seed), "a", seed, 0.1, 2.0, 0)
    (sweep / "2" / "metrics.json").unlink()             # job 2 failed: its folder, no metrics
    (sweep / "multirun.yaml").write_text(
        "hydra:\n  overrides:\n    task: []\n  sweeper:\n    params:\n      variant: a\n"
        "      seed: 0,1,2,3\n")
    assert main([str(sweep)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("jobs: INCOMPLETE: 2 of 4 jobs failed or missing: #2 failed")
    assert "#3 missing (variant=a seed=3)" in out.splitlines()[0]
    assert "| a | 2 | 6 / 6 / 6 | 0 |" in out


@pytest.mark.parametrize("key, value", [("goal_share", "all"), ("min_clearance_m", [1.0]),
                                        ("goals_reached", float("nan")),
                                        ("goal_errors_m", [0.2, "far"])])
def test_a_value_the_tables_read_that_is_not_a_number_is_named(tmp_path, capsys, key, value):
    _write(tmp_path / "run" / "a0", "a", 0, 0.1, 2.0, 0)
    _write(tmp_path / "run" / "b0", "b", 0, 0.2, 5.0, 1)
    path = tmp_path / "run" / "a0" / "metrics.json"
    m = json.loads(path.read_text())
    m[key] = value
    path.write_text(json.dumps(m))
    assert main([str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert f"'{path}': {'metric ' if key != 'goal_errors_m' else ''}{key} = " in err
    assert "is not a" in err and err.count("\n") == 1
