"""Metrics: errors, landmark matching, rigid alignment, NEES and its band."""

import numpy as np
import pytest
from scipy.stats import chi2

from hybridslam.errors import ConfigError
from hybridslam.metrics import (
    aligned_rmse,
    alignment_metrics,
    apply_rigid_2d,
    distinct_ancestors,
    landmark_rmse,
    landmark_rmse_assigned,
    nees_band,
    pose_nees,
    pose_rmse_over_time,
    position_errors,
    position_nees,
    rigid_align_2d,
    rmse,
    rmse_position,
)


def _rot(theta):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def _random_spd(rng, k, d):
    a = rng.normal(size=(k, d, d))
    return a @ np.swapaxes(a, 1, 2) + 0.1 * np.eye(d)


# --- positions ------------------------------------------------------------------------------
def test_position_errors_and_rmse_known_values():
    est = np.array([[3.0, 4.0], [1.0, 1.0], [-2.0, 0.0]])
    true = np.array([[0.0, 0.0], [1.0, 1.0], [0.0, 0.0]])
    np.testing.assert_allclose(position_errors(est, true), [5.0, 0.0, 2.0])
    assert rmse([5.0, 0.0, 2.0]) == pytest.approx(np.sqrt(29.0 / 3.0))
    assert np.isnan(rmse([]))


def test_running_rmse_ends_at_total_and_ignores_heading():
    est = np.array([[3.0, 4.0, 1.0], [0.0, 0.0, -3.0], [0.0, 1.0, 0.0]])
    true = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 3.0], [0.0, 0.0, 0.0]])
    run = pose_rmse_over_time(est, true)
    np.testing.assert_allclose(run, [5.0, np.sqrt(25.0 / 2.0), np.sqrt(26.0 / 3.0)])
    assert run[-1] == pytest.approx(rmse_position(est, true))


def test_shape_mismatch_is_config_error():
    with pytest.raises(ConfigError, match="true_xy"):
        position_errors(np.zeros((3, 2)), np.zeros((4, 2)))
    with pytest.raises(ConfigError, match="est_pose"):
        rmse_position(np.zeros((3, 2)), np.zeros((3, 3)))


# --- landmarks ------------------------------------------------------------------------------
def test_landmark_rmse_matches_by_id_not_by_order():
    true_ids = np.array([10, 11, 12, 13])
    true_xy = np.array([[0.0, 0.0], [5.0, 0.0], [0.0, 5.0], [5.0, 5.0]])
    est_ids = np.array([13, 99, 10, 12])  # 11 unseen, 99 spurious
    est_xy = np.array([[5.0, 6.0], [50.0, 50.0], [0.0, 0.0], [3.0, 5.0]])
    out = landmark_rmse(est_ids, est_xy, true_ids, true_xy)
    assert out["n_matched"] == 3 and out["n_estimated"] == 4 and out["n_true"] == 4
    assert out["rmse"] == pytest.approx(np.sqrt((1.0 + 0.0 + 9.0) / 3.0))


def test_landmark_rmse_without_overlap_is_nan_and_duplicates_rejected():
    out = landmark_rmse([1], [[0.0, 0.0]], [2], [[0.0, 0.0]])
    assert np.isnan(out["rmse"]) and out["n_matched"] == 0
    with pytest.raises(ConfigError, match="unique"):
        landmark_rmse([1, 1], np.zeros((2, 2)), [1], np.zeros((1, 2)))


def test_assignment_recovers_a_permutation():
    rng = np.random.default_rng(0)
    true_xy = rng.uniform(-20, 20, size=(12, 2))
    perm = rng.permutation(12)
    est_xy = true_xy[perm] + rng.normal(scale=0.05, size=(12, 2))
    out = landmark_rmse_assigned(est_xy, true_xy, gate=1.0)
    assert out["n_matched"] == 12
    np.testing.assert_array_equal(out["pairs"][:, 1], perm)
    assert out["rmse"] == pytest.approx(rmse(position_errors(est_xy, true_xy[perm])))


def test_assignment_gate_leaves_far_landmarks_unmatched():
    true_xy = np.array([[0.0, 0.0], [10.0, 0.0], [20.0, 0.0]])
    est_xy = np.array([[0.3, 0.0], [10.0, 0.4], [20.0, 3.0], [40.0, 0.0]])
    out = landmark_rmse_assigned(est_xy, true_xy, gate=1.0)
    assert out["n_matched"] == 2 and out["n_estimated"] == 4 and out["n_true"] == 3
    np.testing.assert_array_equal(out["pairs"], [[0, 0], [1, 1]])
    assert out["rmse"] == pytest.approx(np.sqrt((0.09 + 0.16) / 2.0))
    ungated = landmark_rmse_assigned(est_xy, true_xy, gate=np.inf)
    assert ungated["n_matched"] == 3


def test_assignment_prefers_more_gated_matches_over_a_smaller_ungated_cost():
    # A sits on X; B-Y is 1.1 apart (beyond the gate) while A-Y and B-X are 0.95. The ungated
    # optimum A-X, B-Y (cost 1.21) would keep one match; the gated one keeps two.
    phi = np.arcsin(0.55 / 0.95)
    x, y = [0.0, 0.0], [0.95 * np.cos(phi), -0.95 * np.sin(phi)]
    a, b = [0.0, 0.0], [0.95 * np.cos(phi), 0.95 * np.sin(phi)]
    out = landmark_rmse_assigned(np.array([a, b]), np.array([x, y]), gate=1.0)
    assert out["n_matched"] == 2
    np.testing.assert_array_equal(out["pairs"], [[0, 1], [1, 0]])
    assert out["rmse"] == pytest.approx(0.95)


def test_assignment_empty_and_bad_gate():
    out = landmark_rmse_assigned(np.zeros((0, 2)), np.ones((3, 2)), gate=2.0)
    assert out["n_matched"] == 0 and np.isnan(out["rmse"]) and out["pairs"].shape == (0, 2)
    for gate in (0.0, -1.0, float("nan")):
        with pytest.raises(ConfigError, match="gate"):
            landmark_rmse_assigned(np.zeros((1, 2)), np.zeros((1, 2)), gate)


# --- rigid alignment ------------------------------------------------------------------------
def test_known_rigid_motion_is_recovered_exactly():
    rng = np.random.default_rng(1)
    for _ in range(50):
        theta = rng.uniform(-np.pi, np.pi)
        t = rng.uniform(-100, 100, size=2)
        src = rng.normal(scale=10.0, size=(rng.integers(2, 40), 2))
        dst = src @ _rot(theta).T + t
        rot, t_hat = rigid_align_2d(src, dst)
        np.testing.assert_allclose(rot, _rot(theta), atol=1e-12)
        np.testing.assert_allclose(t_hat, t, atol=1e-9)
        np.testing.assert_allclose(apply_rigid_2d(rot, t_hat, src), dst, atol=1e-9)
        assert aligned_rmse(src, dst) < 1e-9


def test_reflected_input_gives_the_best_rotation_not_a_reflection():
    rng = np.random.default_rng(2)
    src = rng.normal(size=(30, 2))
    dst = src * np.array([-1.0, 1.0]) + np.array([2.0, -1.0])  # a mirror image
    rot, t = rigid_align_2d(src, dst)
    assert np.linalg.det(rot) == pytest.approx(1.0)
    np.testing.assert_allclose(rot.T @ rot, np.eye(2), atol=1e-12)

    def cost(theta):
        r = _rot(theta)
        shift = dst.mean(0) - r @ src.mean(0)
        return np.sum((src @ r.T + shift - dst) ** 2)

    best = np.sum((apply_rigid_2d(rot, t, src) - dst) ** 2)
    grid = np.linspace(-np.pi, np.pi, 3601)
    assert best <= min(cost(th) for th in grid) + 1e-9
    assert best > 1.0  # no rotation can undo a mirror


def test_weights_ignore_zero_weight_outliers():
    rng = np.random.default_rng(3)
    src = rng.normal(size=(20, 2))
    dst = src @ _rot(0.7).T + [1.0, 2.0]
    dst[:3] += 50.0
    w = np.ones(20)
    w[:3] = 0.0
    rot, t = rigid_align_2d(src, dst, weights=w)
    np.testing.assert_allclose(rot, _rot(0.7), atol=1e-12)
    np.testing.assert_allclose(t, [1.0, 2.0], atol=1e-12)
    with pytest.raises(ConfigError, match="weights"):
        rigid_align_2d(src, dst, weights=np.zeros(20))


def test_single_point_aligns_translation_only():
    rot, t = rigid_align_2d([[1.0, 2.0]], [[4.0, 6.0]])
    np.testing.assert_array_equal(rot, np.eye(2))
    np.testing.assert_allclose(t, [3.0, 4.0])
    with pytest.raises(ConfigError):
        rigid_align_2d(np.zeros((0, 2)), np.zeros((0, 2)))


def _scene(rng, k=60, n=8):
    s = np.linspace(0, 2 * np.pi, k)
    true_pose = np.stack([10 * np.cos(s), 5 * np.sin(s), s], axis=1)
    true_ids = np.arange(100, 100 + n)
    true_xy = rng.uniform(-15, 15, size=(n, 2))
    return true_pose, true_ids, true_xy


def test_alignment_metrics_undo_a_common_rigid_motion():
    rng = np.random.default_rng(4)
    true_pose, true_ids, true_xy = _scene(rng)
    rot, t = _rot(0.4), np.array([3.0, -2.0])
    est_pose = true_pose.copy()
    est_pose[:, :2] = apply_rigid_2d(rot, t, true_pose[:, :2])
    order = rng.permutation(true_ids.size)[:6]
    out = alignment_metrics(
        est_pose,
        true_pose,
        true_ids[order],
        apply_rigid_2d(rot, t, true_xy[order]),
        true_ids,
        true_xy,
    )
    assert rmse_position(est_pose, true_pose) > 1.0
    assert out["aligned_on"] == "landmarks"
    assert out["rmse_pose_aligned_m"] < 1e-9 and out["rmse_landmarks_aligned_m"] < 1e-9
    assert out["alignment_theta_rad"] == pytest.approx(-0.4)


def test_alignment_metrics_fall_back_to_the_trajectory():
    rng = np.random.default_rng(5)
    true_pose, true_ids, true_xy = _scene(rng)
    rot, t = _rot(-1.0), np.array([0.5, 0.5])
    est_pose = true_pose.copy()
    est_pose[:, :2] = apply_rigid_2d(rot, t, true_pose[:, :2])
    est_xy = apply_rigid_2d(rot, t, true_xy[:1]) + [0.3, 0.4]  # one matched landmark, off by 0.5
    out = alignment_metrics(est_pose, true_pose, true_ids[:1], est_xy, true_ids, true_xy)
    assert out["aligned_on"] == "trajectory"
    assert out["rmse_pose_aligned_m"] < 1e-9
    assert out["rmse_landmarks_aligned_m"] == pytest.approx(0.5)


def test_alignment_metrics_use_the_map_frame_for_the_trajectory():
    # The map is exact and the path is offset: aligning on the map keeps the path error.
    rng = np.random.default_rng(6)
    true_pose, true_ids, true_xy = _scene(rng)
    est_pose = true_pose + [0.3, -0.4, 0.0]
    out = alignment_metrics(est_pose, true_pose, true_ids, true_xy, true_ids, true_xy)
    assert out["rmse_landmarks_aligned_m"] < 1e-12
    assert out["rmse_pose_aligned_m"] == pytest.approx(0.5)


# --- NEES -----------------------------------------------------------------------------------
def test_pose_nees_of_samples_from_the_covariance_averages_three():
    rng = np.random.default_rng(7)
    k = 20000
    scale = np.diag([1.0, 1.0, 0.05])  # heading errors well inside (-pi, pi): no true wrap
    cov = scale @ _random_spd(rng, k, 3) @ scale
    err = np.einsum("kij,kj->ki", np.linalg.cholesky(cov), rng.normal(size=(k, 3)))
    true = np.column_stack([rng.uniform(-5, 5, size=(k, 2)), rng.uniform(-np.pi, np.pi, k)])
    est = true + err
    est[:, 2] = (est[:, 2] + np.pi) % (2 * np.pi) - np.pi  # estimates stored wrapped
    nees = pose_nees(est, cov, true)
    assert nees.shape == (k,)
    assert nees.mean() == pytest.approx(3.0, abs=4 * np.sqrt(6.0 / k))
    direct = np.einsum("ki,kij,kj->k", err, np.linalg.inv(cov), err)
    np.testing.assert_allclose(nees, direct, rtol=1e-8, atol=1e-10)


def test_position_nees_of_samples_averages_two():
    rng = np.random.default_rng(8)
    k = 20000
    cov3 = _random_spd(rng, k, 3)
    err = np.einsum("kij,kj->ki", np.linalg.cholesky(cov3[:, :2, :2]), rng.normal(size=(k, 2)))
    true = rng.normal(size=(k, 3))
    est = true.copy()
    est[:, :2] += err
    est[:, 2] += 5.0  # heading errors must not enter
    nees = position_nees(est, cov3, true)
    assert nees.mean() == pytest.approx(2.0, abs=4 * np.sqrt(4.0 / k))
    np.testing.assert_allclose(position_nees(est[:, :2], cov3[:, :2, :2], true[:, :2]), nees)


def test_nees_wraps_the_heading_error():
    true = np.array([[0.0, 0.0, -np.pi + 0.1]])
    est = np.array([[0.0, 0.0, np.pi - 0.1]])
    cov = np.diag([1.0, 1.0, 0.04])[None]
    assert pose_nees(est, cov, true)[0] == pytest.approx(0.04 / 0.04)


def test_nees_with_singular_covariance():
    cov = np.diag([0.25, 0.25, 0.0])[None].repeat(2, axis=0)
    true = np.zeros((2, 3))
    est = np.array([[0.5, 0.0, 0.0], [0.5, 0.0, 0.01]])
    nees = pose_nees(est, cov, true)
    assert nees[0] == pytest.approx(1.0)  # the error avoids the zero-variance direction
    assert nees[1] > 1e6  # claimed zero heading variance, but the heading is off: flagged


def test_nees_non_finite_rows_are_nan_and_shapes_checked():
    cov = np.eye(3)[None].repeat(3, axis=0)
    cov[1, 0, 0] = np.nan
    est = np.zeros((3, 3))
    est[2, 0] = np.inf
    nees = pose_nees(est, cov, np.zeros((3, 3)))
    assert nees[0] == 0.0 and np.isnan(nees[1]) and np.isnan(nees[2])
    with pytest.raises(ConfigError, match="est_cov"):
        pose_nees(np.zeros((3, 3)), np.eye(3), np.zeros((3, 3)))


def test_nees_band_formula_contains_dof_and_shrinks():
    lo, hi = nees_band(3, 1)
    assert (lo, hi) == pytest.approx((0.2158, 9.3484), abs=1e-4)
    widths = []
    for runs in (1, 5, 20, 100):
        lo, hi = nees_band(3, runs, alpha=0.05)
        assert (lo, hi) == pytest.approx(tuple(chi2.ppf([0.025, 0.975], 3 * runs) / runs))
        assert lo < 3.0 < hi
        widths.append(hi - lo)
    assert np.all(np.diff(widths) < 0)
    assert nees_band(2, 10, alpha=0.01)[1] > nees_band(2, 10, alpha=0.05)[1]
    for bad in ((0, 5, 0.05), (3, 0, 0.05), (3, 5, 0.0), (3, 5, 1.0)):
        with pytest.raises(ConfigError):
            nees_band(*bad)


def test_distinct_ancestors():
    assert distinct_ancestors(np.array([0, 0, 3, 3, 3, 7])) == 3
    assert distinct_ancestors(np.arange(10)) == 10
