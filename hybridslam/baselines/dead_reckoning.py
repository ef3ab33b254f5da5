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
:mod:`hybridslam.association` (one hypothesis, no pruning), else placed as a new one. The pose
error at placement (``e_k``) sits in both the landmark and the current pose (``e = Phi e_k +
w``, ``Phi = I + [-(y - y_k), x - x_k, 0]^T e3^T``, ``W = P - Phi P_k Phi^T`` the odometry's
since), so the innovation covariance keeps the cross terms (:func:`innovation_covariance`)::

    S = A P_k A^T + Hx W Hx^T + Hm Gz R Gz^T Hm^T + R,      A = Hx Phi + Hm Gx

Adding ``Hx P Hx^T`` to the landmark's whole covariance instead counts ``e_k`` twice, as if
independent: the gate then widens with the unbounded ``P`` even for a landmark seen again a
step after it was placed, where the pose error cancels (``A = 0``).
"""

from __future__ import annotations

import time

import numpy as np

from ..association import greedy_assign
from ..gating import pair_terms
from ..gaussian import sandwich
from ..models.motion import motion_jacobians, propagate_block
from ..models.observation import (
    inverse_observation,
    inverse_observation_jacobian,
    observation_jacobians,
    predict_observation,
)
from ..readings import episode_cov_scale
from .common import OnlineBaseline, associating_setup, scan_bounds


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
    mean, Gx, sensor_part = _placement(pose, z, observation_cov)
    return mean, Gx @ pose_cov @ Gx.T + sensor_part


def _placement(pose, z, observation_cov):
    """The landmark (2,), its pose Jacobian ``Gx`` (2, 3) and the sensor's part of its
    covariance ``Gz R Gz^T`` (2, 2)."""
    phi = pose[2] + z[1]
    Gx = np.array([[1.0, 0.0, -z[0] * np.sin(phi)], [0.0, 1.0, z[0] * np.cos(phi)]])
    Gz = inverse_observation_jacobian(pose, z)
    return inverse_observation(pose, z), Gx, Gz @ observation_cov @ Gz.T


def innovation_covariance(pose, pose_cov, means, anchors, anchor_covs, Gxs, sensor_parts,
                          observation_cov):
    """Predicted observations (N, 2) and innovation covariances ``S`` (N, 2, 2) of placed
    landmarks seen from ``pose`` (3,) with covariance ``pose_cov`` (3, 3), keeping the pose
    error they share (module docstring).

    Parameters
    ----------
    means : (N, 2) [m]; anchors, anchor_covs : (N, 3), (N, 3, 3) the pose and its covariance
        each landmark was placed from; Gxs : (N, 2, 3); sensor_parts : (N, 2, 2) ``Gz R Gz^T``
    observation_cov : (2, 2) [m^2, rad^2]
    """
    n = means.shape[0]
    x = np.broadcast_to(pose, (n, 3))
    z_pred = predict_observation(x, means)
    Hx, Hm = observation_jacobians(x, means)
    Phi = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    Phi[:, 0, 2] = -(pose[1] - anchors[:, 1])
    Phi[:, 1, 2] = pose[0] - anchors[:, 0]
    A = Hx @ Phi + Hm @ Gxs
    W = pose_cov - sandwich(Phi, anchor_covs)  # the odometry's error since the placement
    S = sandwich(A, anchor_covs) + sandwich(Hx, W) + sandwich(Hm, sensor_parts)
    return z_pred, S + observation_cov


class OnlineDeadReckoning(OnlineBaseline):
    """Dead reckoning driven block by block (:class:`~.common.OnlineBaseline`): the pose and
    its covariance follow :func:`dead_reckoning` from the last block's end; a scan places the
    landmarks it sees for the first time from the pose of its step (any step advanced so far).

    Parameters: as :class:`~.ekf_slam.OnlineEKFSLAM`.
    """

    kind = "dead_reckoning"

    def __init__(self, spec, initial_pose, odometry_cov, observation_cov, where="variant"):
        super().__init__(spec, initial_pose, odometry_cov, observation_cov, where)
        self._poses: list[np.ndarray] = []
        self._pose_covs: list[np.ndarray] = []
        self._joined = (np.zeros((0, 3)), np.zeros((0, 3, 3)))
        self.means: list[np.ndarray] = []
        self.covs: list[np.ndarray] = []
        self.ids: list[int] = []
        # per landmark, what the association needs: the placement's pose, covariance, Gx and
        # sensor part (innovation_covariance)
        self._anchors: list[tuple] = []
        self._slot_of_id: dict[int, int] = {}

    def _advance(self, odometry, dt, cov_scale):
        if self._poses:
            x0, cov0 = self._poses[-1][-1], self._pose_covs[-1][-1]
        else:
            x0, cov0 = self.initial_pose, self.initial_cov
        poses, covs = dead_reckoning(x0, odometry, dt, self.odometry_cov, cov0, cov_scale)
        self._poses.append(poses)
        self._pose_covs.append(covs)

    def _path(self):
        if len(self._poses) > 1 or (self._poses and len(self._joined[0]) != len(self._poses[0])):
            self._joined = (np.concatenate(self._poses), np.concatenate(self._pose_covs))
            self._poses, self._pose_covs = [self._joined[0]], [self._joined[1]]
        return self._joined

    def _place(self, pose, pose_cov, z, key):
        mean, Gx, sensor_part = _placement(pose, z, self.observation_cov)
        self.means.append(mean)
        self.covs.append(Gx @ pose_cov @ Gx.T + sensor_part)
        self.ids.append(key)
        # copies: a view would keep the whole joined path of that moment alive
        self._anchors.append((pose.copy(), pose_cov.copy(), Gx, sensor_part))

    def _observe(self, step, z, ids, rows):
        poses, pose_covs = self._path()
        pose, pose_cov = poses[step], pose_covs[step]
        if not self.unknown:
            for j, lid in enumerate(ids.tolist()):
                if lid not in self._slot_of_id:
                    self._slot_of_id[lid] = len(self.means)
                    self._place(pose, pose_cov, z[j], lid)
            return
        options, n = self.options, len(self.means)
        d2 = np.empty((1, len(z), n))
        ll = np.empty_like(d2)
        if n:
            anchors, anchor_covs, Gxs, sensor_parts = (
                np.asarray(a) for a in zip(*self._anchors, strict=True))
            z_pred, S = innovation_covariance(pose, pose_cov, np.asarray(self.means), anchors,
                                              anchor_covs, Gxs, sensor_parts,
                                              self.observation_cov)
            c = np.ascontiguousarray
            pair_terms(c(z, dtype=float), c(z_pred[None]), c(S[None]),
                       c(np.log(np.linalg.det(S))[None]), np.ones((1, n), bool), d2, ll)
        assigned = greedy_assign(ll, d2 <= options.gate_d2)[0]
        least = d2[0].min(axis=1) if n else np.full(len(z), np.inf)
        new = (assigned < 0) & (least > options.new_landmark_d2)
        slots = assigned.copy()
        for j in np.flatnonzero(new):
            slots[j] = len(self.means)
            self._place(pose, pose_cov, z[j], int(slots[j]))
        used = slots >= 0
        self.tracker.records.append((np.where(used, slots, 0)[None], used[None], new[None],
                                     np.zeros(1, dtype=np.int64)))

    def pose_estimate(self) -> np.ndarray:
        """(3,) [m, m, rad] the pose after the last step advanced."""
        return (self._poses[-1][-1] if self._poses else self.initial_pose).copy()

    def map_estimate(self):
        """``ids (L,), mean (L, 2) [m], cov (L, 2, 2) [m^2]`` of the placed landmarks."""
        n = len(self.means)
        return (np.asarray(self.ids, dtype=np.int64), np.asarray(self.means).reshape(n, 2),
                np.asarray(self.covs).reshape(n, 2, 2))


def run_dead_reckoning(episode, spec, seed: int = 0):
    """``kind: dead_reckoning`` -> :class:`~hybridslam.result.RunResult` (see module doc): the
    whole path in one block (the closed form has no loop over steps), then every scan."""
    t_start = time.perf_counter()
    associating_setup(spec, episode)  # the episode's ids against the variant's association
    dr = OnlineDeadReckoning(spec, episode.initial_pose, episode.odometry_cov,
                             episode.observation_cov)
    dr.advance(episode.odometry, episode.control_dt, episode_cov_scale(episode))
    z = np.stack([episode.obs_range, episode.obs_bearing], axis=1)
    for k, lo, hi in scan_bounds(episode.obs_step):
        dr.observe(k, z[lo:hi], episode.obs_id[lo:hi])
    return dr.finish(time.perf_counter() - t_start, episode.obs_true_id, seed)
