"""Point estimates of a particle set: weighted mean pose, its covariance, best particle, map.

Mean pose: ``x_bar = sum_m w_m x_m`` for position and the circular mean for heading.
Covariance (of the Gaussian mixture the particles represent)::

    P = sum_m w_m [ (x_m - x_bar)(x_m - x_bar)^T + P_m ]

with the heading difference wrapped and ``P_m`` a particle's own pose covariance where it
carries one (FastSLAM 2.0 between samples), else zero.
"""

import math

import numba
import numpy as np

from .angles import wrap
from .compiled import ThreadedKernel

# particles per partial sum of the second moments: they run over fixed slices of the
# particles, whose sums are then added in slice order, so that the bits do not depend on the
# thread count
SLICE = 1024


@ThreadedKernel
def _position_and_trig(poses, w, mean, sin, cos):
    # the sines and cosines of every heading (independent: shared out by set, or by particle
    # where there is one set), then per hypothesis set b the weighted mean position (sums in
    # particle order, as numpy's matmul over the strided positions)
    n_sets, m, _ = poses.shape
    if n_sets > 1:
        for b in numba.prange(n_sets):
            for i in range(m):
                sin[b, i] = math.sin(poses[b, i, 2])
                cos[b, i] = math.cos(poses[b, i, 2])
    else:
        for i in numba.prange(m):
            sin[0, i] = math.sin(poses[0, i, 2])
            cos[0, i] = math.cos(poses[0, i, 2])
    for b in numba.prange(n_sets):
        sx = sy = 0.0
        for i in range(m):
            sx += w[i] * poses[b, i, 0]
            sy += w[i] * poses[b, i, 1]
        mean[b, 0], mean[b, 1] = sx, sy


@ThreadedKernel
def _second_moments(poses, w, s, c, mean, cov, partial, slice_len):
    # the circular mean heading of each set, then the six weighted second moments about the
    # mean over (set, slice) jobs, independent of each other; the slices' sums are added per
    # set in order, serially
    n_sets, m, _ = poses.shape
    n_slices = partial.shape[1]
    for b in range(n_sets):
        mean[b, 2] = math.atan2(s[b], c[b])
    for job in numba.prange(n_sets * n_slices):
        b, k = job // n_slices, job % n_slices
        xx = xy = xt = yy = yt = tt = 0.0
        for i in range(k * slice_len, min((k + 1) * slice_len, m)):
            dx = poses[b, i, 0] - mean[b, 0]
            dy = poses[b, i, 1] - mean[b, 1]
            dt = wrap(poses[b, i, 2] - mean[b, 2])
            wx, wy, wt = w[i] * dx, w[i] * dy, w[i] * dt
            xx += wx * dx
            xy += wx * dy
            xt += wx * dt
            yy += wy * dy
            yt += wy * dt
            tt += wt * dt
        p = partial[b, k]
        p[0], p[1], p[2], p[3], p[4], p[5] = xx, xy, xt, yy, yt, tt
    sums = np.empty(6)
    for b in range(n_sets):
        for u in range(6):
            acc = partial[b, 0, u]
            for k in range(1, n_slices):
                acc += partial[b, k, u]
            sums[u] = acc
        cov[b, 0, 0], cov[b, 0, 1], cov[b, 0, 2] = sums[0], sums[1], sums[2]
        cov[b, 1, 0], cov[b, 1, 1], cov[b, 1, 2] = sums[1], sums[3], sums[4]
        cov[b, 2, 0], cov[b, 2, 1], cov[b, 2, 2] = sums[2], sums[4], sums[5]


def pose_estimate(poses, weights, pose_covs=None):
    """Weighted mean and covariance of pose hypotheses.

    Two compiled passes around numpy's matrix-vector products for the weighted sums of the
    heading's sine and cosine: the mean position and the trigonometry, then the circular mean
    heading and the weighted second moments about the mean, summed over fixed slices of
    :data:`SLICE` particles added in order (the same bits on any thread count). The mean
    keeps the bits of the products it had since the golden set was recorded: a closed loop
    steers by it, and would amplify any change of its last bit.

    Parameters
    ----------
    poses : (..., M, 3) [m, m, rad]
    weights : (M,) normalised
    pose_covs : (..., M, 3, 3) or None

    Returns
    -------
    mean : (..., 3); cov : (..., 3, 3)
    """
    poses = np.ascontiguousarray(poses, dtype=np.float64)
    weights = np.ascontiguousarray(weights, dtype=np.float64)
    lead, m = poses.shape[:-2], poses.shape[-2]
    if m == 0:
        raise ValueError("pose_estimate: no particles (poses of shape "
                         f"{poses.shape}): a weighted mean needs at least one")
    if weights.shape != (m,):
        raise ValueError(f"pose_estimate: weights of shape {weights.shape} for {m} particles")
    if 0 in lead:  # no sets: the kernels index set 0
        return np.zeros(lead + (3,)), np.zeros(lead + (3, 3))
    flat = poses.reshape((-1, m, 3))
    n = flat.shape[0]
    mean = np.empty((n, 3))
    trig = np.empty((2, n, m))  # sines, cosines: one allocation
    work = n * m
    _position_and_trig(work, flat, weights, mean, trig[0], trig[1])
    # the weighted sums of the heading's sine and cosine, in their former shapes lead + (m,)
    # (a dot product for one set, a matrix-vector product for many: the same BLAS calls)
    s = trig[0].reshape(lead + (m,)) @ weights
    c = trig[1].reshape(lead + (m,)) @ weights
    cov = np.empty((n, 3, 3))
    partial = np.empty((n, max(1, -(-m // SLICE)), 6))
    _second_moments(work, flat, weights, np.reshape(s, -1), np.reshape(c, -1), mean, cov,
                    partial, SLICE)
    mean = mean.reshape(lead + (3,))
    cov = cov.reshape(lead + (3, 3))
    if pose_covs is not None:
        cov = cov + np.einsum("m,...mij->...ij", weights, pose_covs)
    return mean, cov


def map_estimate(means, covs, known, weights, mode="weighted"):
    """The map as one Gaussian per landmark slot.

    Parameters
    ----------
    means, covs, known : (M, N, 2), (M, N, 2, 2), (M, N)
    weights : (M,) normalised
    mode : ``weighted`` (moment-matched over the particles that know the slot, weighted; a
        slot enters only where the particles that know it hold more than half the weight, so
        that a landmark most of the posterior has not started is not reported) or ``best``
        (the highest-weight particle's map)

    Returns
    -------
    slots : (L,) indices of slots in the estimate; mean : (L, 2); cov : (L, 2, 2)
    """
    if mode == "best":
        b = int(np.argmax(weights))
        slots = np.flatnonzero(known[b])
        return slots, means[b, slots].copy(), covs[b, slots].copy()
    wk = weights[:, None] * known  # (M, N)
    total = wk.sum(axis=0)
    slots = np.flatnonzero(total > 0.5)
    wk = wk[:, slots] / total[slots]
    mu = np.einsum("mn,mni->ni", wk, means[:, slots])
    dev = means[:, slots] - mu[None]
    cov = np.einsum("mn,mnij->nij", wk, covs[:, slots]) + np.einsum(
        "mn,mni,mnj->nij", wk, dev, dev
    )
    return slots, mu, cov


def particle_map_estimate(particles, weights, mode="weighted", known=None, chunk: int = 1024):
    """:func:`map_estimate` of a :class:`~hybridslam.particles.ParticleSet`, ``chunk`` slots
    at a time (each slot's estimate is independent of the others', so the result is the same
    as over the whole map) without ever forming the dense ``(M, N, 2, 2)`` maps.

    ``known`` : (M, N) bool, the slots to report (default: the particles' known slots).
    """
    m, n = particles.size, particles.capacity
    out_slots, out_mean, out_cov = [], [], []
    for lo in range(0, n, chunk):
        cols = np.arange(lo, min(lo + chunk, n))
        mu, S, kn = particles.gather(np.broadcast_to(cols, (m, cols.size)))
        if known is not None:
            kn = known[:, lo : lo + cols.size]
        s, mean, cov = map_estimate(mu, S, kn, weights, mode)
        out_slots.append(s + lo)
        out_mean.append(mean)
        out_cov.append(cov)
    if not out_slots:
        return np.zeros(0, dtype=np.int64), np.zeros((0, 2)), np.zeros((0, 2, 2))
    return np.concatenate(out_slots), np.concatenate(out_mean), np.concatenate(out_cov)
