"""Per-particle landmark EKFs: update, initialisation and the measurement likelihood.

For a particle at pose ``x`` and an observed landmark with mean ``mu`` and covariance ``S``::

    z_pred = h(x, mu)                          (range-bearing, models.observation)
    H      = dh/dmu                            (2 x 2)
    S_z    = H S H^T + observation_cov         innovation covariance
    K      = S H^T S_z^-1                      Kalman gain
    mu'    = mu + K (z - z_pred)               (bearing difference wrapped)
    S'     = S - K S_z K^T                     (= S - (HS)^T S_z^-1 (HS), symmetric by form)
    log p(z | x, mu, S) = log N(z - z_pred; 0, S_z)

A landmark seen for the first time is initialised from the inverse observation,
``mu = g(x, z)``, ``S = G R G^T`` with ``G = dg/dz``, and contributes no weight.

All functions are batched: poses ``(..., M, 3)``, and for ``J`` observations of one epoch the
gathered landmark state ``mu (M, J, 2)``, ``S (M, J, 2, 2)``, ``known (M, J)``.

The 2 x 2 algebra is written out element by element: on stacks of a few hundred tiny matrices
that is several times faster than ``matmul``, and this is the filter's hot path.
"""

import numpy as np

from .angles import wrap_angle
from .gaussian import LOG_2PI
from .models.observation import inverse_observation, inverse_observation_jacobian


def _innovation(x, z, mu, S, observation_cov):
    """Innovation, its covariance and ``H S`` for poses x (..., 1, 3) and landmarks (..., J, 2).

    Returns ``nu0, nu1`` and the elements ``a, b, c`` of ``S_z = [[a, b], [b, c]]`` and
    ``HS = [[p00, p01], [p10, p11]]``.
    """
    dx = mu[..., 0] - x[..., 0]
    dy = mu[..., 1] - x[..., 1]
    q = dx * dx + dy * dy
    r = np.sqrt(q)
    h00, h01 = dx / r, dy / r
    h10, h11 = -dy / q, dx / q
    s00, s01, s11 = S[..., 0, 0], S[..., 0, 1], S[..., 1, 1]
    p00 = h00 * s00 + h01 * s01
    p01 = h00 * s01 + h01 * s11
    p10 = h10 * s00 + h11 * s01
    p11 = h10 * s01 + h11 * s11
    R = observation_cov
    a = p00 * h00 + p01 * h01 + R[0, 0]
    b = p00 * h10 + p01 * h11 + R[0, 1]
    c = p10 * h10 + p11 * h11 + R[1, 1]
    nu0 = z[..., 0] - r
    nu1 = wrap_angle(z[..., 1] - (np.arctan2(dy, dx) - x[..., 2]))
    return nu0, nu1, a, b, c, (p00, p01, p10, p11)


def _log_density(nu0, nu1, a, b, c):
    det = a * c - b * b
    maha = (c * nu0 * nu0 - 2.0 * b * nu0 * nu1 + a * nu1 * nu1) / det
    return -0.5 * (maha + np.log(det)) - LOG_2PI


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
        nu0, nu1, a, b, c, _ = _innovation(x, z, mu, S, observation_cov)
        ll = _log_density(nu0, nu1, a, b, c)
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
    k = known[..., None]
    every = bool(np.all(known))  # the usual epoch: nothing new, no initial state to form
    if not every:
        mu_init = inverse_observation(x, z)
        G = inverse_observation_jacobian(x, z)
        S_init = G @ observation_cov @ np.swapaxes(G, -1, -2)
        # new landmarks are evaluated at their initial mean so that no garbage enters the
        # algebra
        mu = np.where(k, mu, mu_init)
        S = np.where(k[..., None], S, S_init)
    nu0, nu1, a, b, c, (p00, p01, p10, p11) = _innovation(x, z, mu, S, observation_cov)
    ll = _log_density(nu0, nu1, a, b, c)
    loglik = np.sum(ll if every else np.where(known, ll, 0.0), axis=-1)

    # K = (HS)^T S_z^-1, with S_z^-1 = [[c, -b], [-b, a]] / det
    det = a * c - b * b
    i00, i01, i11 = c / det, -b / det, a / det
    k00 = p00 * i00 + p10 * i01
    k01 = p00 * i01 + p10 * i11
    k10 = p01 * i00 + p11 * i01
    k11 = p01 * i01 + p11 * i11
    mu_new = np.empty_like(mu)
    mu_new[..., 0] = mu[..., 0] + k00 * nu0 + k01 * nu1
    mu_new[..., 1] = mu[..., 1] + k10 * nu0 + k11 * nu1
    # S' = S - K (HS)
    S_new = np.empty_like(S)
    S_new[..., 0, 0] = S[..., 0, 0] - (k00 * p00 + k01 * p10)
    S_new[..., 0, 1] = S_new[..., 1, 0] = S[..., 0, 1] - (k00 * p01 + k01 * p11)
    S_new[..., 1, 1] = S[..., 1, 1] - (k10 * p01 + k11 * p11)
    if not every:
        mu_new = np.where(k, mu_new, mu_init)
        S_new = np.where(k[..., None], S_new, S_init)
    return loglik, mu_new, S_new
