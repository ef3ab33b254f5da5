"""Differential-drive (unicycle) motion on measured ``[v, omega]`` over a step ``dt``.

Model (midpoint integration, exact for straight lines, second order on arcs)::

    theta_m = theta + omega dt / 2
    x'      = x + v dt cos(theta_m)
    y'      = y + v dt sin(theta_m)
    theta'  = wrap(theta + omega dt)

Control noise is additive on the odometry: ``[v, omega] + e``, ``e ~ N(0, odometry_cov)``, drawn
independently every control step; ``odometry_cov`` is in ``[(m/s)^2, (rad/s)^2]``. A per-step
factor ``cov_scale`` (B,) (bridged readings, :mod:`hybridslam.readings`) makes the covariance of
step k ``cov_scale[k] * odometry_cov``: its noise is scaled by ``sqrt(cov_scale[k])``.
"""

import math

import numba
import numpy as np

from ..angles import wrap, wrap_angle
from ..compiled import ThreadedKernel, kernel, matmul_bt_into, matmul_into
from ..normals import standard_normal


def unicycle_step(poses, v, omega, dt):
    """One step of the unicycle model.

    Parameters
    ----------
    poses : (..., 3) [m, m, rad]
    v, omega : broadcastable to ``poses[..., 0]`` [m/s], [rad/s]
    dt : float or broadcastable [s]

    Returns
    -------
    (..., 3) the poses after the step.
    """
    theta = poses[..., 2]
    theta_m = theta + 0.5 * omega * dt
    out = np.empty(np.broadcast_shapes(poses.shape, np.shape(theta_m) + (3,)))
    out[..., 0] = poses[..., 0] + v * dt * np.cos(theta_m)
    out[..., 1] = poses[..., 1] + v * dt * np.sin(theta_m)
    out[..., 2] = wrap_angle(theta + omega * dt)
    return out


@ThreadedKernel
def _block_path(poses, odometry, dt, noise, noise_std, step_scale, out):
    # per particle, the running sums of numpy's cumsum along the block (same additions); the
    # error of step k is noise[k] * noise_std (* step_scale[k] where given), the products the
    # numpy code formed in that order
    b, m = out.shape[0], out.shape[1]
    noisy = noise.shape[0] > 0
    scaled = step_scale.shape[0] > 0
    for i in numba.prange(m):
        sum_theta = 0.0
        sum_x = 0.0
        sum_y = 0.0
        for k in range(b):
            v, omega = odometry[k, 0], odometry[k, 1]
            if noisy:
                e_v = noise[k, i, 0] * noise_std[0]
                e_omega = noise[k, i, 1] * noise_std[1]
                if scaled:
                    e_v = e_v * step_scale[k]
                    e_omega = e_omega * step_scale[k]
                v = v + e_v
                omega = omega + e_omega
            dtheta = omega * dt[k]
            sum_theta = dtheta if k == 0 else sum_theta + dtheta
            theta_after = poses[i, 2] + sum_theta
            theta_mid = theta_after - 0.5 * dtheta
            dist = v * dt[k]
            step_x = dist * math.cos(theta_mid)
            step_y = dist * math.sin(theta_mid)
            sum_x = step_x if k == 0 else sum_x + step_x
            sum_y = step_y if k == 0 else sum_y + step_y
            out[k, i, 0] = poses[i, 0] + sum_x
            out[k, i, 1] = poses[i, 1] + sum_y
            out[k, i, 2] = wrap(theta_after)


def propagate_block(poses, odometry, dt, noise=None):
    """Run ``B`` consecutive steps for every particle at once (one compiled loop).

    Headings are cumulative sums of ``omega dt`` and positions cumulative sums of the midpoint
    displacements from the block's start (numpy's ``cumsum`` order, bit for bit).

    Parameters
    ----------
    poses : (M, 3) [m, m, rad] poses before the block
    odometry : (B, 2) measured ``[v, omega]`` [m/s, rad/s]
    dt : (B,) [s]
    noise : (B, M, 2) or None, additive errors on ``[v, omega]`` [m/s, rad/s]

    Returns
    -------
    (B, M, 3) the pose after each step of the block.
    """
    poses = np.ascontiguousarray(poses, dtype=np.float64)
    odometry = np.ascontiguousarray(odometry, dtype=np.float64)
    dt = np.ascontiguousarray(dt, dtype=np.float64)
    if noise is None:
        noise = _NO_NOISE
    noise = np.ascontiguousarray(noise, dtype=np.float64)
    return _path(poses, odometry, dt, noise, _UNIT, _NO_SCALE)


def _path(poses, odometry, dt, noise, noise_std, step_scale):
    out = np.empty((odometry.shape[0], poses.shape[0], 3))
    _block_path(out.shape[0] * out.shape[1], poses, odometry, dt, noise, noise_std, step_scale,
                out)
    return out


_NO_NOISE = np.empty((0, 0, 2))
_UNIT = np.ones(2)  # x 1.0 is exact: precomputed errors pass through unchanged
_NO_SCALE = np.empty(0)


def propagate(poses, odometry, dt, odometry_cov, rng, chol=None, cov_scale=None):
    """Sample the motion model over a block: ``(B, M, 3)`` poses after each step.

    Noise is drawn as one ``(B, M, 2)`` array, which consumes the generator exactly as ``B``
    single-step draws of ``(M, 2)`` do, so block and step-by-step runs agree bit for bit.
    ``chol`` is the Cholesky factor of ``odometry_cov`` where the caller keeps it;
    ``cov_scale`` (B,) or None multiplies step k's covariance (its noise by the square root).
    """
    m = poses.shape[0]
    b = odometry.shape[0]
    if chol is None:
        chol = np.linalg.cholesky(odometry_cov)
    normals = standard_normal(rng, (b, m, 2))
    step_scale = _NO_SCALE if cov_scale is None else np.sqrt(
        np.ascontiguousarray(cov_scale, dtype=np.float64))
    if chol[1, 0] == 0.0:
        # independent errors on v and omega: normals @ chol.T is normals * diag(chol) exactly
        # (the other term is a product with zero), formed inside the kernel
        noise_std = np.ascontiguousarray(np.diagonal(chol), dtype=np.float64)
    else:
        normals, noise_std = normals @ chol.T, _UNIT
    return _path(np.ascontiguousarray(poses, dtype=np.float64),
                 np.ascontiguousarray(odometry, dtype=np.float64),
                 np.ascontiguousarray(dt, dtype=np.float64), normals, noise_std, step_scale)


def motion_jacobians(poses, v, omega, dt):
    """Jacobians of :func:`unicycle_step`.

    Returns
    -------
    G : (..., 3, 3) d pose' / d pose
    V : (..., 3, 2) d pose' / d [v, omega]
    """
    theta_m = poses[..., 2] + 0.5 * omega * dt
    c, s = np.cos(theta_m), np.sin(theta_m)
    shape = np.shape(theta_m)
    G = np.zeros(shape + (3, 3))
    G[..., 0, 0] = G[..., 1, 1] = G[..., 2, 2] = 1.0
    G[..., 0, 2] = -v * dt * s
    G[..., 1, 2] = v * dt * c
    V = np.zeros(shape + (3, 2))
    V[..., 0, 0] = dt * c
    V[..., 1, 0] = dt * s
    V[..., 0, 1] = -0.5 * v * dt * dt * s
    V[..., 1, 1] = 0.5 * v * dt * dt * c
    V[..., 2, 1] = dt
    return G, V


@kernel
def _grow_covs(P0, start, path, odometry, dt, Q, scale, out):
    # per particle, step by step: P = (G P) G^T + (V Qk) V^T with the Jacobians of
    # motion_jacobians at the pose before the step (products summed in ascending k)
    b_steps, m = path.shape[0], path.shape[1]
    P = np.empty((3, 3))
    G = np.eye(3)
    V = np.zeros((3, 2))
    Qk = np.empty((2, 2))
    GP = np.empty((3, 3))
    VQ = np.empty((3, 2))
    A = np.empty((3, 3))
    W = np.empty((3, 3))
    for i in range(m):
        for u in range(3):
            for w in range(3):
                P[u, w] = P0[i, u, w]
        for k in range(b_steps):
            theta = start[i, 2] if k == 0 else path[k - 1, i, 2]
            v, omega, h = odometry[k, 0], odometry[k, 1], dt[k]
            theta_m = theta + 0.5 * omega * h
            c, s = math.cos(theta_m), math.sin(theta_m)
            G[0, 2] = -v * h * s
            G[1, 2] = v * h * c
            V[0, 0] = h * c
            V[1, 0] = h * s
            V[0, 1] = -0.5 * v * h * h * s
            V[1, 1] = 0.5 * v * h * h * c
            V[2, 1] = h
            for u in range(2):
                for w in range(2):
                    Qk[u, w] = scale[k] * Q[u, w]
            matmul_into(G, P, GP)
            matmul_bt_into(GP, G, A)
            matmul_into(V, Qk, VQ)
            matmul_bt_into(VQ, V, W)
            for u in range(3):
                for w in range(3):
                    P[u, w] = A[u, w] + W[u, w]
                    out[k, i, u, w] = P[u, w]


def grow_pose_covs(start, path, odometry, dt, odometry_cov, P0, cov_scale=None):
    """The linearised pose covariance after each step of a block (one compiled loop).

    ``P_k = G_k P_k-1 G_k^T + V_k (cov_scale[k] odometry_cov) V_k^T`` with the Jacobians of
    :func:`motion_jacobians` at the mean pose before step k; :func:`block_pose_cov` gives the
    last one alone.

    Parameters
    ----------
    start : (M, 3) mean poses before the block; path : (B, M, 3) after each step
    odometry : (B, 2) [m/s, rad/s]; dt : (B,) [s]; odometry_cov : (2, 2)
    P0 : (M, 3, 3) the covariance before the block
    cov_scale : (B,) or None, factor on step k's ``odometry_cov``

    Returns
    -------
    (B, M, 3, 3) the covariance after each step.
    """
    b = odometry.shape[0]
    scale = np.ones(b) if cov_scale is None else np.asarray(cov_scale, dtype=np.float64)
    out = np.empty((b,) + np.shape(P0))
    _grow_covs(np.ascontiguousarray(P0, dtype=np.float64),
               np.ascontiguousarray(start, dtype=np.float64),
               np.ascontiguousarray(path, dtype=np.float64),
               np.ascontiguousarray(odometry, dtype=np.float64),
               np.ascontiguousarray(dt, dtype=np.float64),
               np.ascontiguousarray(odometry_cov, dtype=np.float64),
               np.ascontiguousarray(scale), out)
    return out


def block_pose_cov(start, path, odometry, dt, odometry_cov, P0, cov_scale=None):
    """The linearised pose covariance after a block, in one pass over all its steps.

    Equals ``B`` steps of ``P_k = G_k P_k-1 G_k^T + V_k odometry_cov V_k^T`` along the mean path:
    every ``G`` is the identity plus a heading column ``[a, b, 0]``, and products of such
    matrices just add their columns, so ``G_B-1 ... G_j+1 = I + C(s_B-1 - s_j)`` with ``s`` the
    running sums of the columns, and the recursion becomes one stacked sum.

    Parameters
    ----------
    start : (M, 3) mean poses before the block; path : (B, M, 3) after each step
    odometry : (B, 2) [m/s, rad/s]; dt : (B,) [s]; odometry_cov : (2, 2)
    P0 : (M, 3, 3) the covariance before the block
    cov_scale : (B,) or None, factor on step k's ``odometry_cov``

    Returns
    -------
    (M, 3, 3) the covariance after the block.
    """
    before = np.concatenate([start[None], path[:-1]], axis=0)
    # the Jacobians of motion_jacobians, component first (numpy is slow on stacks of tiny
    # trailing matrices): G's heading column [a, b], V's columns v0, v1, each (B, M)
    vel = odometry[:, 0][:, None]
    dt = np.asarray(dt, dtype=float)[:, None]
    theta_m = before[..., 2] + 0.5 * odometry[:, 1][:, None] * dt
    c, s = np.cos(theta_m), np.sin(theta_m)
    zero = np.zeros_like(c)
    v0 = np.stack([dt * c, dt * s, zero])
    v1 = np.stack([-0.5 * vel * dt * dt * s, 0.5 * vel * dt * dt * c, dt + zero])
    Q = odometry_cov
    W = (Q[0, 0] * v0[:, None] * v0[None, :]
         + Q[0, 1] * (v0[:, None] * v1[None, :] + v1[:, None] * v0[None, :])
         + Q[1, 1] * v1[:, None] * v1[None, :])  # (3, 3, B, M) = V Q V^T
    if cov_scale is not None:
        W = W * np.asarray(cov_scale, dtype=float)[:, None]
    cols = np.cumsum(np.stack([-vel * dt * s, vel * dt * c]), axis=1)  # (2, B, M) running sums
    d = cols[:, -1:] - np.concatenate([np.zeros_like(cols[:, :1]), cols], axis=1)  # (2, B+1, M)
    X = np.concatenate([np.moveaxis(P0, (-2, -1), (0, 1))[:, :, None], W], axis=2)
    # T X T^T with T = I + C(d): only the x, y rows and columns pick up heading terms
    x2 = np.ascontiguousarray(X[:2, 2])  # (2, B+1, M)
    x22 = X[2, 2]
    P = np.sum(X, axis=2)  # (3, 3, M)
    P[:2, :2] += np.sum(
        d[:, None] * x2[None, :] + x2[:, None] * d[None, :] + x22 * d[:, None] * d[None, :],
        axis=2,
    )
    col = np.sum(x22 * d, axis=1)
    P[:2, 2] += col
    P[2, :2] += col
    return np.ascontiguousarray(np.moveaxis(P, (0, 1), (-2, -1)))
