"""Landmark EKFs, the particle set, and FastSLAM 1.0/2.0 on the synthetic scenario.

Scenario facts these tests rest on (measured while writing them): on ``square_world(60, 80)``
with one loop (2604 steps) dead reckoning drifts 0.7-4 m RMSE while FastSLAM with 100 particles
stays at 0.1-0.3 m; with a single particle FastSLAM 1.0 is no better than dead reckoning and
FastSLAM 2.0 still localises. At 100 particles FastSLAM 2.0 is *not* better than 1.0 on this
dense map (16 seeds: FS1 0.16 m, FS2 0.20 m, paired difference 0.05 +- 0.02 m s.e.; at 1000
particles, 6 seeds: 0.171 vs 0.174 m), so no test orders them there; the FS2 step itself is
checked against an exact posterior in ``test_one_epoch_matches_the_exact_posterior``.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from hybridslam.angles import wrap_angle
from hybridslam.config import FilterConfig
from hybridslam.errors import ConfigError
from hybridslam.fastslam import FastSLAM
from hybridslam.landmarks import ekf_update, measurement_loglik
from hybridslam.metrics import nees_band, pose_nees, rmse_position
from hybridslam.models.motion import propagate_block
from hybridslam.models.observation import (
    inverse_observation,
    inverse_observation_jacobian,
    predict_observation,
)
from hybridslam.particles import ParticleSet
from hybridslam.runner import run_filter
from hybridslam.synthetic import simulate_episode, square_world

OBS_COV = np.diag([0.1**2, np.deg2rad(1.0) ** 2])


def _rb(pose, lm):
    """Independent range-bearing model for the reference computations below."""
    d = lm - pose[..., :2]
    return np.stack([np.hypot(d[..., 0], d[..., 1]),
                     wrap_angle(np.arctan2(d[..., 1], d[..., 0]) - pose[..., 2])], axis=-1)


# --- landmark EKF ---------------------------------------------------------------------------
def test_ekf_converges_on_a_landmark_seen_from_known_poses():
    rng = np.random.default_rng(0)
    truth = np.array([4.0, 3.0])
    angles = np.linspace(0, 2 * np.pi, 300)
    poses = np.column_stack([8 * np.cos(angles), 8 * np.sin(angles), angles + 2.0])
    mu = S = None
    dets, errs = [], []
    for k, pose in enumerate(poses):
        z = _rb(pose, truth) + rng.standard_normal(2) * np.sqrt(np.diag(OBS_COV))
        known = np.array([[k > 0]])
        mu_in = np.zeros((1, 1, 2)) if mu is None else mu
        S_in = np.broadcast_to(np.eye(2), (1, 1, 2, 2)) if S is None else S
        ll, mu, S = ekf_update(pose[None], z[None], mu_in, S_in, known, OBS_COV)
        assert np.isfinite(ll).all()
        dets.append(np.linalg.det(S[0, 0]))
        errs.append(np.linalg.norm(mu[0, 0] - truth))
    assert np.all(np.diff(dets) < 0), "the covariance shrinks with every observation"
    assert dets[-1] < 1e-3 * dets[0]
    err = mu[0, 0] - truth
    nees = err @ np.linalg.solve(S[0, 0], err)
    assert nees < 13.8  # chi2(2) 99.9 %
    # one observation places it to ~0.1 m; 300 to ~0.01 m
    assert errs[-1] < 0.02 and np.mean(errs[-50:]) < 0.02
    assert np.sqrt(np.max(np.linalg.eigvalsh(S[0, 0]))) < 0.015


def test_ekf_update_is_symmetric_pd_and_matches_the_standard_form():
    rng = np.random.default_rng(1)
    m, j = 50, 4
    poses = np.column_stack([rng.normal(size=(m, 2)), rng.uniform(-np.pi, np.pi, m)])
    mu = rng.uniform(-10, 10, (m, j, 2))
    A = rng.normal(size=(m, j, 2, 2)) * 0.5
    S = A @ np.swapaxes(A, -1, -2) + 1e-3 * np.eye(2)
    z = predict_observation(poses[:, None], mu)[0] + 0.05  # (J, 2) shared observations
    known = np.ones((m, j), dtype=bool)
    _, _, S_new = ekf_update(poses, z, mu, S, known, OBS_COV)
    np.testing.assert_allclose(S_new, np.swapaxes(S_new, -1, -2), rtol=0, atol=1e-15)
    assert np.all(np.linalg.eigvalsh(S_new) > 0)
    # (I - K H) S with the optimal gain, in plain numpy
    for a in range(0, m, 7):
        for b in range(j):
            d = mu[a, b] - poses[a, :2]
            q = d @ d
            H = np.array([[d[0], d[1]], [-d[1] / np.sqrt(q), d[0] / np.sqrt(q)]]) / np.sqrt(q)
            K = S[a, b] @ H.T @ np.linalg.inv(H @ S[a, b] @ H.T + OBS_COV)
            np.testing.assert_allclose(S_new[a, b], (np.eye(2) - K @ H) @ S[a, b],
                                       rtol=1e-7, atol=1e-12)
            assert np.trace(S_new[a, b]) < np.trace(S[a, b])


@pytest.mark.parametrize("obs_std", [(0.1, np.deg2rad(1.0)), (1e-4, 0.1), (0.1, 1e-4)])
def test_ekf_stays_pd_when_one_landmark_is_seen_thousands_of_times(obs_std):
    # a standing robot: the covariance becomes very thin along one direction
    R = np.diag(np.square(obs_std))
    rng = np.random.default_rng(7)
    pose = np.array([[0.0, 0.0, 0.3]])
    truth = np.array([50.0, 20.0])
    mu, S = np.zeros((1, 1, 2)), np.broadcast_to(np.eye(2), (1, 1, 2, 2)).copy()
    known = np.zeros((1, 1), dtype=bool)
    for _ in range(3000):
        z = _rb(pose[0], truth) + rng.standard_normal(2) * np.asarray(obs_std)
        _, mu, S = ekf_update(pose, z[None], mu, S, known, R)
        known[:] = True
        assert np.linalg.eigvalsh(S[0, 0])[0] > 0
        assert S[0, 0, 0, 1] == S[0, 0, 1, 0]
    if obs_std[1] < 0.05:  # (a 0.1 rad bearing at 54 m is beyond the EKF's linear range)
        err = mu[0, 0] - truth
        assert err @ np.linalg.solve(S[0, 0], err) < 13.8


def test_ekf_update_mean_and_loglik_against_plain_formulas():
    pose = np.array([1.0, -1.0, 0.4])
    mu = np.array([[[6.0, 2.0], [-3.0, 0.5]]])
    S = np.array([[np.diag([0.3, 0.1]), np.array([[0.2, 0.05], [0.05, 0.4]])]])
    z = np.array([[5.9, 0.12], [4.1, 2.6]])
    ll, mu_new, _ = ekf_update(pose[None], z, mu, S, np.ones((1, 2), bool), OBS_COV)
    want_ll = 0.0
    for b in range(2):
        d = mu[0, b] - pose[:2]
        r = np.hypot(*d)
        H = np.array([[d[0] / r, d[1] / r], [-d[1] / r**2, d[0] / r**2]])
        Sz = H @ S[0, b] @ H.T + OBS_COV
        nu = z[b] - _rb(pose, mu[0, b])
        nu[1] = wrap_angle(nu[1])
        want_ll += multivariate_normal(np.zeros(2), Sz).logpdf(nu)
        K = S[0, b] @ H.T @ np.linalg.inv(Sz)
        np.testing.assert_allclose(mu_new[0, b], mu[0, b] + K @ nu, rtol=1e-10)
    assert ll[0] == pytest.approx(want_ll, rel=1e-10)
    lm = measurement_loglik(pose[None], z, mu, S, np.ones((1, 2), bool), OBS_COV)
    assert lm[0] == pytest.approx(want_ll, rel=1e-10)


def test_new_landmarks_initialise_from_the_inverse_observation():
    rng = np.random.default_rng(2)
    m, j = 6, 3
    poses = np.column_stack([rng.normal(size=(m, 2)), rng.uniform(-np.pi, np.pi, m)])
    z = np.column_stack([rng.uniform(1, 20, j), rng.uniform(-np.pi, np.pi, j)])
    # garbage where the landmark is unknown must not leak into anything
    mu = np.full((m, j, 2), np.nan)
    S = np.full((m, j, 2, 2), np.nan)
    known = np.zeros((m, j), dtype=bool)
    ll, mu_new, S_new = ekf_update(poses, z, mu, S, known, OBS_COV)
    np.testing.assert_array_equal(ll, 0.0)
    np.testing.assert_allclose(mu_new, inverse_observation(poses[:, None], z), rtol=1e-14)
    G = inverse_observation_jacobian(poses[:, None], z)
    np.testing.assert_allclose(S_new, G @ OBS_COV @ np.swapaxes(G, -1, -2), rtol=1e-12)
    np.testing.assert_allclose(_rb(poses[:, None], mu_new), np.broadcast_to(z, (m, j, 2)),
                               atol=1e-9)
    assert np.all(np.linalg.eigvalsh(S_new) > 0)


def test_mixed_known_and_new_landmarks():
    pose = np.array([[0.0, 0.0, 0.0]])
    mu = np.array([[[5.0, 0.0], [np.nan, np.nan]]])
    S = np.array([[np.eye(2) * 0.1, np.full((2, 2), np.nan)]])
    z = np.array([[5.0, 0.0], [3.0, np.pi / 2]])
    known = np.array([[True, False]])
    ll, mu_new, S_new = ekf_update(pose, z, mu, S, known, OBS_COV)
    assert ll[0] == pytest.approx(
        multivariate_normal(np.zeros(2), np.diag([0.1, 0.1 / 25]) + OBS_COV).logpdf([0, 0]))
    np.testing.assert_allclose(mu_new[0, 0], [5.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(mu_new[0, 1], [0.0, 3.0], atol=1e-12)
    assert np.all(np.isfinite(S_new))


def test_measurement_loglik_broadcasts_over_pose_hypotheses():
    rng = np.random.default_rng(3)
    m, j = 5, 3
    hyp = np.column_stack([rng.normal(size=(4 * m, 2)), rng.uniform(-3, 3, 4 * m)])
    hyp = hyp.reshape(4, m, 3)
    mu = rng.uniform(-8, 8, (m, j, 2))
    S = np.broadcast_to(np.eye(2) * 0.2, (m, j, 2, 2))
    known = rng.uniform(size=(m, j)) < 0.6
    z = np.column_stack([rng.uniform(1, 10, j), rng.uniform(-3, 3, j)])
    out = measurement_loglik(hyp, z, mu, S, known, OBS_COV)
    assert out.shape == (4, m)
    for g in range(4):
        ll, _, _ = ekf_update(hyp[g], z, mu, S, known, OBS_COV)
        np.testing.assert_allclose(out[g], ll, rtol=1e-12)


# --- particle set ---------------------------------------------------------------------------
def _filled_set(m=5, n=4, rng=None):
    rng = rng or np.random.default_rng(4)
    p = ParticleSet.at_pose([1.0, 2.0, 0.3], m, capacity=n, pose_cov=np.eye(3) * 0.01)
    p.poses += rng.normal(size=p.poses.shape)
    p.set_maps(rng.normal(size=(m, n, 2)), np.eye(2) * rng.uniform(0.1, 1, (m, n))[..., None, None],
               np.arange(n) < 3)
    p.log_weights = rng.normal(size=m)
    return p


def test_take_copies_every_array():
    p = _filled_set()
    q = p.take([3, 3, 0, 1, 3])
    for name in ("poses", "means", "covs", "known", "ancestors", "pose_covs", "log_weights"):
        a, b = getattr(p, name), getattr(q, name)
        assert not np.shares_memory(a, b), name
        assert b.shape[0] == 5
    np.testing.assert_array_equal(q.ancestors, [3, 3, 0, 1, 3])
    np.testing.assert_array_equal(q.log_weights, 0.0)
    np.testing.assert_array_equal(q.means[0], p.means[3])
    np.testing.assert_array_equal(q.page_table[0], p.page_table[3])  # maps shared until written
    before = p.means.copy(), p.covs.copy(), p.known.copy()
    with pytest.raises(ValueError, match="read-only"):
        q.means[0, 1] = 1e9  # the dense maps are copies: writing them would be lost
    q.scatter([0], [1], [[1e9, 1e9]], [np.eye(2) * 7.0])
    q.scatter([0], [3], [[1.0, 1.0]], [np.eye(2)])
    q.forget([1], [0])
    assert q.means[0, 1, 0] == 1e9 and q.known[0, 3] and not q.known[1, 0]
    q.poses[0] = -1.0
    q.pose_covs[0] = 5.0
    assert q.means[1, 1, 0] != 1e9 and q.means[4, 1, 0] != 1e9  # siblings untouched
    assert not q.known[1, 3] and q.covs[1, 1, 0, 0] != 7.0 and q.poses[1, 0] != -1.0
    assert q.pose_covs[1, 0, 0] != 5.0
    for a, b in zip((p.means, p.covs, p.known), before, strict=True):
        np.testing.assert_array_equal(a, b)
    assert q.known[4, 0] and q.known[0, 0]  # siblings of the forgotten one keep it
    # and the parent writes without touching the children
    p.scatter([3], [2], [[-5.0, -5.0]], [np.eye(2) * 2.0])
    assert q.means[0, 2, 0] == before[0][3, 2, 0] and p.means[3, 2, 0] == -5.0


def test_ensure_capacity_keeps_data():
    p = _filled_set(m=3, n=4)
    means, covs, known = p.means.copy(), p.covs.copy(), p.known.copy()
    poses, pose_covs = p.poses.copy(), p.pose_covs.copy()
    p.ensure_capacity(3)
    assert p.capacity == 4
    p.ensure_capacity(5)
    assert p.capacity == 8  # doubles
    np.testing.assert_array_equal(p.means[:, :4], means)
    np.testing.assert_array_equal(p.covs[:, :4], covs)
    np.testing.assert_array_equal(p.known[:, :4], known)
    assert not p.known[:, 4:].any()
    np.testing.assert_array_equal(p.covs[:, 4:], np.broadcast_to(np.eye(2), (3, 4, 2, 2)))
    np.testing.assert_array_equal(p.poses, poses)
    np.testing.assert_array_equal(p.pose_covs, pose_covs)
    p.ensure_capacity(40)
    assert p.capacity == 40
    np.testing.assert_array_equal(p.means[:, :4], means)


def test_weights_are_normalised_from_logs():
    p = _filled_set()
    p.log_weights = np.array([-1000.0, -1001.0, -2000.0, -1000.0, -np.inf])
    w = p.weights()
    assert w.sum() == pytest.approx(1.0)
    assert w[0] == pytest.approx(w[3]) and w[1] == pytest.approx(w[0] / np.e)
    assert w[4] == 0.0


def _filter(proposal="fastslam1", m=20, policy="always", seed=0, **kw):
    cfg = FilterConfig(proposal=proposal, particles=m, resample_policy=policy, **kw)
    return FastSLAM(cfg, [0.0, 0.0, 0.0], np.diag([0.09, 0.003]), OBS_COV,
                    np.random.default_rng(seed))


@pytest.mark.parametrize("proposal", ["fastslam1", "fastslam2"])
def test_resampled_particles_share_no_map_buffers(proposal):
    # multinomial: copies of one particle appear even when the weights are nearly uniform
    f = _filter(proposal, m=30, resampler="multinomial")
    lms = np.array([[5.0, 1.0], [3.0, -4.0], [8.0, 6.0]])
    truth = np.array([0.0, 0.0, 0.0])
    odo, dt = np.tile([1.0, 0.1], (8, 1)), np.full(8, 0.025)
    for _ in range(6):
        f.predict(odo, dt)
        truth = propagate_block(truth[None], odo, dt)[-1, 0]
        rep = f.update(_rb(truth, lms), [10, 11, 12])
        assert rep.resampled
    p = f.particles
    assert len(np.unique(p.ancestors)) < p.size  # there are copies of one particle
    for name in ("poses", "means", "covs", "known", "log_weights"):
        arr = getattr(p, name)
        for other in ("poses", "means", "covs", "known"):
            if other != name:
                assert not np.shares_memory(arr, getattr(p, other))
    # duplicates: same ancestor path, change one, the other stays
    vals, counts = np.unique(p.ancestors, return_counts=True)
    i, j = np.flatnonzero(p.ancestors == vals[np.argmax(counts)])[:2]
    before = p.means[j].copy(), p.covs[j].copy(), p.known[j].copy()
    mine = p.means[i].copy()
    n = p.capacity
    p.scatter(np.full(n, i), np.arange(n), p.means[i] + 100.0, p.covs[i] * 3.0)
    p.forget(np.full(n, i), np.arange(n))
    assert not p.known[i].any() and np.all(p.means[i] == mine + 100.0)
    np.testing.assert_array_equal(p.means[j], before[0])
    np.testing.assert_array_equal(p.covs[j], before[1])
    np.testing.assert_array_equal(p.known[j], before[2])


def test_update_rejects_repeated_and_unknown_ids():
    f = _filter()
    f.predict(np.array([[1.0, 0.0]]), np.array([0.1]))
    z = np.array([[5.0, 0.1], [6.0, 0.2]])
    with pytest.raises(ConfigError, match="at most once"):
        f.update(z, [3, 3])
    with pytest.raises(ConfigError, match="association=unknown"):
        f.update(z, [3, -1])
    with pytest.raises(ConfigError, match="association=unknown"):  # not "split it"
        f.update(z, [-1, -1])


def test_slots_are_stable_per_id():
    f = _filter(m=4)
    np.testing.assert_array_equal(f.slots_for_ids([7, 2]), [0, 1])
    np.testing.assert_array_equal(f.slots_for_ids([2, 9, 7]), [1, 2, 0])
    np.testing.assert_array_equal(f.slot_ids, [7, 2, 9])
    assert f.particles.capacity >= 3


# --- one epoch against an importance-sampling reference --------------------------------------
def _one_epoch_problem(rng):
    x_bar = np.array([1.0, 2.0, 0.3])
    P = np.array([[0.15**2, 0.004, 0.0], [0.004, 0.2**2, 0.0], [0.0, 0.0, 0.05**2]])
    lms = np.array([[6.0, 3.0], [4.0, 7.0], [-1.0, 6.0]])
    lcov = np.array([np.diag([0.11**2, 0.055**2]), np.eye(2) * 0.03**2, np.eye(2) * 0.027])
    true_pose = x_bar + np.array([0.04, -0.05, 0.02])
    z = _rb(true_pose, lms) + rng.standard_normal((3, 2)) * np.sqrt(np.diag(OBS_COV))
    return x_bar, P, lms, lcov, z


def _reference_posterior(x_bar, P, lms, lcov, z, rng, n=200_000):
    """Mean and covariance of p(x) prod_j N(z_j; h(x, m_j), H S H^T + R), by sampling p(x)."""
    xs = x_bar + rng.standard_normal((n, 3)) @ np.linalg.cholesky(P).T
    logw = np.zeros(n)
    for j in range(len(lms)):
        d = lms[j] - xs[:, :2]
        q = np.sum(d * d, axis=1)
        H = np.stack([np.stack([d[:, 0], d[:, 1]], -1) / np.sqrt(q)[:, None],
                      np.stack([-d[:, 1], d[:, 0]], -1) / q[:, None]], axis=1)
        Sz = H @ lcov[j] @ np.swapaxes(H, 1, 2) + OBS_COV
        nu = z[j] - _rb(xs, lms[j])
        nu[:, 1] = wrap_angle(nu[:, 1])
        sol = np.linalg.solve(Sz, nu[..., None])[..., 0]
        logw += -0.5 * np.sum(nu * sol, axis=1) - 0.5 * np.log(np.linalg.det(Sz))
    w = np.exp(logw - logw.max())
    w /= w.sum()
    mean = w @ xs
    dev = xs - mean
    return mean, (dev.T * w) @ dev


@pytest.mark.parametrize("proposal", ["fastslam1", "fastslam2"])
def test_one_epoch_matches_the_exact_posterior(proposal):
    """One epoch from a Gaussian pose prior over a known map: the weighted particles must
    represent the posterior (FS2: refined proposal and prior/proposal correction)."""
    rng = np.random.default_rng(5)
    x_bar, P, lms, lcov, z = _one_epoch_problem(rng)
    ref_mean, ref_cov = _reference_posterior(x_bar, P, lms, lcov, z, rng)
    m = 40_000
    cfg = FilterConfig(proposal=proposal, particles=m, resample_policy="never")
    f = FastSLAM(cfg, x_bar, np.eye(2) * 1e-4, OBS_COV, np.random.default_rng(6),
                 track_prior=True)
    f.slots_for_ids([0, 1, 2])
    p = f.particles
    p.set_maps(lms, lcov, [True, True, True])
    if proposal == "fastslam2":
        p.pose_covs[:] = P  # the Gaussian the FS2 predictor would carry
    else:
        p.poses = x_bar + rng.standard_normal((m, 3)) @ np.linalg.cholesky(P).T
    f.prior_mean = np.broadcast_to(x_bar, (m, 3)).copy()
    f.update(z, [0, 1, 2])
    w = f.particles.weights()
    mean = w @ f.particles.poses
    dev = f.particles.poses - mean
    cov = (dev.T * w) @ dev
    sd = np.sqrt(np.diag(ref_cov))
    # the posterior is much tighter than the prior, so this is a real check
    assert np.all(sd < 0.8 * np.sqrt(np.diag(P)))
    assert np.all(np.abs(mean - ref_mean) < 0.05 * sd), (mean - ref_mean) / sd
    np.testing.assert_allclose(np.sqrt(np.diag(cov)), sd, rtol=0.05)
    if proposal == "fastslam2":
        # a good proposal: the importance weights are nearly uniform
        assert 1.0 / np.sum(w**2) > 0.9 * m


# --- the synthetic scenario -----------------------------------------------------------------
SEEDS = (0, 1, 2, 3)


@pytest.fixture(scope="module")
def dense_runs():
    out = []
    for seed in SEEDS:
        rng = np.random.default_rng(seed)
        lm, wp = square_world(60, 80, rng)
        ep = simulate_episode(lm, wp, rng, loops=1)
        dr = propagate_block(ep.initial_pose[None], ep.odometry, ep.control_dt)[:, 0]
        row = {"episode": ep, "dr": rmse_position(dr, ep.truth_pose)}
        for prop in ("fastslam1", "fastslam2"):
            for m in (1, 100):
                r = run_filter(ep, FilterConfig(proposal=prop, particles=m), seed=seed)
                row[prop, m] = rmse_position(r.pose_mean, ep.truth_pose)
        out.append(row)
    return out


def test_scenario_is_a_real_slam_problem(dense_runs):
    for row in dense_runs:
        ep = row["episode"]
        assert ep.n_steps > 2000 and ep.n_observations > 2000
        assert row["dr"] > 0.5
    assert np.mean([r["dr"] for r in dense_runs]) > 1.0


@pytest.mark.parametrize("proposal", ["fastslam1", "fastslam2"])
def test_fastslam_is_far_better_than_dead_reckoning(dense_runs, proposal):
    ratios = [row[proposal, 100] / row["dr"] for row in dense_runs]
    rmse = [row[proposal, 100] for row in dense_runs]
    assert max(ratios) < 0.5, ratios
    assert np.mean(ratios) < 0.25, ratios
    assert max(rmse) < 0.45 and np.mean(rmse) < 0.3, rmse


def test_fastslam2_localises_with_one_particle_where_fastslam1_cannot(dense_runs):
    fs1 = np.array([row["fastslam1", 1] for row in dense_runs])
    fs2 = np.array([row["fastslam2", 1] for row in dense_runs])
    dr = np.array([row["dr"] for row in dense_runs])
    assert np.all(fs2 < fs1), (fs1, fs2)
    assert np.mean(fs2) < 0.3 * np.mean(fs1)
    assert np.all(fs2 < 0.5 * dr) and np.mean(fs2) < 0.6
    # one FastSLAM 1.0 particle is dead reckoning with extra noise
    assert np.mean(fs1) > 0.7 * np.mean(dr)


def test_fastslam2_at_or_below_fastslam1_where_the_proposal_matters():
    """FastSLAM 2.0's refined proposal pays where the motion noise is large next to the
    sensor's: over 8 seeds with odometry noise 1 m/s and 15 deg/s, M = 50. (At the default
    noise the motion prior between epochs is ~2 cm and ~0.2 deg, the proposal is the prior,
    and the two filters are equal within the seed-to-seed noise: measured 0.16 vs 0.20 m over
    16 seeds at M = 100, 0.171 vs 0.174 m at M = 1000.)"""
    lm, wp = square_world(60, 80, np.random.default_rng(5))
    fs1, fs2, dr = [], [], []
    for seed in range(8):
        ep = simulate_episode(lm, wp, np.random.default_rng(seed), loops=1,
                              odometry_std=(1.0, np.deg2rad(15.0)))
        path = propagate_block(ep.initial_pose[None], ep.odometry, ep.control_dt)[:, 0]
        dr.append(rmse_position(path, ep.truth_pose))
        for prop, out in (("fastslam1", fs1), ("fastslam2", fs2)):
            r = run_filter(ep, FilterConfig(proposal=prop, particles=50), seed=seed)
            out.append(rmse_position(r.pose_mean, ep.truth_pose))
    # measured: FastSLAM 1.0 0.91 m, FastSLAM 2.0 0.61 m on average, 2.0 better on 6 of 8
    assert np.mean(fs2) <= np.mean(fs1), (fs1, fs2)
    assert np.median(fs2) <= np.median(fs1), (fs1, fs2)
    assert np.mean(fs2) < 0.25 * np.mean(dr)


def _nees_runs(proposal, m, runs, steps, n_landmarks, **cfg):
    nees = []
    for r in range(runs):
        rng = np.random.default_rng(1000 + r)
        lm, wp = square_world(n_landmarks, 80, rng)
        ep = simulate_episode(lm, wp, rng, loops=1).window(0, steps)
        # the simulated truth starts exactly at initial_pose: the consistent prior is a point
        cfg = {"initial_pose_std": (0.0, 0.0, 0.0), **cfg}
        res = run_filter(ep, FilterConfig(proposal=proposal, particles=m, **cfg), seed=r)
        nees.append(pose_nees(res.pose_mean, res.pose_cov, ep.truth_pose))
    # skip the first second: a covariance built from a few steps of a 2-input motion model is
    # nearly singular in 3-D and the NEES of such rows measures linearisation, not consistency
    return np.mean(nees, axis=0)[40:]


@pytest.mark.parametrize("proposal", ["fastslam1", "fastslam2"])
def test_nees_consistent_on_dead_reckoning(proposal):
    """Without landmarks the filter is the motion model: consistent over the whole horizon,
    and the band rejects a filter with the wrong odometry noise either way."""
    runs = 8
    lo, hi = nees_band(3, runs)
    avg = _nees_runs(proposal, 300, runs, 600, 0)
    assert lo < np.mean(avg) < hi and lo < np.median(avg) < hi
    assert np.mean((avg > lo) & (avg < hi)) > 0.8
    if proposal == "fastslam1":
        assert np.mean(_nees_runs(proposal, 300, runs, 600, 0, odometry_cov_scale=4.0)) < lo
        assert np.mean(_nees_runs(proposal, 300, runs, 600, 0, odometry_cov_scale=0.25)) > hi


@pytest.mark.parametrize("proposal, steps", [("fastslam1", 600), ("fastslam2", 800)])
def test_nees_consistent_on_a_short_horizon(proposal, steps):
    """15-20 s of SLAM with 500 particles on a 20-landmark map. (Over a whole loop, or with 100
    particles, NEES leaves the band within 5-10 s: path depletion, as Bailey et al. 2006.)"""
    runs = 8
    lo, hi = nees_band(3, runs)
    avg = _nees_runs(proposal, 500, runs, steps, 20)
    assert lo < np.mean(avg) < hi, np.mean(avg)
    assert lo < np.median(avg) < hi, np.median(avg)
    assert np.mean((avg > lo) & (avg < hi)) > 0.6
