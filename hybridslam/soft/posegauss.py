"""Gaussians over poses ``[x, y, theta]``: batched 3 x 3 algebra written out element-wise.

numpy's ``linalg`` and ``matmul`` pay a large per-matrix overhead on stacks of tiny matrices;
the symmetric 3 x 3 inverse by cofactors and the quadratic form by elements are exact and
several times faster on the ``(A, M, 3)`` swarms of the GA and PSO stages. Heading differences
are always wrapped (:func:`hybridslam.angles.wrap_angle`).
"""

from __future__ import annotations

import numpy as np

from ..angles import wrap_angle
from ..normals import standard_normal

# pose covariances are floored so that factors exist after zero-length blocks
POSE_JITTER = 1e-12 * np.eye(3)
LOG_2PI = np.log(2.0 * np.pi)


def pose_difference(poses, centre):
    """``poses - centre`` (..., 3) with the heading difference wrapped."""
    d = poses - centre
    d[..., 2] = wrap_angle(d[..., 2])
    return d


def sym3_inverse(A):
    """Inverse and log determinant of symmetric positive definite (..., 3, 3) by cofactors.

    Returns ``(inverse (..., 3, 3), logdet (...))``.
    """
    a, b, c = A[..., 0, 0], A[..., 0, 1], A[..., 0, 2]
    d, e, f = A[..., 1, 1], A[..., 1, 2], A[..., 2, 2]
    c00 = d * f - e * e
    c01 = c * e - b * f
    c02 = b * e - c * d
    c11 = a * f - c * c
    c12 = b * c - a * e
    c22 = a * d - b * b
    det = a * c00 + b * c01 + c * c02
    inv = np.empty_like(A)
    inv[..., 0, 0], inv[..., 1, 1], inv[..., 2, 2] = c00 / det, c11 / det, c22 / det
    inv[..., 0, 1] = inv[..., 1, 0] = c01 / det
    inv[..., 0, 2] = inv[..., 2, 0] = c02 / det
    inv[..., 1, 2] = inv[..., 2, 1] = c12 / det
    return inv, np.log(det)


class PoseGaussian:
    """``N(mean, cov)`` over poses, factored once for many evaluations.

    mean : (M, 3) [m, m, rad]; cov : (M, 3, 3), or ``precision`` (M, 3, 3) its inverse.
    """

    def __init__(self, mean, cov=None, precision=None):
        self.mean = np.asarray(mean, dtype=float)
        if precision is None:
            precision, logdet_cov = sym3_inverse(np.asarray(cov, dtype=float) + POSE_JITTER)
        else:
            precision = np.asarray(precision, dtype=float)
            logdet_cov = -sym3_inverse(precision)[1]
        self.precision = precision
        self._const = -0.5 * (logdet_cov + 3.0 * LOG_2PI)

    def take(self, idx) -> PoseGaussian:
        out = object.__new__(PoseGaussian)
        out.mean, out.precision, out._const = self.mean[idx], self.precision[idx], self._const[idx]
        return out

    def logpdf(self, poses):
        """(..., M) log densities of poses (..., M, 3)."""
        d = pose_difference(poses, self.mean)
        d0, d1, d2 = d[..., 0], d[..., 1], d[..., 2]
        P = self.precision
        maha = (P[:, 0, 0] * d0 * d0 + P[:, 1, 1] * d1 * d1 + P[:, 2, 2] * d2 * d2
                + 2.0 * (P[:, 0, 1] * d0 * d1 + P[:, 0, 2] * d0 * d2 + P[:, 1, 2] * d1 * d2))
        return self._const - 0.5 * maha


def log_gaussian_pose(poses, mean, cov):
    """``log N(poses; mean, cov)`` (..., M) for poses (..., M, 3), mean (M, 3), cov (M, 3, 3)."""
    return PoseGaussian(mean, cov).logpdf(poses)


def sample_pose_gaussian(mean, cov, rng: np.random.Generator, n=None):
    """Draws (M, 3), or (n, M, 3) with ``n``, of ``N(mean, cov)``, heading wrapped."""
    chol = np.linalg.cholesky(cov + POSE_JITTER)
    shape = mean.shape if n is None else (n,) + mean.shape
    x = mean + (chol @ standard_normal(rng, shape)[..., None])[..., 0]
    x[..., 2] = wrap_angle(x[..., 2])
    return x
