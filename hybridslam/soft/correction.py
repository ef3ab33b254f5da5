"""What a GA or PSO move does to a particle's pose, map and weight: faithful or corrected.

A stage finds, per particle ``m`` it may move, a *centre* ``c_m`` (a GA child, a PSO best).
The particle's target at this epoch is its own posterior of the current pose::

    pi_m(x) = p(x | x_t-1, u_t) p(z_t | x, map_m)       (motion prior x measurement likelihood)

with the prior the Gaussian ``N(epoch.prior_mean, epoch.prior_cov)`` and the likelihood under
the particle's map *before* this epoch's update (``epoch.mu, S, known``). Corrections:

``none`` (faithful to GA-/PSO-FastSLAM)
    the pose jumps to ``c_m`` and is weighted by the likelihood there. The search already used
    the likelihood, so each observation is counted twice and the cloud becomes overconfident.
``importance``
    a new pose is drawn from ``q_m = N(c_m, s^2 P_m)`` with ``P_m`` the Laplace (Gauss-Newton)
    covariance of ``pi_m`` at ``c_m``::

        P_m = (prior_cov^-1 + sum_j H_j^T (H_m S H_m^T + R)^-1 H_j)^-1

    (FastSLAM 2.0's refined covariance, linearised at the centre) and weighted by
    ``p(z | x) p(x | x_t-1, u_t) / q_m(x)``: a proper importance sample whatever found ``c_m``,
    provided ``c_m`` does not depend on the new draw.
``metropolis`` (resample-move, Gilks and Berzuini 2001)
    the draw ``x' ~ q_m`` is a Metropolis-Hastings independence proposal, accepted with
    ``alpha = min(1, pi(x') q(x) / (pi(x) q(x')))``; the weight is kept (it belongs to the old
    point, and a pi-invariant move of a properly weighted sample stays properly weighted, before
    or after resampling). The ratio is exact only if ``c_m`` does not depend on the particle's
    current pose ``x``: the stages build their centres so (see ``docs/algorithms.md``).

:func:`apply_moves` carries this out for the three places a stage can sit in the filter.
"""

from __future__ import annotations

import numpy as np

from ..landmarks import measurement_loglik
from .posegauss import PoseGaussian, sample_pose_gaussian, sym3_inverse

CORRECTIONS = ("none", "importance", "metropolis")
PLACEMENTS = ("proposal", "weights", "after_resampling")

# a particle whose motion prior has less spread than this [m^2 rad^2 m^2] cannot move
_MIN_PRIOR_DET = 1e-24


def movable(epoch) -> np.ndarray:
    """(M,) particles a stage may move: some observed landmark is known (else the likelihood
    is flat and a search has nothing to find) and the motion prior has spread."""
    return epoch.known.any(axis=1) & (np.linalg.det(epoch.prior_cov) > _MIN_PRIOR_DET)


def log_likelihood(poses, epoch, observation_cov, idx=slice(None)):
    """``log p(z | x, map)`` (..., m) of the particles ``idx`` at poses (..., m, 3)."""
    return measurement_loglik(
        poses, epoch.z, epoch.mu[idx], epoch.S[idx], epoch.known[idx], observation_cov
    )


def motion_prior(epoch) -> PoseGaussian:
    """``p(x_t | x_t-1, u_t)`` of every particle of the epoch, factored once per epoch."""
    cached = getattr(epoch, "_soft_prior", None)
    if cached is None or cached.mean is not epoch.prior_mean:
        cached = PoseGaussian(epoch.prior_mean, epoch.prior_cov)
        # the epoch object lives for one epoch (a resampled copy gets its own)
        epoch._soft_prior = cached
    return cached


def log_prior(poses, epoch, idx=slice(None)):
    """``log p(x | x_t-1, u_t)`` (..., m) of the particles ``idx`` at poses (..., m, 3)."""
    prior = motion_prior(epoch)
    return prior.logpdf(poses) if isinstance(idx, slice) else prior.take(idx).logpdf(poses)


def laplace_information(poses, epoch, observation_cov, idx=slice(None)):
    """The Gauss-Newton information (m, 3, 3) of ``pi`` at poses (m, 3): the inverse of the
    Laplace covariance of the module docstring, written out element-wise."""
    known = epoch.known[idx]
    S = epoch.S[idx]
    x = poses[:, None, :]
    # unknown slots hold arbitrary means: put them 1 m ahead so the algebra stays finite
    mu = np.where(known[..., None], epoch.mu[idx], x[..., :2] + np.array([1.0, 0.0]))
    dx, dy = mu[..., 0] - x[..., 0], mu[..., 1] - x[..., 1]
    q = dx * dx + dy * dy
    r = np.sqrt(q)
    # landmark Jacobian Hm = [[dx/r, dy/r], [-dy/q, dx/q]]; pose Jacobian [-Hm, [0, -1]^T]
    m00, m01, m10, m11 = dx / r, dy / r, -dy / q, dx / q
    s00, s01, s11 = S[..., 0, 0], S[..., 0, 1], S[..., 1, 1]
    R = observation_cov
    # S_z = Hm S Hm^T + R and its inverse
    p00, p01 = m00 * s00 + m01 * s01, m00 * s01 + m01 * s11
    p10, p11 = m10 * s00 + m11 * s01, m10 * s01 + m11 * s11
    a = p00 * m00 + p01 * m01 + R[0, 0]
    b = p00 * m10 + p01 * m11 + R[0, 1]
    c = p10 * m10 + p11 * m11 + R[1, 1]
    det = a * c - b * b
    i00, i01, i11 = c / det, -b / det, a / det
    # rows of Hx: h1 = [-m00, -m01, 0], h2 = [-m10, -m11, -1];
    # information Hx^T S_z^-1 Hx = i00 h1 h1^T + i01 (h1 h2^T + h2 h1^T) + i11 h2 h2^T
    h1 = (-m00, -m01, 0.0)
    h2 = (-m10, -m11, -1.0)
    info = np.empty(known.shape[:1] + (3, 3))
    for u in range(3):
        for v in range(u, 3):
            e = (i00 * h1[u] * h1[v] + i01 * (h1[u] * h2[v] + h2[u] * h1[v])
                 + i11 * h2[u] * h2[v])
            info[:, u, v] = info[:, v, u] = np.sum(np.where(known, e, 0.0), axis=-1)
    return motion_prior(epoch).precision[idx] + info


def laplace_cov(poses, epoch, observation_cov, idx=slice(None)):
    """The Laplace (Gauss-Newton) covariance (m, 3, 3) of ``pi`` at poses (m, 3)."""
    return sym3_inverse(laplace_information(poses, epoch, observation_cov, idx))[0]


def choose_between(log_w_old, log_w_new, rng: np.random.Generator):
    """Keep one of two properly weighted samples of the same target, unbiasedly.

    The new one is taken with probability ``w_new / (w_old + w_new)`` and the survivor carries
    the mean weight ``(w_old + w_new) / 2``. Returns ``(take_new (n,) bool, log_w (n,))``.
    """
    total = np.logaddexp(log_w_old, log_w_new)
    p_new = np.exp(log_w_new - total)
    return rng.random(np.shape(total)) < p_new, total - np.log(2.0)


def metropolis_accept(log_pi_new, log_pi_old, log_q_new, log_q_old, rng: np.random.Generator):
    """Independence Metropolis-Hastings: ``u < pi(x') q(x) / (pi(x) q(x'))``, (n,) bool."""
    log_alpha = (log_pi_new - log_pi_old) + (log_q_old - log_q_new)
    with np.errstate(invalid="ignore"):
        return np.log(rng.random(np.shape(log_alpha))) < log_alpha


def _count(filt, label, key, n):
    filt.extras[f"{label}_{key}"] = filt.extras.get(f"{label}_{key}", 0) + int(n)


def _record_rate(filt, label, accepted, proposed):
    _count(filt, label, "proposed", proposed)
    _count(filt, label, "accepted", accepted)
    total = filt.extras[f"{label}_proposed"]
    filt.extras[f"{label}_acceptance"] = filt.extras[f"{label}_accepted"] / max(total, 1)


def apply_moves(filt, epoch, centres, mask, correction, placement, proposal_scale, label):
    """Move the particles in ``mask`` (M,) to (or from) ``centres`` (M, 3) and fix their weight
    and map, according to ``correction`` and the stage's ``placement``:

    ``proposal``: before the filter's own update, which then adds the likelihood at the pose;
    ``weights``: after the update, before resampling; ``after_resampling``.
    """
    p = filt.particles
    idx = np.flatnonzero(mask)
    if idx.size == 0:
        return
    R = filt.observation_cov
    before = epoch.log_weights_before
    if correction == "none":
        p.poses[idx] = centres[idx]
        _count(filt, label, "moved", idx.size)
        if placement == "proposal":
            return
        if placement == "after_resampling" and epoch.resampled:
            # resampled weights are uniform: the move changes the map, not the weight
            filt.commit(epoch, mask, reweight=False)
            return
        p.log_weights[idx] = before[idx]
        filt.commit(epoch, mask, reweight=True)
        return

    c = centres[idx]
    info = laplace_information(c, epoch, R, idx) / proposal_scale**2
    cov = sym3_inverse(info)[0]
    x_new = sample_pose_gaussian(c, cov, filt.rng)
    q = PoseGaussian(c, precision=info)
    log_q_new = q.logpdf(x_new)
    ll_new = log_likelihood(x_new, epoch, R, idx)
    lp_new = log_prior(x_new, epoch, idx)
    if correction == "importance":
        if placement == "proposal":
            p.poses[idx] = x_new
            # from the entering weight: a FastSLAM 2.0 sample's own correction is replaced
            p.log_weights[idx] = before[idx] + lp_new - log_q_new
            _record_rate(filt, label, idx.size, idx.size)
            return
        # placement == "weights": choose between the old sample and the new one
        log_w_new = before[idx] + ll_new + lp_new - log_q_new
        extra = getattr(epoch, "association_log_weight", None)
        if extra is not None:
            # unknown association: the new and ignored observations' term is pose-independent
            log_w_new = log_w_new + extra[idx]
        take, log_w = choose_between(p.log_weights[idx], log_w_new, filt.rng)
        moved = np.zeros(p.size, dtype=bool)
        moved[idx[take]] = True
        p.poses[idx[take]] = x_new[take]
        filt.commit(epoch, moved, reweight=False)
        p.log_weights[idx] = log_w
        _record_rate(filt, label, int(take.sum()), idx.size)
        return

    # metropolis
    x_old = p.poses[idx]
    ll_old = log_likelihood(x_old, epoch, R, idx)
    log_pi_old = ll_old + log_prior(x_old, epoch, idx)
    log_q_old = q.logpdf(x_old)
    acc = metropolis_accept(ll_new + lp_new, log_pi_old, log_q_new, log_q_old, filt.rng)
    moved = np.zeros(p.size, dtype=bool)
    moved[idx[acc]] = True
    _record_rate(filt, label, int(acc.sum()), idx.size)
    if not acc.any():
        return
    if placement == "proposal":
        # the filter's update will add the likelihood at the new pose; the weight must stay
        # the one of the old pose
        p.log_weights[idx[acc]] += ll_old[acc] - ll_new[acc]
        p.poses[idx[acc]] = x_new[acc]
        return
    p.poses[idx[acc]] = x_new[acc]
    filt.commit(epoch, moved, reweight=False)
