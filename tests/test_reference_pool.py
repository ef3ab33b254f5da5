"""Pooling R reference runs (hybridslam.reference): the pooled mean, one run's Monte Carlo
error, and the squared distance from the reference's expectation without the reference's own
variance, unbiased over replications."""

from __future__ import annotations

import numpy as np
import pytest

from hybridslam.reference import pool_references, posterior_distances, reference_distances


def _runs(rng, centre, sd, runs, ids=(0, 1, 2), landmarks=None):
    k = centre.shape[0]
    poses = [centre + rng.normal(0.0, sd, (k, 3)) for _ in range(runs)]
    lms = [landmarks + rng.normal(0.0, sd, landmarks.shape) for _ in range(runs)]
    return poses, [np.array(ids)] * runs, lms


def test_one_run_pools_to_itself_and_has_no_error_estimate():
    rng = np.random.default_rng(0)
    pose, ids, lm = rng.normal(size=(6, 3)), np.array([4, 1, 7]), rng.normal(size=(3, 2))
    ref = pool_references([pose], [ids], [lm])
    assert np.array_equal(ref.pose[:, :2], pose[:, :2]) and ref.pose_var is None
    assert list(ref.landmark_ids) == [1, 4, 7]
    assert np.array_equal(ref.landmarks, lm[[1, 0, 2]])
    est = pose + 0.5
    d = posterior_distances(est, ids, lm, ref)
    single = reference_distances(est, ids, lm, pose, ids, lm)
    assert d["rmse_pose_ref_m"] == single["rmse_pose_ref_m"]
    part = reference_distances(est, ids[[2, 0]], lm[[2, 0]] + 1.0, pose, ids, lm)
    d = posterior_distances(est, ids[[2, 0]], lm[[2, 0]] + 1.0, ref)
    assert d["rmse_landmarks_ref_m"] == part["rmse_landmarks_ref_m"]
    assert d["landmarks_ref_common"] == part["landmarks_ref_common"] == 2
    assert d["reference_runs"] == 1 and d["rmse_pose_post_m"] is None
    assert d["reference_mc_landmarks_m"] is None


def test_pooling_keeps_the_ids_every_run_holds_and_averages_headings_on_the_circle():
    a = np.array([[0.0, 0.0, np.pi - 0.1]])
    b = np.array([[2.0, 4.0, -np.pi + 0.1]])
    ref = pool_references([a, b], [np.array([3, 1, 2]), np.array([2, 3])],
                          [np.array([[3.0, 3.0], [1.0, 1.0], [2.0, 2.0]]),
                           np.array([[4.0, 2.0], [5.0, 3.0]])])
    assert ref.pose[0, :2] == pytest.approx([1.0, 2.0])
    assert abs(abs(ref.pose[0, 2]) - np.pi) < 1e-12        # not 0, the arithmetic mean
    assert list(ref.landmark_ids) == [2, 3]
    assert ref.landmarks == pytest.approx(np.array([[3.0, 2.0], [4.0, 3.0]]))
    # s2 = 1/(R-1) sum_j |r_j - rbar|^2 = 2 * (1 + 4) for the pose
    assert ref.pose_var == pytest.approx([10.0])
    with pytest.raises(ValueError, match="R >= 1"):
        pool_references([], [], [])


def test_the_reference_variance_is_removed_without_bias():
    """Estimate at distance 1 m (x) from the reference's expectation, references with 2 m of
    Monte Carlo error per coordinate: the raw squared distance is 1 + 8/R on average, the
    posterior form 1, and one run's error sqrt(8)."""
    rng = np.random.default_rng(7)
    centre = np.zeros((50, 3))
    landmarks = np.zeros((3, 2))
    est = centre + np.array([1.0, 0.0, 0.0])
    est_lm = landmarks + np.array([0.0, 1.0])
    for runs in (2, 4):
        raw, post, post_lm, mc = [], [], [], []
        for _ in range(400):
            ref = pool_references(*_runs(rng, centre, 2.0, runs, landmarks=landmarks))
            d = posterior_distances(est, np.arange(3), est_lm, ref)
            raw.append(d["rmse_pose_ref_m"] ** 2)
            post.append(d["msd_pose_post_m2"])
            post_lm.append(d["msd_landmarks_post_m2"])
            mc.append(d["reference_mc_pose_m"] ** 2)
        se = np.std(post) / np.sqrt(len(post))
        assert np.mean(raw) == pytest.approx(1.0 + 8.0 / runs, abs=5 * np.std(raw) / 20)
        assert abs(np.mean(post) - 1.0) < 5 * se
        assert abs(np.mean(post_lm) - 1.0) < 5 * np.std(post_lm) / 20
        assert np.mean(mc) == pytest.approx(8.0, rel=0.05)
        # the naive distance to the pool is biased by the reference's own variance
        assert np.mean(raw) - 1.0 > 10 * se


def test_each_landmark_loses_its_own_reference_variance_whatever_the_ids_order():
    """Landmarks of different Monte Carlo spreads, references listing them in shuffled orders,
    an estimate holding some of them and one the references lack: the landmark msd is unbiased
    only if every landmark's variance is matched to its own distance."""
    rng = np.random.default_rng(11)
    ids = np.array([3, 8, 5, 1])
    sd = np.array([0.1, 3.0, 0.5, 1.5])                  # per landmark, per coordinate
    est_ids = np.array([5, 99, 8])                        # 99: no reference holds it
    est_lm = np.array([[1.0, 0.0], [7.0, 7.0], [0.0, 2.0]])
    truth_msd = np.mean([1.0, 4.0])                       # over ids 5 and 8
    pose = np.zeros((5, 3))
    msd, mc = [], []
    for _ in range(2000):
        orders = [rng.permutation(4) for _ in range(3)]
        lms = [(rng.normal(0.0, 1.0, (4, 2)) * sd[:, None])[o] for o in orders]
        ref = pool_references([pose] * 3, [ids[o] for o in orders], lms)
        d = posterior_distances(pose, est_ids, est_lm, ref)
        assert d["landmarks_ref_common"] == 2
        msd.append(d["msd_landmarks_post_m2"])
        mc.append(d["reference_mc_landmarks_m"] ** 2)
    assert abs(np.mean(msd) - truth_msd) < 5 * np.std(msd) / np.sqrt(len(msd))
    # one run's error over all the pool's ids: mean of 2 sd^2
    assert np.mean(mc) == pytest.approx(np.mean(2 * sd ** 2), rel=0.05)
