"""The navigation predictor table: pooled and within-condition rank correlations."""

from __future__ import annotations

import json

import pytest

from testbed.app.report.predictors import main, predictor_table


def _write(folder, variant, seed, rmse, nees, collisions):
    folder.mkdir(parents=True)
    (folder / ".hydra").mkdir()
    (folder / ".hydra" / "overrides.yaml").write_text(f"- variant={variant}\n- seed={seed}\n")
    m = {"variant": variant, "seed": seed, "particles": 1, "episode_sha256": f"{variant}{seed}",
         "rmse_pose_m": rmse, "rmse_landmarks_m": rmse, "nees_position_median": nees,
         "goal_share": 1.0 / (1.0 + collisions), "collision_events": collisions,
         "contact_time_s": 0.5 * collisions, "min_clearance_m": 1.0 - 0.1 * collisions,
         "path_length_ratio": 1.0}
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
    assert main([str(tmp_path / "run")]) == 0
    assert "| collision_events | rmse_pose_m |" in capsys.readouterr().out
    (tmp_path / "empty").mkdir()
    assert main([str(tmp_path / "empty")]) == 2
    assert "no metrics.json" in capsys.readouterr().err
