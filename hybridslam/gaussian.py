"""Batched small Gaussians: closed-form 2x2 algebra and log densities.

Numpy's ``linalg`` has a large per-call overhead for stacks of tiny matrices; the 2x2 forms
below are exact and an order of magnitude faster on ``(M, J, 2, 2)`` stacks.
"""

import numpy as np

LOG_2PI = np.log(2.0 * np.pi)


def det2(A):
    """Determinants of (..., 2, 2)."""
    return A[..., 0, 0] * A[..., 1, 1] - A[..., 0, 1] * A[..., 1, 0]


def inv2(A):
    """Inverses of (..., 2, 2) (adjugate over determinant)."""
    d = det2(A)
    out = np.empty_like(A)
    out[..., 0, 0] = A[..., 1, 1] / d
    out[..., 1, 1] = A[..., 0, 0] / d
    out[..., 0, 1] = -A[..., 0, 1] / d
    out[..., 1, 0] = -A[..., 1, 0] / d
    return out


def sandwich(A, S):
    """``A S A^T`` for stacks; A (..., p, q), S (..., q, q)."""
    return A @ S @ np.swapaxes(A, -1, -2)


def log_gaussian_2d(nu, S):
    """``log N(nu; 0, S)`` for innovations nu (..., 2) and covariances S (..., 2, 2)."""
    d = det2(S)
    a, b, c = S[..., 0, 0], S[..., 0, 1], S[..., 1, 1]
    # nu^T S^-1 nu with the adjugate, without forming the inverse
    maha = (c * nu[..., 0] ** 2 - 2.0 * b * nu[..., 0] * nu[..., 1] + a * nu[..., 1] ** 2) / d
    return -0.5 * (maha + np.log(d)) - LOG_2PI


def mahalanobis2_2d(nu, S):
    """Squared Mahalanobis distance ``nu^T S^-1 nu`` for (..., 2) and (..., 2, 2)."""
    d = det2(S)
    a, b, c = S[..., 0, 0], S[..., 0, 1], S[..., 1, 1]
    return (c * nu[..., 0] ** 2 - 2.0 * b * nu[..., 0] * nu[..., 1] + a * nu[..., 1] ** 2) / d


def log_gaussian(x, mean, cov):
    """``log N(x; mean, cov)`` for general dimension, batched over leading axes.

    The difference in the last coordinate is *not* wrapped: callers with a heading component
    pass the wrapped difference as ``x`` and zero as ``mean``.
    """
    diff = x - mean
    chol = np.linalg.cholesky(cov)
    sol = np.linalg.solve(chol, diff[..., None])[..., 0]
    k = diff.shape[-1]
    logdet = 2.0 * np.sum(np.log(np.diagonal(chol, axis1=-2, axis2=-1)), axis=-1)
    return -0.5 * (np.sum(sol * sol, axis=-1) + logdet + k * LOG_2PI)
