"""FastSLAM 2.0's compiled pieces against plain per-particle formulas: the pose-covariance
growth of a block (``models.motion.grow_pose_covs``) and the refined proposal
(``fastslam.refined.refine_and_sample``), to round-off."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from hybridslam.angles import wrap_angle
from hybridslam.fastslam.refined import refine_and_sample
from hybridslam.models.motion import block_pose_cov, grow_pose_covs, propagate_block

ODO_COV = np.diag([0.05**2, np.deg2rad(2.0) ** 2])
OBS_COV = np.diag([0.1**2, np.deg2rad(1.0) ** 2])
JITTER = 1e-12 * np.eye(3)


def _block(rng, m=7, b=12):
    start = rng.normal(0.0, 2.0, (m, 3))
    start[:, 2] = wrap_angle(start[:, 2])
    odometry = np.column_stack([rng.uniform(0.0, 1.5, b), rng.uniform(-0.5, 0.5, b)])
    dt = rng.uniform(0.01, 0.1, b)
    A = rng.normal(0.0, 0.1, (m, 3, 3))
    P0 = A @ np.swapaxes(A, -1, -2)
    return start, odometry, dt, P0


def test_covariance_growth_is_the_step_recursion():
    rng = np.random.default_rng(1)
    start, odometry, dt, P0 = _block(rng)
    scale = rng.uniform(1.0, 3.0, len(dt))
    path = propagate_block(start, odometry, dt)
    got = grow_pose_covs(start, path, odometry, dt, ODO_COV, P0, scale)
    for i in range(start.shape[0]):
        P, pose = P0[i], start[i]
        for k in range(len(dt)):
            v, w, h = odometry[k, 0], odometry[k, 1], dt[k]
            th = pose[2] + 0.5 * w * h
            G = np.array([[1, 0, -v * h * np.sin(th)], [0, 1, v * h * np.cos(th)], [0, 0, 1]])
            V = np.array([[h * np.cos(th), -0.5 * v * h * h * np.sin(th)],
                          [h * np.sin(th), 0.5 * v * h * h * np.cos(th)], [0, h]])
            P = G @ P @ G.T + V @ (scale[k] * ODO_COV) @ V.T
            np.testing.assert_allclose(got[k, i], P, rtol=1e-12, atol=1e-15)
            pose = path[k, i]
    # the closed form of the block's last covariance agrees
    last = block_pose_cov(start, path, odometry, dt, ODO_COV, P0, scale)
    np.testing.assert_allclose(got[-1], last, rtol=1e-10, atol=1e-15)


def _plain_refine(pose, P, z, mu, S, known, normals, prior_mean, prior_cov):
    """One particle, the textbook form (Probabilistic Robotics table 13.3, Joseph update)."""
    x_bar = pose.copy()
    for j in range(len(z)):
        if not known[j]:
            continue
        d = mu[j] - x_bar[:2]
        q = d @ d
        r = np.sqrt(q)
        Hm = np.array([[d[0] / r, d[1] / r], [-d[1] / q, d[0] / q]])
        Hx = np.hstack([-Hm, [[0.0], [-1.0]]])
        N = Hm @ S[j] @ Hm.T + OBS_COV
        K = P @ Hx.T @ np.linalg.inv(Hx @ P @ Hx.T + N)
        nu = z[j] - np.array([r, np.arctan2(d[1], d[0]) - x_bar[2]])
        nu[1] = wrap_angle(nu[1])
        x_bar = x_bar + K @ nu
        x_bar[2] = wrap_angle(x_bar[2])
        IKH = np.eye(3) - K @ Hx
        P = IKH @ P @ IKH.T + K @ N @ K.T
    x = x_bar + np.linalg.cholesky(P + JITTER) @ normals
    x[2] = wrap_angle(x[2])
    d_prior, d_prop = x - prior_mean, x - x_bar
    d_prior[2], d_prop[2] = wrap_angle(d_prior[2]), wrap_angle(d_prop[2])
    log_w = (multivariate_normal(np.zeros(3), prior_cov + JITTER).logpdf(d_prior)
             - multivariate_normal(np.zeros(3), P + JITTER).logpdf(d_prop))
    return x, log_w


def test_refined_proposal_matches_the_textbook_form():
    rng = np.random.default_rng(2)
    m, j = 9, 4
    poses = rng.normal(0.0, 1.0, (m, 3))
    A = rng.normal(0.0, 0.05, (m, 3, 3))
    covs = A @ np.swapaxes(A, -1, -2) + 1e-4 * np.eye(3)
    mu = poses[:, None, :2] + rng.uniform(2.0, 8.0, (m, j, 2)) * rng.choice([-1, 1], (m, j, 2))
    B = rng.normal(0.0, 0.2, (m, j, 2, 2))
    S = B @ np.swapaxes(B, -1, -2) + 1e-3 * np.eye(2)
    known = rng.random((m, j)) < 0.7
    known[0] = False  # a particle that knows none: sampled from its motion Gaussian
    z = np.column_stack([rng.uniform(2.0, 9.0, j), rng.uniform(-np.pi, np.pi, j)])
    normals = rng.standard_normal((m, 3))
    prior_mean = poses + rng.normal(0.0, 0.01, (m, 3))
    x, log_w = refine_and_sample(poses, covs, z, mu, S, known, OBS_COV, normals, prior_mean,
                                 covs)
    for i in range(m):
        want_x, want_w = _plain_refine(poses[i], covs[i], z, mu[i], S[i], known[i], normals[i],
                                       prior_mean[i], covs[i])
        np.testing.assert_allclose(x[i], want_x, rtol=1e-10, atol=1e-12)
        assert log_w[i] == pytest.approx(want_w, rel=1e-9, abs=1e-9)


def test_refined_proposal_refuses_a_covariance_without_a_factor():
    covs = np.tile(np.diag([1.0, -1.0, 1.0]), (2, 1, 1))
    with pytest.raises(np.linalg.LinAlgError, match="particle 0"):
        refine_and_sample(np.zeros((2, 3)), covs, np.zeros((0, 2)), np.zeros((2, 0, 2)),
                          np.zeros((2, 0, 2, 2)), np.zeros((2, 0), bool), OBS_COV,
                          np.zeros((2, 3)), np.zeros((2, 3)), np.tile(np.eye(3), (2, 1, 1)))
