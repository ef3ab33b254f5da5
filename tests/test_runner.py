"""The runner: one call over an episode, epochs, seeds, resample policies, configs, evaluation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hybridslam.config import FilterConfig
from hybridslam.episode import Episode
from hybridslam.errors import ConfigError
from hybridslam.evaluation import evaluate
from hybridslam.noise import resolve_estimator_noise
from hybridslam.runner import OnlineRun, run_filter, split_epochs
from hybridslam.synthetic import simulate_episode, square_world
from hybridslam.variants import filter_config_from_mapping


@pytest.fixture(scope="module")
def short_episode():
    """12 s of the dense synthetic scenario: 480 steps, 60 epochs, ~12 observations each."""
    rng = np.random.default_rng(3)
    lm, wp = square_world(60, 80, rng)
    return simulate_episode(lm, wp, rng, loops=1).window(0, 480)


def _run(ep, seed=0, **cfg):
    cfg.setdefault("particles", 40)
    return run_filter(ep, FilterConfig(**cfg), seed=seed)


def _numbers(r):
    return [r.pose_mean, r.pose_cov, r.best_pose, r.neff, r.ancestors, r.resampled,
            r.landmark_ids, r.landmark_mean, r.landmark_cov, r.epoch_step]


@pytest.mark.parametrize("proposal", ["fastslam1", "fastslam2"])
def test_same_seed_same_numbers_other_seed_other_numbers(short_episode, proposal):
    a = _run(short_episode, 11, proposal=proposal)
    b = _run(short_episode, 11, proposal=proposal)
    c = _run(short_episode, 12, proposal=proposal)
    for x, y in zip(_numbers(a), _numbers(b), strict=True):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a.pose_mean, c.pose_mean)
    assert not np.array_equal(a.landmark_mean, c.landmark_mean)
    np.testing.assert_array_equal(a.epoch_step, c.epoch_step)


def test_result_shapes_and_bookkeeping(short_episode):
    ep = short_episode
    r = _run(ep, proposal="fastslam2", particles=30)
    k = ep.n_steps
    assert r.pose_mean.shape == (k, 3) and r.best_pose.shape == (k, 3)
    assert r.pose_cov.shape == (k, 3, 3)
    np.testing.assert_allclose(r.pose_cov, np.swapaxes(r.pose_cov, 1, 2), atol=1e-15)
    assert np.all(np.linalg.eigvalsh(r.pose_cov)[:, 0] > -1e-12)
    assert np.all(r.pose_mean[:, 2] >= -np.pi) and np.all(r.pose_mean[:, 2] < np.pi)
    # synthetic epochs never repeat an id, so there is one epoch per observation step
    np.testing.assert_array_equal(r.epoch_step, np.unique(ep.obs_step))
    assert r.neff.shape == r.ancestors.shape == r.resampled.shape == r.epoch_step.shape
    assert np.all((r.neff >= 1 - 1e-9) & (r.neff <= 30 + 1e-9))
    assert np.all((r.ancestors >= 1) & (r.ancestors <= 30)) and np.all(np.diff(r.ancestors) <= 0)
    np.testing.assert_array_equal(np.sort(r.landmark_ids), np.unique(ep.obs_id))
    assert r.landmark_mean.shape == (len(r.landmark_ids), 2)
    assert r.landmark_cov.shape == (len(r.landmark_ids), 2, 2)
    assert r.particles == 30 and r.variant == "fastslam1"  # the default name
    assert 0 < r.filter_wall_s <= r.total_wall_s


def test_resample_policies(short_episode):
    never = _run(short_episode, resample_policy="never")
    assert never.resamples == 0 and not never.resampled.any()
    np.testing.assert_array_equal(never.ancestors, 40)
    always = _run(short_episode, resample_policy="always")
    assert always.resamples == len(always.epoch_step) == len(np.unique(short_episode.obs_step))
    assert always.resampled.all()
    ess = _run(short_episode, resample_policy="ess", resample_threshold=0.5)
    np.testing.assert_array_equal(ess.resampled, ess.neff < 0.5 * 40)
    assert 0 < ess.resamples < len(ess.epoch_step)
    # never resampling with this much information degenerates the weights
    assert never.neff[-1] < 2.0


def _tiny_episode(obs_step, obs_id, k=4):
    j = len(obs_step)
    return Episode(
        control_t=0.1 * np.arange(1, k + 1),
        control_dt=np.full(k, 0.1),
        odometry=np.tile([1.0, 0.0], (k, 1)),
        obs_step=np.asarray(obs_step),
        obs_range=np.linspace(3.0, 5.0, j),
        obs_bearing=np.linspace(-0.5, 0.5, j),
        obs_id=np.asarray(obs_id),
        initial_pose=np.zeros(3),
        truth_pose=np.column_stack([0.1 * np.arange(1, k + 1), np.zeros(k), np.zeros(k)]),
        odometry_cov=np.diag([0.01, 0.001]),
        observation_cov=np.diag([0.01, 0.0003]),
    )


def test_split_epochs():
    steps = np.array([1, 1, 1, 1, 3, 3])
    ids = np.array([5, 2, 5, 5, 7, 8])
    epochs = split_epochs(steps, ids)
    assert [s for s, _ in epochs] == [1, 1, 1, 3]
    assert [r.tolist() for _, r in epochs] == [[0, 1], [2], [3], [4, 5]]
    # every observation exactly once, in order within its step
    assert sorted(np.concatenate([r for _, r in epochs]).tolist()) == list(range(6))
    # unknown (-1) observations never split an epoch, whatever else is in it
    unknown = split_epochs(np.array([0, 0, 0, 1]), np.array([-1, -1, 4, 4]))
    assert [(s, r.tolist()) for s, r in unknown] == [(0, [0, 1, 2]), (1, [3])]
    mixed = split_epochs(np.array([2, 2, 2, 2]), np.array([-1, 3, 3, -1]))
    assert [(s, r.tolist()) for s, r in mixed] == [(2, [0, 1, 3]), (2, [2])]
    single = split_epochs(np.array([5, 5]), np.array([-1, -1]))
    assert [(s, r.tolist()) for s, r in single] == [(5, [0, 1])]
    assert split_epochs(np.zeros(0, int), np.zeros(0, int)) == []


def test_an_epoch_with_a_repeated_id_is_split(tmp_path):
    ep = _tiny_episode([1, 1, 1, 2], [0, 1, 0, 1])
    r = run_filter(ep, FilterConfig(particles=10), seed=0)
    np.testing.assert_array_equal(r.epoch_step, [1, 1, 2])
    np.testing.assert_array_equal(np.sort(r.landmark_ids), [0, 1])
    assert r.pose_mean.shape == (4, 3)


def test_known_association_refuses_unknown_ids():
    ep = _tiny_episode([1, 2], [0, -1])
    with pytest.raises(ConfigError, match="obs_id -1.*association=unknown"):
        run_filter(ep, FilterConfig(particles=5, association="known"), seed=0)


@pytest.mark.parametrize(
    "kw, key",
    [
        ({"particles": 0}, "particles"),
        ({"particles": -3}, "particles"),
        ({"particles": 2.5}, "particles"),
        ({"resample_threshold": 1.5}, "resample_threshold"),
        ({"resample_threshold": 0.0}, "resample_threshold"),
        ({"resampler": "sistematic"}, "resampler"),
        ({"resample_policy": "sometimes"}, "resample_policy"),
        ({"proposal": "fastslam3"}, "proposal"),
        ({"map_estimate": "median"}, "map_estimate"),
        ({"association": "magic"}, "association"),
        ({"odometry_cov_scale": 0.0}, "odometry_cov_scale"),
        ({"observation_cov": [[1.0, 2.0], [2.0, 1.0]]}, "observation_cov"),
        ({"odometry_cov": [0.1]}, "odometry_cov"),
    ],
)
def test_config_errors_name_the_key(kw, key):
    with pytest.raises(ConfigError, match=key):
        FilterConfig(**kw)
    with pytest.raises(ConfigError, match=f"variant: .*{key}"):
        filter_config_from_mapping(kw)


def test_variant_mapping():
    cfg = filter_config_from_mapping(
        {"name": "fs2", "proposal": "fastslam2", "particles": 7, "kind": "fastslam",
         "odometry_cov": [0.3, 0.05]}
    )
    assert cfg.name == "fs2" and cfg.particles == 7 and cfg.proposal == "fastslam2"
    np.testing.assert_allclose(cfg.odometry_cov, np.diag([0.09, 0.0025]))
    with pytest.raises(ConfigError, match="here: unknown key.*partcles"):
        filter_config_from_mapping({"partcles": 10}, where="here")


def test_resolve_noise_precedence_and_scales():
    ep = _tiny_episode([1], [0])
    noise = resolve_estimator_noise(FilterConfig(), ep.odometry_cov, ep.observation_cov)
    assert (noise.odometry_source, noise.observation_source) == ("nominal", "nominal")
    odo, obs = noise
    np.testing.assert_array_equal(odo, ep.odometry_cov)
    np.testing.assert_array_equal(obs, ep.observation_cov)
    cfg = FilterConfig(odometry_cov=[0.5, 0.1], odometry_cov_scale=2.0, observation_cov_scale=3.0)
    noise = resolve_estimator_noise(cfg, ep.odometry_cov, ep.observation_cov)
    assert noise.odometry_source == "variant" and noise.observation_source == "nominal"
    odo, obs = noise
    np.testing.assert_allclose(odo, np.diag([0.5, 0.02]))
    # a variant mapping resolves as its FilterConfig does
    spec = {"odometry_cov": [0.5, 0.1], "odometry_cov_scale": 2.0, "observation_cov_scale": 3.0}
    for a, b in zip(resolve_estimator_noise(spec, ep.odometry_cov, ep.observation_cov),
                    (odo, obs), strict=True):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(ConfigError, match="here: observation_cov_scale"):
        resolve_estimator_noise({"observation_cov_scale": 0}, ep.odometry_cov, None, "here")
    np.testing.assert_allclose(obs, 3.0 * ep.observation_cov)
    bare = Episode(**{**ep.arrays(), "odometry_cov": None})
    with pytest.raises(ConfigError, match="odometry_cov"):
        run_filter(bare, FilterConfig(particles=3))
    bare = Episode(**{**ep.arrays(), "observation_cov": None})
    with pytest.raises(ConfigError, match="observation_cov"):
        resolve_estimator_noise(FilterConfig(), bare.odometry_cov, bare.observation_cov)


@pytest.mark.parametrize("proposal", ["fastslam1", "fastslam2"])
def test_online_run_reproduces_run_filter(short_episode, proposal):
    """Step-by-step driving draws the same random numbers as the block replay."""
    ep = short_episode.window(0, 200)
    cfg = FilterConfig(proposal=proposal, particles=25)
    batch = run_filter(ep, cfg, seed=4)
    online = OnlineRun(cfg, ep.initial_pose, ep.odometry_cov, ep.observation_cov, seed=4)
    z = np.column_stack([ep.obs_range, ep.obs_bearing])
    for k in range(ep.n_steps):
        rows = np.flatnonzero(ep.obs_step == k)
        online.step(ep.odometry[k], ep.control_dt[k], z[rows], ep.obs_id[rows], step_index=k)
        np.testing.assert_allclose(online.pose_estimate(), batch.pose_mean[k], atol=1e-9)
    res = online.finish()
    np.testing.assert_allclose(res.pose_mean, batch.pose_mean, atol=1e-9)
    np.testing.assert_allclose(res.pose_cov, batch.pose_cov, atol=1e-9)
    np.testing.assert_array_equal(res.resampled, batch.resampled)
    np.testing.assert_allclose(res.landmark_mean, batch.landmark_mean, atol=1e-9)


@pytest.mark.parametrize("proposal", ["fastslam1", "fastslam2"])
def test_zero_length_steps_in_an_episode(short_episode, proposal):
    ep = short_episode.window(0, 120)
    dt = ep.control_dt.copy()
    dt[[0, 1, 50, 51, 52]] = 0.0
    ep = Episode(**{**ep.arrays(), "control_dt": dt, "control_t": np.cumsum(dt)})
    # a known start (initial_pose_std 0): zero-length first steps leave the pose exactly there
    r = _run(ep, proposal=proposal, particles=20, initial_pose_std=(0, 0, 0))
    assert np.all(np.isfinite(r.pose_mean)) and np.all(np.isfinite(r.pose_cov))
    np.testing.assert_allclose(r.pose_mean[0], ep.initial_pose, atol=1e-12)
    steps = set(ep.obs_step.tolist())
    for k in (51, 52):
        if k - 1 not in steps:  # no epoch in between: the estimate does not move
            np.testing.assert_allclose(r.pose_mean[k], r.pose_mean[k - 1], atol=1e-12)


def test_evaluate_on_a_run_with_truth(short_episode):
    ep = short_episode
    r = _run(ep, particles=30)
    out = evaluate(r, ep)
    for key, value in out.items():
        assert value is not None, key
        if isinstance(value, float):
            assert math.isfinite(value), key
    for key in ("rmse_pose_m", "rmse_landmarks_m", "rmse_pose_aligned_m",
                "rmse_landmarks_aligned_m", "nees_pose_mean", "final_position_error_m",
                "filter_us_per_step"):
        assert isinstance(out[key], float), key
    assert out["steps"] == ep.n_steps and out["epochs"] == len(r.epoch_step)
    assert out["landmarks_mapped"] == out["landmarks_matched"] == len(r.landmark_ids)
    assert out["rmse_pose_m"] < 0.5 and out["rmse_landmarks_m"] < 0.8
    assert out["filter_us_per_step"] == pytest.approx(1e6 * r.filter_wall_s / ep.n_steps)


def test_evaluate_without_truth():
    ep = _tiny_episode([1, 2], [0, 1])
    bare = Episode(**{k: v for k, v in ep.arrays().items() if k != "truth_pose"})
    out = evaluate(run_filter(bare, FilterConfig(particles=5)), bare)
    assert out["rmse_pose_m"] is None and out["nees_pose_mean"] is None
    assert out["steps"] == 4 and out["epochs"] == 2


def test_progress_is_reported_monotonically_up_to_the_last_step():
    rng = np.random.default_rng(3)
    lm, wp = square_world(20, 60, rng)
    ep = simulate_episode(lm, wp, rng, loops=1).window(0, 600)
    calls = []
    plain = run_filter(ep, FilterConfig(particles=20), seed=1)
    with_bar = run_filter(ep, FilterConfig(particles=20), seed=1,
                          progress=lambda done, total: calls.append((done, total)))
    assert calls[-1] == (ep.n_steps, ep.n_steps)
    done = [c[0] for c in calls]
    assert done == sorted(done) and len(calls) >= len(np.unique(ep.obs_step))
    assert {c[1] for c in calls} == {ep.n_steps}
    # reporting progress changes nothing in the numbers
    np.testing.assert_array_equal(plain.pose_mean, with_bar.pose_mean)
