"""Differential-drive (unicycle) motion on measured ``[v, omega]`` over a step ``dt``.

Model (midpoint integration, exact for straight lines, second order on arcs)::

    theta_m = theta + omega dt / 2
    x'      = x + v dt cos(theta_m)
    y'      = y + v dt sin(theta_m)
    theta'  = wrap(theta + omega dt)

Control noise is additive on the odometry: ``[v, omega] + e``, ``e ~ N(0, odometry_cov)``, drawn
independently every control step; ``odometry_cov`` is in ``[(m/s)^2, (rad/s)^2]``.
"""

import numpy as np

from ..angles import wrap_angle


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


def propagate_block(poses, odometry, dt, noise=None):
    """Run ``B`` consecutive steps for every particle at once.

    Headings are cumulative sums of ``omega dt`` and positions cumulative sums of the midpoint
    displacements, so a block costs a handful of array operations whatever ``B`` is.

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
    v = odometry[:, 0][:, None]
    omega = odometry[:, 1][:, None]
    if noise is not None:
        v = v + noise[..., 0]
        omega = omega + noise[..., 1]
    dt = np.asarray(dt, dtype=float)[:, None]
    dtheta = omega * dt  # (B, M)
    theta_after = poses[None, :, 2] + np.cumsum(dtheta, axis=0)
    theta_mid = theta_after - 0.5 * dtheta
    dist = v * dt
    out = np.empty(theta_after.shape + (3,))
    out[..., 0] = poses[None, :, 0] + np.cumsum(dist * np.cos(theta_mid), axis=0)
    out[..., 1] = poses[None, :, 1] + np.cumsum(dist * np.sin(theta_mid), axis=0)
    out[..., 2] = wrap_angle(theta_after)
    return out


def propagate(poses, odometry, dt, odometry_cov, rng, chol=None):
    """Sample the motion model over a block: ``(B, M, 3)`` poses after each step.

    Noise is drawn as one ``(B, M, 2)`` array, which consumes the generator exactly as ``B``
    single-step draws of ``(M, 2)`` do, so block and step-by-step runs agree bit for bit.
    ``chol`` is the Cholesky factor of ``odometry_cov`` where the caller keeps it.
    """
    m = poses.shape[0]
    b = odometry.shape[0]
    if chol is None:
        chol = np.linalg.cholesky(odometry_cov)
    noise = rng.standard_normal((b, m, 2)) @ chol.T
    return propagate_block(poses, odometry, dt, noise)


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
