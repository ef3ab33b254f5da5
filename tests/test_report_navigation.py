"""The navigation tables: totals per estimator, and pooled and within-condition rank
correlations of outcomes with accuracy and consistency."""

from __future__ import annotations

import json

import pytest

from testbed.app.report.navigation import main, predictor_table, totals_table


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
    rows = {(r["outcome"], r["predictor"]): r for r in predictor_table([tmp_path])}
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
    assert "no metrics.json" in capsys.readouterr().err


def test_totals_add_up_the_runs(tmp_path):
    for seed in range(4):
        for i, v in enumerate(("a", "b")):
            _write(tmp_path / f"{v}{seed}", v, seed, rmse=0.1, nees=2.0, collisions=i * seed % 2)
    rows = {r["variant"]: r for r in totals_table([tmp_path])}
    assert rows["a"]["runs"] == 4 and rows["a"]["goals_total"] == 12
    assert rows["a"]["runs_with_contact"] == 0 and rows["b"]["runs_with_contact"] == 2
    assert rows["b"]["goals_reached"] == 10 and rows["b"]["contact_time_s"] == 1.0
    assert rows["b"]["replans"] == 10
    assert rows["a"]["planning_adds_mean"] == 0.1
    assert abs(rows["a"]["claim_error_median_m"] - 0.3) < 1e-12
