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

The 2 x 2 algebra is written out element by element in one compiled kernel per call
(:mod:`hybridslam.compiled`: a loop over particles and observations, the filter's hot path).
A new landmark's initial state is formed with numpy (it is rare: once per landmark and
particle).
"""

import math

import numba
import numpy as np

from .angles import wrap
from .compiled import ThreadedKernel, pairwise_sum
from .gaussian import LOG_2PI
from .models.observation import inverse_observation, inverse_observation_jacobian


@ThreadedKernel
def _landmark_ekfs(poses, z, mu, S, known, R, mu_init, S_init, loglik, mu_new, S_new):
    """For every hypothesis h, particle i and observation k: the log density of ``z[k]`` from
    ``poses[h, i]`` summed over the known landmarks into ``loglik[h, i]`` and, where ``mu_new``
    is not empty (one hypothesis), the EKF update (new landmarks: their initial state)."""
    n_hyp, m, _ = poses.shape
    j = known.shape[1]
    update = mu_new.shape[0] > 0
    # each particle's terms in its own row: the particles are independent (a threaded call
    # shares them out)
    ll = np.zeros(m * j)
    for h in range(n_hyp):
        for i in numba.prange(m):
            x0, x1, x2 = poses[h, i, 0], poses[h, i, 1], poses[h, i, 2]
            row = i * j
            for k in range(j):
                if not known[i, k]:
                    ll[row + k] = 0.0
                    if update:
                        for u in range(2):
                            mu_new[i, k, u] = mu_init[i, k, u]
                            for v in range(2):
                                S_new[i, k, u, v] = S_init[i, k, u, v]
                    continue
                # innovation, S_z = H S H^T + R = [[a, b], [b, c]] and HS = [[p00, p01], ...]
                dx = mu[i, k, 0] - x0
                dy = mu[i, k, 1] - x1
                q = dx * dx + dy * dy
                r = math.sqrt(q)
                h00, h01 = dx / r, dy / r
                h10, h11 = -dy / q, dx / q
                s00, s01, s11 = S[i, k, 0, 0], S[i, k, 0, 1], S[i, k, 1, 1]
                p00 = h00 * s00 + h01 * s01
                p01 = h00 * s01 + h01 * s11
                p10 = h10 * s00 + h11 * s01
                p11 = h10 * s01 + h11 * s11
                a = p00 * h00 + p01 * h01 + R[0, 0]
                b = p00 * h10 + p01 * h11 + R[0, 1]
                c = p10 * h10 + p11 * h11 + R[1, 1]
                nu0 = z[k, 0] - r
                nu1 = wrap(z[k, 1] - (math.atan2(dy, dx) - x2))
                det = a * c - b * b
                maha = (c * nu0 * nu0 - 2.0 * b * nu0 * nu1 + a * nu1 * nu1) / det
                ll[row + k] = -0.5 * (maha + math.log(det)) - LOG_2PI
                if not update:
                    continue
                # K = (HS)^T S_z^-1, with S_z^-1 = [[c, -b], [-b, a]] / det
                i00, i01, i11 = c / det, -b / det, a / det
                k00 = p00 * i00 + p10 * i01
                k01 = p00 * i01 + p10 * i11
                k10 = p01 * i00 + p11 * i01
                k11 = p01 * i01 + p11 * i11
                mu_new[i, k, 0] = mu[i, k, 0] + k00 * nu0 + k01 * nu1
                mu_new[i, k, 1] = mu[i, k, 1] + k10 * nu0 + k11 * nu1
                # S' = S - K (HS), symmetric by form
                S_new[i, k, 0, 0] = s00 - (k00 * p00 + k01 * p10)
                s01_new = s01 - (k00 * p01 + k01 * p11)
                S_new[i, k, 0, 1] = s01_new
                S_new[i, k, 1, 0] = s01_new
                S_new[i, k, 1, 1] = s11 - (k10 * p01 + k11 * p11)
            loglik[h, i] = pairwise_sum(ll, row, j)


def _f64(a):
    return np.ascontiguousarray(a, dtype=np.float64)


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
    poses = _f64(poses)
    lead = poses.shape[:-2]
    m = poses.shape[-2]
    out = np.empty(lead + (m,))
    none2, none4 = np.empty((0, 0, 2)), np.empty((0, 0, 2, 2))
    _landmark_ekfs(poses.size // 3 * len(z), poses.reshape((-1, m, 3)), _f64(z), _f64(mu), _f64(S),
                   np.ascontiguousarray(known, dtype=np.bool_), _f64(observation_cov),
                   none2, none4, out.reshape((-1, m)), none2, none4)
    return out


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
    poses, z, mu, S = _f64(poses), _f64(z), _f64(mu), _f64(S)
    known = np.ascontiguousarray(known, dtype=np.bool_)
    if known.all():  # the usual epoch: nothing new, no initial state to form
        mu_init, S_init = mu, S
    else:
        x = poses[:, None, :]
        mu_init = inverse_observation(x, z)
        G = inverse_observation_jacobian(x, z)
        S_init = _f64(G @ observation_cov @ np.swapaxes(G, -1, -2))
    loglik = np.empty((1, known.shape[0]))
    mu_new, S_new = np.empty_like(mu), np.empty_like(S)
    _landmark_ekfs(known.size, poses[None], z, mu, S, known, _f64(observation_cov), mu_init, S_init,
                   loglik, mu_new, S_new)
    return loglik[0], mu_new, S_new
