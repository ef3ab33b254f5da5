"""FastSLAM 2.0's refined proposal as one compiled kernel (see :mod:`.proposal`).

For every particle, the carried Gaussian ``N(x_bar, P)`` is updated by each observed known
landmark in turn (an EKF update of the pose, the landmark's uncertainty folded into the
noise)::

    z_pred = h(x_bar, mu)          H_x, H_m = dh/dx, dh/dmu       (models.observation)
    N      = H_m S H_m^T + R       S_z = H_x P H_x^T + N
    K      = P H_x^T S_z^-1        x_bar' = x_bar + K (z - z_pred)   (headings wrapped)
    P'     = (I - K H_x) P (I - K H_x)^T + K N K^T                    (Joseph form)

then the pose is drawn, ``x = x_bar + L n`` with ``L L^T = P + 1e-12 I`` and ``n`` standard
normals, and its log weight increment is ``log N(x - prior_mean; 0, prior_cov + 1e-12 I) -
log N(x - x_bar; 0, P + 1e-12 I)`` (differences' headings wrapped). The products are written
out in the order numpy evaluated them (``(A B) C``, each entry summed in ascending k); BLAS's
own summation may differ from that in the last bits, so results equal the former numpy code to
round-off, not bit for bit.
"""

from __future__ import annotations

import math

import numpy as np

from ..angles import wrap
from ..compiled import cholesky3_into, kernel, log_gaussian3, matmul_bt_into, matmul_into

# a floor on pose covariances so that a Cholesky factor exists after zero-length steps
POSE_JITTER = 1e-12


@kernel
def _refine(poses, covs, z, mu, S, known, R, normals, prior_mean, prior_cov, x_out, logw_out):
    # returns the first particle whose covariance has no Cholesky factor, or -1
    m, j = known.shape
    mean = np.empty(3)
    P = np.empty((3, 3))
    Hm = np.zeros((2, 2))
    Hx = np.zeros((2, 3))
    Sl = np.empty((2, 2))
    T2 = np.empty((2, 2))
    noise = np.empty((2, 2))
    HP = np.empty((2, 3))
    Sz = np.empty((2, 2))
    Sinv = np.empty((2, 2))
    PHt = np.empty((3, 2))
    K = np.empty((3, 2))
    KH = np.empty((3, 3))
    IKH = np.empty((3, 3))
    A = np.empty((3, 3))
    KN = np.empty((3, 2))
    B = np.empty((3, 3))
    L = np.empty((3, 3))
    d = np.empty(3)
    x = np.empty(3)
    Hx[1, 2] = -1.0
    for i in range(m):
        for u in range(3):
            mean[u] = poses[i, u]
            for w in range(3):
                P[u, w] = covs[i, u, w]
        for k in range(j):
            if not known[i, k]:
                continue
            dx = mu[i, k, 0] - mean[0]
            dy = mu[i, k, 1] - mean[1]
            z_range = math.hypot(dx, dy)
            z_bearing = wrap(math.atan2(dy, dx) - mean[2])
            q = dx * dx + dy * dy
            r = math.sqrt(q)
            Hm[0, 0], Hm[0, 1] = dx / r, dy / r
            Hm[1, 0], Hm[1, 1] = -dy / q, dx / q
            Hx[0, 0], Hx[0, 1] = -Hm[0, 0], -Hm[0, 1]
            Hx[1, 0], Hx[1, 1] = -Hm[1, 0], -Hm[1, 1]
            for u in range(2):
                for w in range(2):
                    Sl[u, w] = S[i, k, u, w]
            matmul_into(Hm, Sl, T2)
            matmul_bt_into(T2, Hm, noise)
            for u in range(2):
                for w in range(2):
                    noise[u, w] = noise[u, w] + R[u, w]
            matmul_into(Hx, P, HP)
            matmul_bt_into(HP, Hx, Sz)
            for u in range(2):
                for w in range(2):
                    Sz[u, w] = Sz[u, w] + noise[u, w]
            det = Sz[0, 0] * Sz[1, 1] - Sz[0, 1] * Sz[1, 0]
            Sinv[0, 0] = Sz[1, 1] / det
            Sinv[1, 1] = Sz[0, 0] / det
            Sinv[0, 1] = -Sz[0, 1] / det
            Sinv[1, 0] = -Sz[1, 0] / det
            matmul_bt_into(P, Hx, PHt)
            matmul_into(PHt, Sinv, K)
            nu0 = z[k, 0] - z_range
            nu1 = wrap(z[k, 1] - z_bearing)
            for u in range(3):
                mean[u] = mean[u] + (K[u, 0] * nu0 + K[u, 1] * nu1)
            mean[2] = wrap(mean[2])
            matmul_into(K, Hx, KH)
            for u in range(3):
                for w in range(3):
                    IKH[u, w] = (1.0 if u == w else 0.0) - KH[u, w]
            matmul_into(IKH, P, A)
            matmul_bt_into(A, IKH, B)
            matmul_into(K, noise, KN)
            matmul_bt_into(KN, K, A)
            for u in range(3):
                for w in range(3):
                    P[u, w] = B[u, w] + A[u, w]
        if not cholesky3_into(P, POSE_JITTER, L):
            return i
        for u in range(3):
            x[u] = mean[u] + (L[u, 0] * normals[i, 0] + L[u, 1] * normals[i, 1]
                              + L[u, 2] * normals[i, 2])
        x[2] = wrap(x[2])
        for u in range(3):
            d[u] = x[u] - mean[u]
        d[2] = wrap(d[2])
        log_prop = log_gaussian3(d, L)
        for u in range(3):
            d[u] = x[u] - prior_mean[i, u]
            for w in range(3):
                A[u, w] = prior_cov[i, u, w]
        d[2] = wrap(d[2])
        if not cholesky3_into(A, POSE_JITTER, L):
            return i
        logw_out[i] = log_gaussian3(d, L) - log_prop
        for u in range(3):
            x_out[i, u] = x[u]
    return -1


def _f64(a):
    return np.ascontiguousarray(a, dtype=np.float64)


def refine_and_sample(poses, pose_covs, z, mu, S, known, observation_cov, normals, prior_mean,
                      prior_cov):
    """Refine every particle's carried Gaussian by its known observed landmarks, draw its pose.

    Parameters
    ----------
    poses : (M, 3) carried means [m, m, rad]; pose_covs : (M, 3, 3) their covariances
    z : (J, 2) [m, rad]; mu, S, known : (M, J, 2), (M, J, 2, 2), (M, J) the observed landmarks
    observation_cov : (2, 2) [m^2, rad^2]
    normals : (M, 3) standard normal draws
    prior_mean, prior_cov : (M, 3), (M, 3, 3) the motion prior of the epoch

    Returns
    -------
    x : (M, 3) the sampled poses; log_w : (M,) ``log p(x) - log q(x)``

    Raises
    ------
    numpy.linalg.LinAlgError
        a covariance (refined or prior, plus the jitter) that is not positive definite.
    """
    m = poses.shape[0]
    x, log_w = np.empty((m, 3)), np.empty(m)
    bad = _refine(_f64(poses), _f64(pose_covs), _f64(z), _f64(mu), _f64(S),
                  np.ascontiguousarray(known, dtype=np.bool_), _f64(observation_cov),
                  _f64(normals), _f64(prior_mean), _f64(prior_cov), x, log_w)
    if bad >= 0:
        raise np.linalg.LinAlgError(
            f"FastSLAM 2.0: the pose covariance of particle {bad} is not positive definite")
    return x, log_w
