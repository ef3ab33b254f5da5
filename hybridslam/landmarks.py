"""Per-particle landmark EKFs: update, initialisation and the measurement likelihood.

For a particle at pose ``x`` and an observed landmark with mean ``mu`` and covariance ``S``::

    z_pred = h(x, mu)                          (range-bearing, models.observation)
    H      = dh/dmu                            (2 x 2)
    S_z    = H S H^T + observation_cov         innovation covariance
    K      = S H^T S_z^-1                      Kalman gain
    mu'    = mu + K (z - z_pred)               (bearing difference wrapped)
    S'     = (I - K H) S (I - K H)^T + K R K^T (Joseph form: stays symmetric positive)
    log p(z | x, mu, S) = log N(z - z_pred; 0, S_z)

A landmark seen for the first time is initialised from the inverse observation,
``mu = g(x, z)``, ``S = G R G^T`` with ``G = dg/dz``, and contributes no weight.

All functions are batched: poses ``(..., M, 3)``, and for ``J`` observations of one epoch the
gathered landmark state ``mu (M, J, 2)``, ``S (M, J, 2, 2)``, ``known (M, J)``.
"""

import numpy as np

from .gaussian import inv2, log_gaussian_2d, sandwich
from .models.observation import (
    innovation,
    inverse_observation,
    inverse_observation_jacobian,
    observation_jacobians,
    predict_observation,
)


def measurement_loglik(poses, z, mu, S, known, observation_cov):
    """Sum over known observed landmarks of ``log N(z; h(x, mu), H S H^T + R)``.

    Parameters
    ----------
    poses : (..., M, 3) one or many pose hypotheses per particle (a GA population or a swarm)
    z : (J, 2) observations [m, rad]
    mu, S, known : (M, J, 2), (M, J, 2, 2), (M, J) the particles' landmark state before update
    observation_cov : (2, 2)

    Returns
    -------
    (..., M) log likelihood; 0 for particles that know none of the observed landmarks.
    """
    x = poses[..., :, None, :]  # (..., M, 1, 3)
    # unknown slots hold arbitrary means (possibly at the pose itself): masked below
    with np.errstate(divide="ignore", invalid="ignore"):
        z_pred = predict_observation(x, mu)
        _, H = observation_jacobians(x, mu)
        S_z = sandwich(H, S) + observation_cov
        ll = log_gaussian_2d(innovation(z, z_pred), S_z)
    return np.sum(np.where(known, ll, 0.0), axis=-1)


def ekf_update(poses, z, mu, S, known, observation_cov):
    """Update (known) or initialise (new) the observed landmarks of every particle.

    Parameters
    ----------
    poses : (M, 3); z : (J, 2); mu, S, known : (M, J, 2), (M, J, 2, 2), (M, J)

    Returns
    -------
    loglik : (M,) log likelihood of the known observations (before their update)
    mu_new, S_new : (M, J, 2), (M, J, 2, 2)
    """
    x = poses[:, None, :]
    mu_init = inverse_observation(x, z)
    k = known[..., None]
    # new landmarks are evaluated at their initial mean so that no garbage enters the algebra
    mu = np.where(k, mu, mu_init)
    z_pred = predict_observation(x, mu)
    _, H = observation_jacobians(x, mu)
    S_z = sandwich(H, S) + observation_cov
    nu = innovation(z, z_pred)
    loglik = np.sum(np.where(known, log_gaussian_2d(nu, S_z), 0.0), axis=-1)

    K = S @ np.swapaxes(H, -1, -2) @ inv2(S_z)  # (M, J, 2, 2)
    mu_upd = mu + (K @ nu[..., None])[..., 0]
    I_KH = np.eye(2) - K @ H
    S_upd = sandwich(I_KH, S) + sandwich(K, np.broadcast_to(observation_cov, S.shape))

    G = inverse_observation_jacobian(x, z)
    S_init = sandwich(G, np.broadcast_to(observation_cov, G.shape))

    mu_new = np.where(k, mu_upd, mu_init)
    S_new = np.where(k[..., None], S_upd, S_init)
    return loglik, mu_new, S_new
