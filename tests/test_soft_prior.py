"""The motion prior the stages use: block_pose_cov (one pass) equals the step-by-step
linearised covariance recursion, and FastSLAM 1.0 tracks it when a stage asks."""

from __future__ import annotations

import numpy as np

from hybridslam.fastslam import FastSLAM
from hybridslam.gaussian import sandwich
from hybridslam.models.motion import block_pose_cov, motion_jacobians, propagate_block
from hybridslam.variants import filter_config_from_mapping

ODO_COV = np.array([[0.09, 0.002], [0.002, 0.003]])


def _recursion(start, path, odometry, dt, P0):
    P = P0.copy()
    before = np.concatenate([start[None], path[:-1]])
    for b in range(len(dt)):
        G, V = motion_jacobians(before[b], odometry[b, 0], odometry[b, 1], dt[b])
        P = sandwich(G, P) + sandwich(V, ODO_COV)
    return P


def test_block_covariance_equals_the_step_recursion():
    rng = np.random.default_rng(0)
    m = 7
    for b in (1, 2, 9):
        start = rng.normal(size=(m, 3)) * [5, 5, 3]
        odometry = np.column_stack([rng.uniform(0.5, 3, b), rng.normal(0, 0.5, b)])
        dt = rng.uniform(0.01, 0.05, b)
        A = rng.normal(size=(m, 3, 3)) * 0.1
        P0 = A @ np.swapaxes(A, -1, -2)
        path = propagate_block(start, odometry, dt)
        ref = _recursion(start, path, odometry, dt, P0)
        got = block_pose_cov(start, path, odometry, dt, ODO_COV, P0)
        np.testing.assert_allclose(got, ref, rtol=1e-10, atol=1e-15)


def test_fastslam1_tracks_the_motion_prior_for_stages():
    # a known start (no initial spread), so that the prior is the recursion's from zero
    cfg = filter_config_from_mapping({"particles": 5, "initial_pose_std": [0, 0, 0],
                                      "stages": [{"kind": "ga"}]})
    filt = FastSLAM(cfg, np.zeros(3), ODO_COV, np.eye(2) * 0.01, np.random.default_rng(1))
    odometry = np.tile([2.0, 0.3], (12, 1))
    dt = np.full(12, 0.025)
    filt.predict(odometry[:5], dt[:5])  # two blocks before the epoch, as a closed loop does
    filt.predict(odometry[5:], dt[5:])
    path = propagate_block(np.zeros((5, 3)), odometry, dt)
    np.testing.assert_allclose(filt.prior_mean, path[-1], atol=1e-12)
    ref = _recursion(np.zeros((5, 3)), path, odometry, dt, np.zeros((5, 3, 3)))
    np.testing.assert_allclose(filt.particles.pose_covs, ref, rtol=1e-10, atol=1e-15)
    # the sampled poses are spread like the prior says (many particles would be needed to
    # test the spread; here they differ from the noiseless mean)
    assert not np.allclose(filt.particles.poses, filt.prior_mean)
