"""Corrected moves (hybridslam.soft.moves): importance weights, Metropolis-Hastings, and
what the faithful moves do to one epoch's posterior (they count the observation twice)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from hybridslam.angles import wrap_angle
from hybridslam.estimates import pose_estimate
from hybridslam.fastslam import Epoch, EpochContext, FastSLAM
from hybridslam.models.observation import predict_observation
from hybridslam.soft.moves import ImportanceMove, choose_between, metropolis_accept
from hybridslam.soft.posegauss import PoseGaussian, sample_pose_gaussian
from hybridslam.soft.target import laplace_cov
from hybridslam.variants import filter_config_from_mapping

ODO_COV = np.diag([0.3**2, np.deg2rad(3.0) ** 2])
OBS_COV = np.diag([0.1**2, np.deg2rad(1.0) ** 2])


def _h(pose, lm):
    d = lm - pose[:2]
    return np.array([np.hypot(*d), wrap_angle(np.arctan2(d[1], d[0]) - pose[2])])


def _numeric_jacobian(f, x, eps=1e-6):
    cols = []
    for i in range(len(x)):
        e = np.zeros(len(x))
        e[i] = eps
        cols.append(wrap_angle(f(x + e) - f(x - e)) / (2 * eps))
    return np.stack(cols, axis=-1)


def _hand_epoch(m=3):
    """A filter whose particles know landmark 0, and an epoch observing it."""
    filt = FastSLAM(filter_config_from_mapping({"particles": m}), np.zeros(3), ODO_COV,
                    OBS_COV, np.random.default_rng(7))
    slots = filt.slots_for_ids([0])
    p = filt.particles
    rng = np.random.default_rng(8)
    p.poses = np.array([[3.0, 0.2, 0.1]]) + rng.normal(0, 0.05, (m, 3))
    p.set_maps(([[10.0, 5.0]] + rng.normal(0, 0.2, (m, 2)))[:, None], np.diag([0.04, 0.09]),
               [True], slots=[0])
    p.log_weights = np.log([0.5, 0.3, 0.2][:m])
    A = rng.normal(size=(m, 3, 3)) * [0.05, 0.05, 0.01]
    prior_cov = A @ np.swapaxes(A, -1, -2) + np.diag([1e-3, 1e-3, 1e-4])
    z = _h(np.array([3.0, 0.2, 0.1]), np.array([10.0, 5.0]))[None] + [[0.05, 0.01]]
    rows = np.arange(m)[:, None]
    s = np.broadcast_to(slots, (m, 1))
    epoch = Epoch(z=z, slots=np.array(s), mu=p.means[rows, s], S=p.covs[rows, s],
                  known=p.known[rows, s], prior_mean=p.poses.copy(), prior_cov=prior_cov,
                  log_weights_before=p.log_weights.copy())
    return EpochContext(p, epoch, filt.rng, OBS_COV), epoch


def test_importance_weight_is_prior_times_likelihood_over_proposal_on_a_hand_example():
    ctx, epoch = _hand_epoch()
    centres = epoch.prior_mean + [0.02, -0.01, 0.003]
    scale = 1.3
    before = ctx.particles.poses.copy()
    ImportanceMove("proposal", scale).apply(ctx, "t", centres, np.ones(3, bool))
    ctx.commit()  # the filter's own update adds the likelihood at the new pose
    x_new = ctx.particles.poses
    (event,) = ctx.record.moves  # the move reports what it moved
    assert event.label == "t" and event.proposed == 3 and event.indices.tolist() == [0, 1, 2]
    np.testing.assert_array_equal(event.before, before)
    np.testing.assert_array_equal(event.after, x_new)
    for m in range(3):
        lm, S = epoch.mu[m, 0], epoch.S[m, 0]
        c = centres[m]
        # Laplace covariance from numerical Jacobians, independently of the library
        Hx = _numeric_jacobian(lambda x, lm=lm: _h(x, lm), c)
        Hm = _numeric_jacobian(lambda y, c=c: _h(c, y), lm)
        S_z = Hm @ S @ Hm.T + OBS_COV
        info = np.linalg.inv(epoch.prior_cov[m]) + Hx.T @ np.linalg.inv(S_z) @ Hx
        q_cov = scale**2 * np.linalg.inv(info)

        def dev(a, b):
            d = a - b
            d[2] = wrap_angle(d[2])
            return d

        log_prior = multivariate_normal(np.zeros(3), epoch.prior_cov[m]).logpdf(
            dev(x_new[m], epoch.prior_mean[m]))
        log_q = multivariate_normal(np.zeros(3), q_cov).logpdf(dev(x_new[m], c))
        Hm_x = _numeric_jacobian(lambda y, x=x_new[m]: _h(x, y), lm)
        nu = dev(np.r_[epoch.z[0], 0.0], np.r_[_h(x_new[m], lm), 0.0])[:2]
        log_lik = multivariate_normal(np.zeros(2), Hm_x @ S @ Hm_x.T + OBS_COV).logpdf(nu)
        expected = epoch.log_weights_before[m] + log_prior + log_lik - log_q
        assert ctx.particles.log_weights[m] == pytest.approx(expected, rel=1e-6, abs=1e-6)
        one = EpochContext(ctx.particles.take([m]), epoch.take([m]), ctx.rng, OBS_COV)
        np.testing.assert_allclose(laplace_cov(c[None], one), np.linalg.inv(info)[None],
                                   rtol=1e-5, atol=1e-12)


def test_metropolis_with_the_target_as_proposal_always_accepts():
    rng = np.random.default_rng(0)
    mean = rng.normal(size=(500, 3))
    A = rng.normal(size=(500, 3, 3)) * 0.1
    target = PoseGaussian(mean, A @ np.swapaxes(A, -1, -2) + 1e-3 * np.eye(3))
    cov = np.linalg.inv(target.precision)
    x_old = sample_pose_gaussian(mean, cov, rng)
    x_new = sample_pose_gaussian(mean, cov, rng)
    lp_new, lp_old = target.logpdf(x_new), target.logpdf(x_old)
    assert np.all(metropolis_accept(lp_new - lp_old, lp_old - lp_new, rng))


def test_independence_metropolis_keeps_the_target():
    # start from the target, propose from a shifted wider Gaussian: the target must persist
    rng = np.random.default_rng(1)
    n = 40000
    t_mean, t_cov = np.zeros((n, 3)), np.broadcast_to(np.diag([1.0, 0.25, 0.04]), (n, 3, 3))
    q_mean, q_cov = t_mean + [0.5, -0.3, 0.1], np.broadcast_to(np.diag([2.0, 0.5, 0.1]),
                                                                (n, 3, 3))
    target, q = PoseGaussian(t_mean, t_cov), PoseGaussian(q_mean, q_cov)
    x = sample_pose_gaussian(t_mean, t_cov, rng)
    for _ in range(3):
        y = sample_pose_gaussian(q_mean, q_cov, rng)
        acc = metropolis_accept(target.logpdf(y) - target.logpdf(x), q.logpdf(x) - q.logpdf(y),
                                rng)
        assert 0.3 < acc.mean() < 0.95  # a real test: many moves, some rejections
        x = np.where(acc[:, None], y, x)
    np.testing.assert_allclose(x.mean(axis=0), 0.0, atol=0.02)
    np.testing.assert_allclose(x.std(axis=0), [1.0, 0.5, 0.2], rtol=0.03)


def test_choose_between_takes_the_new_sample_in_proportion_to_its_weight():
    rng = np.random.default_rng(2)
    n = 20000
    log_old = np.full(n, np.log(1.0))
    log_new = np.full(n, np.log(3.0))
    take, log_w = choose_between(log_old, log_new, rng)
    assert take.mean() == pytest.approx(0.75, abs=0.01)
    np.testing.assert_allclose(log_w, np.log(2.0))


# --- one epoch's posterior -------------------------------------------------------------------
LANDMARKS = np.array([[10.0, 5.0], [12.0, -4.0]])
STAGES = {
    "ga_none": [{"kind": "ga"}],
    "pso_none": [{"kind": "pso"}],
    "ga_importance": [{"kind": "ga", "correction": "importance"}],
    "ga_metropolis": [{"kind": "ga", "correction": "metropolis"}],
    "pso_importance": [{"kind": "pso", "topology": "particle", "correction": "importance"}],
    "pso_metropolis_after": [{"kind": "pso", "placement": "after_resampling",
                              "topology": "particle", "correction": "metropolis"}],
}


def _posterior(stages, m, seed):
    """Weighted mean and standard deviations of the pose after one epoch that follows a first
    epoch from the exact start (so every particle has the same map)."""
    cfg = filter_config_from_mapping(
        {"particles": m, "resample_policy": "never", "stages": stages})
    f = FastSLAM(cfg, np.zeros(3), ODO_COV, OBS_COV, np.random.default_rng(seed))
    f.update(predict_observation(np.zeros(3), LANDMARKS), np.array([0, 1]))
    f.predict(np.tile([3.0, 0.1], (40, 1)), np.full(40, 0.025))
    z = predict_observation(np.array([3.0, 0.2, 0.1]), LANDMARKS) + [[0.05, 0.01], [-0.1, 0.01]]
    f.update(z, np.array([0, 1]))
    mean, cov = pose_estimate(f.particles.poses, f.particles.weights())
    return mean, np.sqrt(np.diag(cov))


@pytest.fixture(scope="module")
def reference_posterior():
    return _posterior([], 50_000, 0)


@pytest.mark.parametrize("name", ["ga_importance", "ga_metropolis", "pso_importance",
                                  "pso_metropolis_after"])
def test_corrected_moves_keep_the_posterior(reference_posterior, name):
    ref_mean, ref_sd = reference_posterior
    runs = [_posterior(STAGES[name], 2000, seed) for seed in range(1, 4)]
    mean = np.mean([r[0] for r in runs], axis=0)
    sd = np.mean([r[1] for r in runs], axis=0)
    assert np.all(np.abs(mean - ref_mean) < 0.1 * ref_sd), (mean - ref_mean) / ref_sd
    np.testing.assert_allclose(sd, ref_sd, rtol=0.08)


@pytest.mark.parametrize("name", ["ga_none", "pso_none"])
def test_faithful_moves_count_the_observation_twice(reference_posterior, name):
    ref_mean, ref_sd = reference_posterior
    runs = [_posterior(STAGES[name], 2000, seed) for seed in range(1, 4)]
    sd = np.mean([r[1] for r in runs], axis=0)
    # the cloud's volume shrinks well below the posterior's: overconfident (measured: about
    # 0.26 for the GA, 0.09 for the PSO; the corrected moves stay within 8 % per axis)
    assert np.prod(sd / ref_sd) < 0.4, sd / ref_sd
