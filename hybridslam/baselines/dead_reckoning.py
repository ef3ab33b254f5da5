"""Dead reckoning: integrate the odometry, propagate its covariance, place landmarks once.

The pose follows the filters' motion model without noise (:mod:`hybridslam.models.motion`);
its covariance follows the same model linearised along that path::

    P_k = G_k P_k-1 G_k^T + c_k V_k odometry_cov V_k^T,     P_-1 = diag(initial_pose_std)^2

so that NEES is defined (``c_k`` the variance factor of a bridged step, 1 elsewhere:
:func:`hybridslam.readings.episode_cov_scale`; ``initial_pose_std`` a variant key, default
:data:`hybridslam.config.INITIAL_POSE_STD`). Each ``G_k = I + u_k e3^T`` (only the heading
column differs from the identity, and ``u_k`` has no heading component), hence products of them are
``I + (sum u) e3^T`` and the recursion has a closed form in cumulative sums
(:func:`motion_covariance_path`), exact and free of a Python loop over steps.

The map: every landmark is placed once, from its first sighting, at the inverse observation
``g(x_k, z)`` with covariance ``Gx P_k Gx^T + Gz observation_cov Gz^T``, and never updated.
With unknown association an observation is matched to a placed landmark by the rules of
:mod:`hybridslam.association` (one hypothesis, no pruning), else placed as a new one.
"""

from __future__ import annotations

import time

import numpy as np

from ..association import (
    UnknownAssociation,
    compatibility,
    greedy_assign,
)
from ..gaussian import sandwich
from ..models.motion import motion_jacobians, propagate_block
from ..models.observation import inverse_observation, inverse_observation_jacobian
from ..readings import episode_cov_scale
from .common import (
    associating_setup,
    baseline_result,
    initial_pose_cov,
    scan_bounds,
)


def motion_covariance_path(before, odometry, dt, odometry_cov, initial_cov=None, cov_scale=None):
    """Covariances of the linearised motion model along a path, in closed form.

    Parameters
    ----------
    before : (K, 3) [m, m, rad] the pose before each step (the linearisation points)
    odometry : (K, 2) [m/s, rad/s]; dt : (K,) [s]
    odometry_cov : (2, 2) [(m/s)^2, (rad/s)^2]
    initial_cov : (3, 3) or None (zero), the covariance before step 0
    cov_scale : (K,) or None, a factor on step k's ``odometry_cov``

    Returns
    -------
    P : (K, 3, 3) covariance after each step; U : (K, 3) with ``G_k ... G_0 = I + U_k e3^T``.
    """
    G, V = motion_jacobians(before, odometry[:, 0], odometry[:, 1], dt)
    A = sandwich(V, np.asarray(odometry_cov, dtype=float))  # (K, 3, 3) noise entering at k
    if cov_scale is not None:
        A = A * np.asarray(cov_scale, dtype=float)[:, None, None]
    u = G[:, :, 2].copy()
    u[:, 2] = 0.0
    U = np.cumsum(u, axis=0)
    # P_k = sum_i (I + d e3^T) A_i (I + d e3^T)^T with d = U_k - U_i, expanded into sums
    a3, a33 = A[:, :, 2], A[:, 2, 2]
    outer = U[:, :, None] * U[:, None, :]
    cross = U[:, :, None] * np.cumsum(a3, axis=0)[:, None, :] - np.cumsum(
        U[:, :, None] * a3[:, None, :], axis=0
    )
    c_a33u = np.cumsum(a33[:, None] * U, axis=0)
    P = (
        np.cumsum(A, axis=0)
        + cross
        + np.swapaxes(cross, 1, 2)
        + np.cumsum(a33, axis=0)[:, None, None] * outer
        - U[:, :, None] * c_a33u[:, None, :]
        - c_a33u[:, :, None] * U[:, None, :]
        + np.cumsum(a33[:, None, None] * outer, axis=0)
    )
    if initial_cov is not None:
        phi = np.broadcast_to(np.eye(3), P.shape).copy()
        phi[:, :, 2] += U
        P = P + sandwich(phi, np.asarray(initial_cov, dtype=float))
    return 0.5 * (P + np.swapaxes(P, 1, 2)), U


def dead_reckoning(initial_pose, odometry, dt, odometry_cov, initial_cov=None, cov_scale=None):
    """Integrated odometry and its covariance.

    Parameters
    ----------
    initial_pose : (3,) [m, m, rad]; odometry : (K, 2) [m/s, rad/s]; dt : (K,) [s]
    odometry_cov : (2, 2); initial_cov : (3, 3) or None (zero)
    cov_scale : (K,) or None, a factor on step k's ``odometry_cov``

    Returns
    -------
    poses : (K, 3) [m, m, rad]; covs : (K, 3, 3)
    """
    x0 = np.asarray(initial_pose, dtype=float)
    odometry = np.asarray(odometry, dtype=float).reshape(-1, 2)
    dt = np.asarray(dt, dtype=float).reshape(-1)
    path = propagate_block(x0[None], odometry, dt)[:, 0]
    before = np.vstack([x0[None], path[:-1]])
    covs, _ = motion_covariance_path(before, odometry, dt, odometry_cov, initial_cov, cov_scale)
    return path, covs


def place_landmark(pose, pose_cov, z, observation_cov):
    """The landmark (2,) [m] and covariance (2, 2) that observation ``z`` (2,) implies from a
    pose (3,) with covariance (3, 3)."""
    mean = inverse_observation(pose, z)
    phi = pose[2] + z[1]
    Gx = np.array([[1.0, 0.0, -z[0] * np.sin(phi)], [0.0, 1.0, z[0] * np.cos(phi)]])
    Gz = inverse_observation_jacobian(pose, z)
    return mean, Gx @ pose_cov @ Gx.T + Gz @ observation_cov @ Gz.T


def run_dead_reckoning(episode, spec, seed: int = 0):
    """``kind: dead_reckoning`` -> :class:`~hybridslam.result.RunResult` (see module doc)."""
    t_start = time.perf_counter()
    spec, odo_cov, obs_cov, unknown, options = associating_setup(spec, episode)
    t0 = time.perf_counter()
    poses, covs = dead_reckoning(episode.initial_pose, episode.odometry, episode.control_dt,
                                 odo_cov, initial_pose_cov(spec), episode_cov_scale(episode))
    z = np.stack([episode.obs_range, episode.obs_bearing], axis=1)
    means, lm_covs, ids = [], [], []
    slot_of_id: dict[int, int] = {}
    tracker = UnknownAssociation(options)
    scan_rows, epoch_step = [], []
    for k, lo, hi in scan_bounds(episode.obs_step):
        epoch_step.append(k)
        if not unknown:
            for row in range(lo, hi):
                lid = int(episode.obs_id[row])
                if lid not in slot_of_id:
                    slot_of_id[lid] = len(means)
                    mean, cov = place_landmark(poses[k], covs[k], z[row], obs_cov)
                    means.append(mean)
                    lm_covs.append(cov)
                    ids.append(lid)
            continue
        zs = z[lo:hi]
        n = len(means)
        mu = np.asarray(means).reshape(1, n, 2)
        S = np.asarray(lm_covs).reshape(1, n, 2, 2)
        d2, ll = compatibility(poses[k][None], zs, mu, S, np.ones((1, n), bool), obs_cov,
                               covs[k][None])
        assigned = greedy_assign(ll, d2 <= options.gate_d2)[0]
        least = d2[0].min(axis=1) if n else np.full(len(zs), np.inf)
        new = (assigned < 0) & (least > options.new_landmark_d2)
        slots = assigned.copy()
        for j in np.flatnonzero(new):
            slots[j] = len(means)
            mean, cov = place_landmark(poses[k], covs[k], zs[j], obs_cov)
            means.append(mean)
            lm_covs.append(cov)
            ids.append(slots[j])
        used = slots >= 0
        tracker.records.append((np.where(used, slots, 0)[None], used[None], new[None],
                                np.zeros(1, dtype=np.int64)))
        scan_rows.append(np.arange(lo, hi))
    wall = time.perf_counter() - t0
    extras = {}
    if unknown:
        extras["ids_are_slots"] = True
        if episode.obs_true_id is not None:
            extras.update(tracker.statistics(0, scan_rows, episode.obs_true_id,
                                             np.ones(len(means), dtype=bool)))
    return baseline_result(
        spec.get("name", "dead_reckoning"), seed, poses, covs, epoch_step, ids, means, lm_covs,
        wall, time.perf_counter() - t_start, extras,
    )

