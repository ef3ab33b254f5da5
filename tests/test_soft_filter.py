"""GA/PSO stages inside FastSLAM: configuration errors, placement, records, determinism, and
the synthetic scenario (hybridslam.soft with hybridslam.fastslam and hybridslam.runner).

Scenario facts measured while writing these tests (square_world(60, 80), the first 800 control
steps, M = 50, 12 episodes, three filter seeds each): distinct ancestors (mean over epochs)
FastSLAM 1.0 3.4, faithful hybrid 7.4, corrected hybrid 3.9, each within +-0.2 over the filter
seeds; robot RMSE means over the 12 episodes 0.14-0.23 m (FastSLAM 1.0), 0.15-0.17 m
(faithful), 0.17-0.21 m (corrected): the RMSE of a 12-episode mean moves by +-30 % with the
filter seed alone, so "no worse" below allows 1.5x; median pose NEES 12-28 (FastSLAM 1.0),
150-300 (faithful), 10-35 (corrected).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hybridslam.errors import ConfigError
from hybridslam.evaluation import evaluate
from hybridslam.fastslam import FastSLAM
from hybridslam.metrics import rmse_position
from hybridslam.runner import OnlineRun, run_filter
from hybridslam.soft import GAStage, PSOStage, build_stages, weights_record_arrays
from hybridslam.synthetic import simulate_episode, square_world
from hybridslam.variants import filter_config_from_mapping
from testbed.app.config import variant_spec

VARIANT_DIR = Path(__file__).resolve().parents[1] / "conf" / "variant"
SOFT_VARIANTS = ["ga_fastslam", "pso_fastslam", "ga_pso_fastslam", "ga_pso_fastslam_c"]


def _variant(name, particles=None, **changes):
    spec = variant_spec(name)
    if particles is not None:
        spec["particles"] = particles
    spec.update(changes)
    return spec


def _episode(seed, steps=1200, n_landmarks=60):
    rng = np.random.default_rng(seed)
    lm, wp = square_world(n_landmarks, 80, rng)
    return simulate_episode(lm, wp, rng, loops=1).window(0, steps)


# --- configuration --------------------------------------------------------------------------
@pytest.mark.parametrize(
    "stages, key",
    [
        ([{"kind": "tabu"}], "variant.stages[0].kind"),
        ([{"generations": 2}], "variant.stages[0].kind"),
        ([{"kind": "ga"}, {"kind": "pso", "iterations": 0}], "variant.stages[1].iterations"),
        ([{"kind": "ga", "generatons": 3}], "generatons"),
        ([{"kind": "ga", "population_share": 1.5}], "variant.stages[0].population_share"),
        ([{"kind": "ga", "correction": "magic"}], "variant.stages[0].correction"),
        ([{"kind": "ga", "correction": "importance", "elite_share": 0.1}], "elite_share"),
        ([{"kind": "ga", "placement": "proposal"}], "variant.stages[0].placement"),
        ([{"kind": "pso", "topology": "ring"}], "variant.stages[0].topology"),
        ([{"kind": "pso", "placement": "after_resampling", "correction": "importance"}],
         "cannot sit at placement='after_resampling'"),
        ([{"kind": "pso", "correction": "metropolis", "topology": "swarm"}], "topology"),
        ([{"kind": "pso", "c1": "fast"}], "variant.stages[0].c1"),
        ([{"kind": "pso", "record_weights": "yes"}], "record_weights"),
    ],
)
def test_bad_stage_options_raise_config_errors_naming_the_key(stages, key):
    with pytest.raises(ConfigError, match=key.replace("[", r"\[").replace("]", r"\]")):
        filter_config_from_mapping({"particles": 10, "stages": stages})


def test_stage_lists_must_be_lists_and_labels_unique():
    with pytest.raises(ConfigError, match="list"):
        build_stages({"kind": "ga"})
    stages = build_stages([{"kind": "pso"}, {"kind": "pso", "placement": "after_resampling"}])
    assert [s.label for s in stages] == ["pso", "pso_2"]
    with pytest.raises(ConfigError, match="label"):
        build_stages([{"kind": "ga", "label": "x"}, {"kind": "pso", "label": "x"}])


def test_stages_attach_where_their_placement_says():
    cfg = filter_config_from_mapping(_variant("ga_pso_fastslam"))
    filt = FastSLAM(cfg, np.zeros(3), np.eye(2) * 0.01, np.eye(2) * 0.01,
                    np.random.default_rng(0))
    assert filt.track_prior
    assert [type(s) for s in filt.stages["weights"]] == [GAStage]
    assert [type(s) for s in filt.stages["after_resampling"]] == [PSOStage]
    cfg = filter_config_from_mapping(_variant("pso_fastslam"))
    filt = FastSLAM(cfg, np.zeros(3), np.eye(2) * 0.01, np.eye(2) * 0.01,
                    np.random.default_rng(0))
    assert [type(s) for s in filt.stages["proposal"]] == [PSOStage]


# --- running --------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def short_episode():
    return _episode(11, steps=500, n_landmarks=40)


@pytest.mark.parametrize("name", SOFT_VARIANTS)
def test_every_variant_file_runs_and_is_deterministic(short_episode, name):
    cfg = filter_config_from_mapping(_variant(name, particles=30))
    a = run_filter(short_episode, cfg, seed=3)
    b = run_filter(short_episode, filter_config_from_mapping(_variant(name, particles=30)), seed=3)
    c = run_filter(short_episode, cfg, seed=4)
    np.testing.assert_array_equal(a.pose_mean, b.pose_mean)
    np.testing.assert_array_equal(a.landmark_mean, b.landmark_mean)
    assert a.summary == b.summary and a.extras == b.extras
    assert not np.array_equal(a.pose_mean, c.pose_mean)
    assert np.all(np.isfinite(a.pose_mean)) and np.all(np.isfinite(a.pose_cov))
    assert rmse_position(a.pose_mean, short_episode.truth_pose) < 1.0
    # a record of how often each stage ran, one call per epoch
    for stage in cfg.stages:
        assert a.summary[f"{stage.label}_epochs"] == len(a.epoch_step)
        assert a.records["moves"][stage.label].epochs == len(a.epoch_step)


def test_a_user_composed_pipeline_runs(short_episode):
    stages = [
        {"kind": "pso", "topology": "particle", "correction": "importance"},
        {"kind": "ga", "correction": "metropolis", "generations": 1},
        {"kind": "pso", "placement": "after_resampling", "topology": "particle",
         "correction": "metropolis", "agents": 3, "iterations": 2},
        {"kind": "ga", "population_share": 0.3},
    ]
    res = run_filter(short_episode, filter_config_from_mapping(
        {"particles": 20, "proposal": "fastslam2", "stages": stages}), seed=0)
    assert np.all(np.isfinite(res.pose_mean))
    assert {"pso_epochs", "ga_epochs", "pso_2_epochs", "ga_2_epochs"} <= set(res.summary)
    for label in ("pso", "ga", "pso_2"):
        assert 0.0 < res.summary[f"{label}_acceptance"] <= 1.0
        moves = res.records["moves"][label]
        assert res.summary[f"{label}_acceptance"] == moves.accepted / moves.proposed
    # the faithful GA counts moves, not acceptances
    assert res.summary["ga_2_moved"] > 0 and "ga_2_accepted" not in res.summary


def test_weight_records_show_the_ga_raising_the_weak_weights(short_episode):
    spec = _variant("ga_fastslam", particles=30)
    spec["stages"][0]["record_weights"] = True
    res = run_filter(short_episode, filter_config_from_mapping(spec), seed=1)
    arr = weights_record_arrays(res)
    e = len(res.epoch_step)
    assert arr["log_weights_before"].shape == arr["log_weights_after"].shape == (e, 30)
    assert arr["epoch"].tolist() == list(range(e)) and set(arr["stage"]) == {"ga"}
    assert np.all(arr["log_weights_after"] <= 0) and np.all(arr["log_weights_after"].max(1) == 0)
    # the GA's purpose: the weights are more even after it than before
    assert np.mean(arr["ess_after"]) > 1.1 * np.mean(arr["ess_before"])
    assert np.mean(arr["spread_after"]) < np.mean(arr["spread_before"])
    assert np.mean(arr["ess_after"] >= arr["ess_before"] - 1e-9) > 0.9
    empty = weights_record_arrays([])
    assert empty["log_weights_before"].shape == (0, 0) and empty["ess_after"].shape == (0,)


def test_record_weights_flag_of_the_config_records_every_stage(short_episode):
    cfg = filter_config_from_mapping(_variant("ga_pso_fastslam_c", particles=20,
                                              record_weights=True))
    run = OnlineRun(cfg, short_episode.initial_pose, short_episode.odometry_cov,
                    short_episode.observation_cov, seed=0)
    z = np.stack([short_episode.obs_range, short_episode.obs_bearing], axis=1)
    steps = np.unique(short_episode.obs_step)[:5]
    prev = 0
    for k in steps:
        run.advance(short_episode.odometry[prev:k + 1], short_episode.control_dt[prev:k + 1])
        prev = k + 1
        rows = short_episode.obs_step == k
        run.observe(k, z[rows], short_episode.obs_id[rows])
    res = run.finish()
    arr = weights_record_arrays(res)
    assert arr["stage"].tolist() == ["ga", "pso"] * len(steps)
    assert arr["epoch"].tolist() == np.repeat(np.arange(len(steps)), 2).tolist()


# --- the synthetic scenario -----------------------------------------------------------------
SEEDS = range(12)


@pytest.fixture(scope="module")
def scenario_runs():
    out = {}
    for seed in SEEDS:
        ep = _episode(seed, steps=800)
        for name in ("fastslam1", "ga_pso_fastslam", "ga_pso_fastslam_c"):
            r = run_filter(ep, filter_config_from_mapping(_variant(name, particles=50)), seed)
            m = evaluate(r, ep)
            out.setdefault(name, []).append(
                (m["rmse_pose_m"], float(np.mean(r.ancestors)), m["nees_pose_median"],
                 r.resamples))
    return {k: np.array(v) for k, v in out.items()}


def test_the_hybrid_keeps_more_ancestors_and_is_no_less_accurate(scenario_runs):
    fs1, hyb = scenario_runs["fastslam1"], scenario_runs["ga_pso_fastslam"]
    assert np.mean(hyb[:, 1] > fs1[:, 1]) > 0.9, (hyb[:, 1], fs1[:, 1])
    assert np.mean(hyb[:, 1]) > 1.5 * np.mean(fs1[:, 1])
    assert np.mean(hyb[:, 3]) < 0.7 * np.mean(fs1[:, 3])  # it resamples less often
    assert np.mean(hyb[:, 0]) < 1.5 * np.mean(fs1[:, 0]), (hyb[:, 0], fs1[:, 0])


def test_the_faithful_hybrid_is_overconfident_and_the_corrected_one_much_less(scenario_runs):
    fs1 = np.median(scenario_runs["fastslam1"][:, 2])
    faithful = np.median(scenario_runs["ga_pso_fastslam"][:, 2])
    corrected = np.median(scenario_runs["ga_pso_fastslam_c"][:, 2])
    assert faithful > 4.0 * fs1, (faithful, fs1)
    assert corrected < faithful / 3.0, (corrected, faithful)


def test_the_corrected_hybrid_keeps_ancestors_at_no_worse_accuracy(scenario_runs):
    fs1, cor = scenario_runs["fastslam1"], scenario_runs["ga_pso_fastslam_c"]
    assert np.mean(cor[:, 1]) > np.mean(fs1[:, 1])
    assert np.mean(cor[:, 0]) < 1.5 * np.mean(fs1[:, 0]), (cor[:, 0], fs1[:, 0])

def test_weights_png_is_drawn_from_the_record(short_episode, tmp_path):
    from testbed.app.plots_weights import plot_weights

    spec = _variant("ga_pso_fastslam", particles=20)
    for stage in spec["stages"]:
        stage["record_weights"] = True
    res = run_filter(short_episode, filter_config_from_mapping(spec), seed=0)
    arrays = weights_record_arrays(res)
    np.savez(tmp_path / "weights.npz", **arrays)
    loaded = dict(np.load(tmp_path / "weights.npz"))
    out = plot_weights(tmp_path / "weights.png", loaded, title="ga_pso_fastslam")
    assert out is not None and (tmp_path / "weights.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert plot_weights(tmp_path / "none.png", weights_record_arrays([])) is None
    assert not (tmp_path / "none.png").exists()
