"""Range-bearing observation of a point landmark.

Model, for a robot at ``(x, y, theta)`` and a landmark at ``(mx, my)``::

    d       = (mx - x, my - y),  q = |d|^2
    range   = sqrt(q)
    bearing = wrap(atan2(dy, dx) - theta)

Observation noise is additive, ``N(0, observation_cov)`` in ``[m^2, rad^2]``.
"""

import numpy as np

from ..angles import wrap_angle


def predict_observation(poses, landmarks):
    """Expected ``[range, bearing]`` (..., 2) [m, rad] of ``landmarks`` (..., 2) from ``poses``
    (..., 3); the leading shapes broadcast."""
    dx = landmarks[..., 0] - poses[..., 0]
    dy = landmarks[..., 1] - poses[..., 1]
    out = np.empty(np.shape(dx) + (2,))
    out[..., 0] = np.hypot(dx, dy)
    out[..., 1] = wrap_angle(np.arctan2(dy, dx) - poses[..., 2])
    return out


def observation_jacobians(poses, landmarks):
    """Jacobians of :func:`predict_observation`.

    Returns
    -------
    H_pose : (..., 2, 3) d z / d [x, y, theta]
    H_landmark : (..., 2, 2) d z / d [mx, my]
    """
    dx = landmarks[..., 0] - poses[..., 0]
    dy = landmarks[..., 1] - poses[..., 1]
    q = dx * dx + dy * dy
    r = np.sqrt(q)
    shape = np.shape(dx)
    H_landmark = np.empty(shape + (2, 2))
    H_landmark[..., 0, 0] = dx / r
    H_landmark[..., 0, 1] = dy / r
    H_landmark[..., 1, 0] = -dy / q
    H_landmark[..., 1, 1] = dx / q
    H_pose = np.zeros(shape + (2, 3))
    H_pose[..., :, :2] = -H_landmark
    H_pose[..., 1, 2] = -1.0
    return H_pose, H_landmark


def inverse_observation(poses, z):
    """The landmark position (..., 2) [m] that observation ``z`` (..., 2) implies from ``poses``."""
    phi = poses[..., 2] + z[..., 1]
    out = np.empty(np.shape(phi) + (2,))
    out[..., 0] = poses[..., 0] + z[..., 0] * np.cos(phi)
    out[..., 1] = poses[..., 1] + z[..., 0] * np.sin(phi)
    return out


def inverse_observation_jacobian(poses, z):
    """d landmark / d [range, bearing] (..., 2, 2) of :func:`inverse_observation`."""
    phi = poses[..., 2] + z[..., 1]
    c, s = np.cos(phi), np.sin(phi)
    J = np.empty(np.shape(phi) + (2, 2))
    J[..., 0, 0] = c
    J[..., 0, 1] = -z[..., 0] * s
    J[..., 1, 0] = s
    J[..., 1, 1] = z[..., 0] * c
    return J


def innovation(z, z_pred):
    """``z - z_pred`` with the bearing difference wrapped; (..., 2)."""
    nu = z - z_pred
    nu[..., 1] = wrap_angle(nu[..., 1])
    return nu
