"""The target a stage's move serves, per particle, and its Laplace approximation.

Particle ``m``'s target at this epoch is its own posterior of the current pose::

    pi_m(x) = p(x | x_t-1, u_t) p(z_t | x, map_m)       (motion prior x measurement likelihood)

with the prior the Gaussian ``N(epoch.prior_mean, epoch.prior_cov)`` (factored once per epoch:
:attr:`~hybridslam.fastslam.epoch.EpochContext.motion_prior`) and the likelihood under the
particle's map *before* this epoch's update (``epoch.mu, S, known``). The Laplace
(Gauss-Newton) covariance of ``pi_m`` at a centre ``c_m``::

    P_m = (prior_cov^-1 + sum_j H_j^T (H_m S H_m^T + R)^-1 H_j)^-1

is FastSLAM 2.0's refined covariance, linearised at the centre. Every function takes the
:class:`~hybridslam.fastslam.epoch.EpochContext` and ``idx``, the particles concerned.
"""

from __future__ import annotations

import numpy as np

from ..landmarks import measurement_loglik
from .posegauss import sym3_inverse

# a particle whose motion prior has less spread than this [m^2 rad^2 m^2] cannot move
_MIN_PRIOR_DET = 1e-24


def movable(epoch) -> np.ndarray:
    """(M,) particles a stage may move: some observed landmark is known (else the likelihood
    is flat and a search has nothing to find) and the motion prior has spread."""
    return epoch.known.any(axis=1) & (np.linalg.det(epoch.prior_cov) > _MIN_PRIOR_DET)


def log_likelihood(poses, ctx, idx=slice(None)):
    """``log p(z | x, map)`` (..., m) of the particles ``idx`` at poses (..., m, 3)."""
    e = ctx.epoch
    return measurement_loglik(poses, e.z, e.mu[idx], e.S[idx], e.known[idx], ctx.observation_cov)


def log_prior(poses, ctx, idx=slice(None)):
    """``log p(x | x_t-1, u_t)`` (..., m) of the particles ``idx`` at poses (..., m, 3)."""
    prior = ctx.motion_prior
    return prior.logpdf(poses) if isinstance(idx, slice) else prior.take(idx).logpdf(poses)


def laplace_information(poses, ctx, idx=slice(None)):
    """The Gauss-Newton information (m, 3, 3) of ``pi`` at poses (m, 3): the inverse of the
    Laplace covariance of the module docstring, written out element-wise."""
    epoch = ctx.epoch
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
    R = ctx.observation_cov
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
    return ctx.motion_prior.precision[idx] + info


def laplace_cov(poses, ctx, idx=slice(None)):
    """The Laplace (Gauss-Newton) covariance (m, 3, 3) of ``pi`` at poses (m, 3)."""
    return sym3_inverse(laplace_information(poses, ctx, idx))[0]
