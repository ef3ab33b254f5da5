"""A plain vectorised numpy FastSLAM 1.0, written only as the yardstick of ``bench_reference.py``.

Not part of the library and not a second implementation to maintain: it is the simplest honest
FastSLAM 1.0 one would write in an afternoon, vectorised over particles and nothing cleverer:

- a Python loop over control steps; each step samples ``[v, omega] + e``, ``e ~ N(0, Q)`` for
  every particle and moves it with the midpoint unicycle model (the project's motion model);
- known association: landmark ``id`` is column ``id`` of dense ``(M, N)`` maps;
- at each observation step, the observed landmarks' EKFs of all particles at once
  (``H``, ``S_z = H S H^T + R``, ``K = S H^T S_z^-1``), new landmarks initialised by the inverse
  observation, the log weight incremented by ``log N(nu; 0, S_z)`` of the known ones;
- systematic resampling when ``ESS < 0.75 M``;
- a weighted mean pose (circular mean heading) after every control step.

Repeated ids at one step are processed as consecutive epochs, like the project's runner.
"""

from __future__ import annotations

import numpy as np


def wrap(a):
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def reference_fastslam1(episode, m: int, rng: np.random.Generator, threshold: float = 0.75):
    """Run FastSLAM 1.0 with ``m`` particles; returns the (K, 3) weighted mean poses."""
    Q, R = episode.odometry_cov, episode.observation_cov
    LQ = np.linalg.cholesky(Q)
    n_lm = int(episode.obs_id.max()) + 1
    x = np.tile(np.asarray(episode.initial_pose, float), (m, 1))
    lw = np.zeros(m)
    mu, S, known = np.zeros((m, n_lm, 2)), np.zeros((m, n_lm, 2, 2)), np.zeros((m, n_lm), bool)
    z_all = np.stack([episode.obs_range, episode.obs_bearing], axis=1)
    steps = episode.obs_step
    est = np.empty((episode.n_steps, 3))
    rows = np.arange(m)[:, None]
    w = np.full(m, 1.0 / m)
    bounds = np.flatnonzero(np.diff(steps)) + 1
    groups = np.split(np.arange(len(steps)), bounds)
    at_step = dict(zip(steps[np.r_[0, bounds]].tolist(), groups, strict=True))
    for k in range(episode.n_steps):
        u = episode.odometry[k] + rng.standard_normal((m, 2)) @ LQ.T
        dt = episode.control_dt[k]
        th = x[:, 2] + 0.5 * u[:, 1] * dt
        x[:, 0] += u[:, 0] * dt * np.cos(th)
        x[:, 1] += u[:, 0] * dt * np.sin(th)
        x[:, 2] = wrap(x[:, 2] + u[:, 1] * dt)
        pending = at_step.get(k, ())
        while len(pending):  # one epoch per distinct id
            _, first = np.unique(episode.obs_id[pending], return_index=True)
            ep, pending = pending[first], np.delete(pending, first)
            ids, z = episode.obs_id[ep], z_all[ep]
            kn = known[:, ids]  # (M, J)
            # initialise the new ones
            phi = x[:, None, 2] + z[:, 1]
            c, s = np.cos(phi), np.sin(phi)
            G = np.stack([np.stack([c, -z[:, 0] * s], -1), np.stack([s, z[:, 0] * c], -1)], -2)
            mu0 = np.stack([x[:, None, 0] + z[:, 0] * c, x[:, None, 1] + z[:, 0] * s], -1)
            S0 = G @ R @ np.swapaxes(G, -1, -2)
            # EKF update of the known ones (evaluated at the initial state where unknown)
            m_j = np.where(kn[..., None], mu[:, ids], mu0)
            S_j = np.where(kn[..., None, None], S[:, ids], S0)
            d = m_j - x[:, None, :2]
            q = np.sum(d * d, -1)
            r = np.sqrt(q)
            H = np.stack([np.stack([d[..., 0] / r, d[..., 1] / r], -1),
                          np.stack([-d[..., 1] / q, d[..., 0] / q], -1)], -2)
            nu = np.stack([z[:, 0] - r, wrap(z[:, 1] - np.arctan2(d[..., 1], d[..., 0])
                                             + x[:, None, 2])], -1)
            HS = H @ S_j
            Sz = HS @ np.swapaxes(H, -1, -2) + R
            det = Sz[..., 0, 0] * Sz[..., 1, 1] - Sz[..., 0, 1] * Sz[..., 1, 0]
            adj = np.stack([np.stack([Sz[..., 1, 1], -Sz[..., 0, 1]], -1),
                            np.stack([-Sz[..., 1, 0], Sz[..., 0, 0]], -1)], -2)
            Szi = adj / det[..., None, None]
            K = np.swapaxes(HS, -1, -2) @ Szi
            maha = np.sum(nu * (Szi @ nu[..., None])[..., 0], -1)
            ll = -0.5 * maha - 0.5 * np.log(det) - np.log(2.0 * np.pi)
            lw += np.sum(np.where(kn, ll, 0.0), axis=1)
            mu[rows, ids] = np.where(kn[..., None], m_j + (K @ nu[..., None])[..., 0], mu0)
            S[rows, ids] = np.where(kn[..., None, None], S_j - K @ HS, S0)
            known[:, ids] = True
            w = np.exp(lw - lw.max())
            w /= w.sum()
            if 1.0 / np.sum(w * w) < threshold * m:
                idx = np.searchsorted(np.cumsum(w), (rng.random() + np.arange(m)) / m)
                idx = np.minimum(idx, m - 1)
                x, mu, S, known, lw = x[idx], mu[idx], S[idx], known[idx], np.zeros(m)
                w = np.full(m, 1.0 / m)
        est[k, :2] = w @ x[:, :2]
        est[k, 2] = np.arctan2(w @ np.sin(x[:, 2]), w @ np.cos(x[:, 2]))
    return est
