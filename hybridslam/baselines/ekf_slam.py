"""Full-covariance EKF-SLAM (Smith, Self and Cheeseman 1990; Probabilistic Robotics table 10.1).

The state is the pose and every mapped landmark, ``x = [x, y, theta, m1x, m1y, ...]`` (3 + 2L),
with one joint covariance ``P``. Per control block (the steps between two scans)::

    pose  <- motion model without noise               (hybridslam.models.motion)
    P_xx  <- G P_xx G^T + c V odometry_cov V^T, per step (closed form, baselines.dead_reckoning;
             c the factor of a bridged step, 1 elsewhere; P_xx starts at
             diag(initial_pose_std)^2)
    P_xm  <- Phi P_xm,  Phi = G_B ... G_1              (the map does not move)

Per observation, in scan order::

    nu = z - h(x, m)           (bearing wrapped);  H = [H_x 0 .. H_m .. 0]  (2 x n, sparse)
    S  = H P H^T + observation_cov;  K = P H^T S^-1
    x <- x + K nu  (heading wrapped);  P <- P - K S K^T  (symmetrised)

A new landmark is appended at ``g(x, z)`` with ``P_mm = Gx P_xx Gx^T + Gz R Gz^T`` and
``P_m,. = Gx P_x,.``. With unknown association each scan is matched at once against the whole
map by :mod:`hybridslam.association`'s gate, greedy one-to-one rule and new-landmark threshold
(nearest neighbour by likelihood, with ``S`` the full innovation covariance above); landmarks
are never pruned.

filterpy's ``ExtendedKalmanFilter`` is the test oracle of the update (its ``residual`` callable
takes the wrapped innovation) but not the implementation: its state size is fixed at
construction (``dim_x`` and the identity it keeps), its ``predict`` is ``F P F^T + Q`` over the
whole state, O(n^3) per control step where only the pose rows change, and its Joseph-form update
multiplies dense n x n matrices where ``H`` has five non-zero columns (docs/baselines.md).
"""

from __future__ import annotations

import time

import numpy as np

from ..angles import wrap_angle
from ..association import greedy_assign
from ..gaussian import inv2, log_gaussian_2d, mahalanobis2_2d, sandwich
from ..models.motion import propagate_block
from ..models.observation import (
    innovation,
    inverse_observation,
    inverse_observation_jacobian,
    observation_jacobians,
    predict_observation,
)
from ..readings import episode_cov_scale
from .common import OnlineBaseline, associating_setup, scan_bounds
from .dead_reckoning import motion_covariance_path


# --- the EKF's math as pure functions -------------------------------------------------------
def ekf_predict(x, P, odometry, dt, odometry_cov, cov_scale=None):
    """Move the pose through ``B`` steps. Returns ``x, P`` after the block and the pose path
    ``(B, 3)`` with its covariances ``(B, 3, 3)``. ``x`` (n,), ``P`` (n, n) are not changed;
    ``cov_scale`` (B,) or None is a factor on each step's ``odometry_cov``."""
    x, P = x.copy(), P.copy()
    path = propagate_block(x[None, :3], odometry, dt)[:, 0]
    before = np.vstack([x[None, :3], path[:-1]])
    covs, U = motion_covariance_path(before, odometry, dt, odometry_cov, P[:3, :3], cov_scale)
    phi = np.eye(3)
    phi[:, 2] += U[-1]
    x[:3] = path[-1]
    P[:3, 3:] = phi @ P[:3, 3:]  # P_xm <- Phi P_xm
    P[3:, :3] = P[:3, 3:].T
    P[:3, :3] = covs[-1]
    return x, P, path, covs


def observation_model(x, slot):
    """``h(x)`` (2,) and the five non-zero columns of ``H``: ``(cols (5,), H (2, 5))``."""
    i = 3 + 2 * slot
    m = x[i : i + 2]
    Hx, Hm = observation_jacobians(x[:3], m)
    cols = np.array([0, 1, 2, i, i + 1])
    return predict_observation(x[:3], m), cols, np.hstack([Hx, Hm])


def ekf_update(x, P, z, slot, observation_cov):
    """One range-bearing update of landmark ``slot``. Returns ``x, P, nu (2,), S (2, 2)``."""
    z_pred, cols, H = observation_model(x, slot)
    PHt = P[:, cols] @ H.T  # (n, 2)
    S = H @ PHt[cols] + observation_cov  # S = H P H^T + R
    K = PHt @ inv2(S)  # K = P H^T S^-1
    nu = innovation(np.asarray(z, dtype=float), z_pred)
    x = x + K @ nu
    x[2] = wrap_angle(x[2])
    P = P - K @ S @ K.T  # P = P - K S K^T
    return x, 0.5 * (P + P.T), nu, S


def ekf_augment(x, P, z, observation_cov):
    """Append the landmark that ``z`` (2,) implies. Returns the grown ``x (n+2,), P``."""
    z = np.asarray(z, dtype=float)
    pose = x[:3]
    phi = pose[2] + z[1]
    Gx = np.array([[1.0, 0.0, -z[0] * np.sin(phi)], [0.0, 1.0, z[0] * np.cos(phi)]])
    Gz = inverse_observation_jacobian(pose, z)
    n = x.shape[0]
    x_new = np.concatenate([x, inverse_observation(pose, z)])
    P_new = np.zeros((n + 2, n + 2))
    P_new[:n, :n] = P
    cross = Gx @ P[:3, :]  # P_m,. = Gx P_x,.
    P_new[n:, :n] = cross
    P_new[:n, n:] = cross.T
    P_new[n:, n:] = Gx @ P[:3, :3] @ Gx.T + Gz @ observation_cov @ Gz.T
    return x_new, P_new


def ekf_compatibility(x, P, z, observation_cov):
    """Squared Mahalanobis distances and log likelihoods ``(1, J, L)`` of every observation
    (J, 2) against every mapped landmark, with the full innovation covariance."""
    n_lm = (x.shape[0] - 3) // 2
    j = len(z)
    if n_lm == 0:
        return np.full((1, j, 0), np.inf), np.full((1, j, 0), -np.inf)
    m = x[3:].reshape(n_lm, 2)
    z_pred = predict_observation(x[None, :3], m)  # (L, 2)
    Hx, Hm = observation_jacobians(x[None, :3], m)  # (L, 2, 3), (L, 2, 2)
    P_xm = P[:3, 3:].reshape(3, n_lm, 2).transpose(1, 0, 2)  # (L, 3, 2)
    idx = 3 + 2 * np.arange(n_lm)
    P_mm = np.stack([P[idx, idx], P[idx, idx + 1], P[idx + 1, idx], P[idx + 1, idx + 1]], -1)
    P_mm = P_mm.reshape(n_lm, 2, 2)
    HxPxmHm = Hx @ P_xm @ np.swapaxes(Hm, 1, 2)
    S = (sandwich(Hx, P[:3, :3]) + HxPxmHm + np.swapaxes(HxPxmHm, 1, 2)
         + sandwich(Hm, P_mm) + observation_cov)
    nu = innovation(np.asarray(z, dtype=float)[:, None, :], z_pred[None])  # (J, L, 2)
    return mahalanobis2_2d(nu, S)[None], log_gaussian_2d(nu, S)[None]


# --- the estimator, one block at a time ----------------------------------------------------
class OnlineEKFSLAM(OnlineBaseline):
    """EKF-SLAM driven block by block (:class:`~.common.OnlineBaseline`): in closed loop one
    control step at a time, in :func:`run_ekf_slam` one block between two scans at a time.

    Parameters
    ----------
    spec : the variant mapping (``kind: ekf_slam``)
    initial_pose : (3,) [m, m, rad]
    odometry_cov, observation_cov : (2, 2) nominal covariances; the variant's keys apply on top
    """

    kind = "ekf_slam"

    def __init__(self, spec, initial_pose, odometry_cov, observation_cov, where="variant"):
        super().__init__(spec, initial_pose, odometry_cov, observation_cov, where)
        self.x = self.initial_pose.copy()
        self.P = self.initial_cov.copy()  # the initial belief (variant key initial_pose_std)
        self.slot_ids: list[int] = []
        self._slot_of_id: dict[int, int] = {}
        self._means: list[np.ndarray] = []
        self._covs: list[np.ndarray] = []

    def _advance(self, odometry, dt, cov_scale):
        self.x, self.P, path, pcov = ekf_predict(self.x, self.P, odometry, dt,
                                                 self.odometry_cov, cov_scale)
        self._means.append(path)
        self._covs.append(pcov)

    def _observe(self, step, z, ids, rows):
        x, P, obs_cov = self.x, self.P, self.observation_cov
        if self.unknown:
            options = self.options
            d2, ll = ekf_compatibility(x, P, z, obs_cov)
            assigned = greedy_assign(ll, d2 <= options.gate_d2)[0]
            least = d2[0].min(axis=1) if d2.shape[2] else np.full(len(z), np.inf)
            new = (assigned < 0) & (least > options.new_landmark_d2)
            slots = assigned.copy()
            for j in range(len(z)):
                if assigned[j] >= 0:
                    x, P, _, _ = ekf_update(x, P, z[j], assigned[j], obs_cov)
                elif new[j]:
                    slots[j] = len(self.slot_ids)
                    self.slot_ids.append(int(slots[j]))
                    x, P = ekf_augment(x, P, z[j], obs_cov)
            used = slots >= 0
            self.tracker.records.append((np.where(used, slots, 0)[None], used[None], new[None],
                                         np.zeros(1, dtype=np.int64)))
        else:
            for j, lid in enumerate(ids.tolist()):
                if lid in self._slot_of_id:
                    x, P, _, _ = ekf_update(x, P, z[j], self._slot_of_id[lid], obs_cov)
                else:
                    self._slot_of_id[lid] = len(self.slot_ids)
                    self.slot_ids.append(lid)
                    x, P = ekf_augment(x, P, z[j], obs_cov)
        self.x, self.P = x, P
        if self._means:  # the scan's step is the block's last: its pose is the updated one
            self._means[-1][-1] = x[:3]
            self._covs[-1][-1] = P[:3, :3]

    def pose_estimate(self) -> np.ndarray:
        """(3,) [m, m, rad] the current pose."""
        return self.x[:3].copy()

    def map_estimate(self):
        """``ids (L,), mean (L, 2) [m], cov (L, 2, 2) [m^2]`` of the mapped landmarks (slot
        numbers as ids with unknown association)."""
        n_lm = len(self.slot_ids)
        idx = 3 + 2 * np.arange(n_lm)
        P = self.P
        cov = np.stack([P[idx, idx], P[idx, idx + 1], P[idx + 1, idx], P[idx + 1, idx + 1]], -1)
        return (np.asarray(self.slot_ids, dtype=np.int64), self.x[3:].reshape(n_lm, 2).copy(),
                cov.reshape(n_lm, 2, 2))

    def _path(self):
        self._extras["state_dim"] = int(self.x.shape[0])
        if not self._means:
            return np.zeros((0, 3)), np.zeros((0, 3, 3))
        return np.concatenate(self._means), np.concatenate(self._covs)


# --- the runner -----------------------------------------------------------------------------
def run_ekf_slam(episode, spec, seed: int = 0):
    """``kind: ekf_slam`` -> :class:`~hybridslam.result.RunResult` (see the module doc): one
    :class:`OnlineEKFSLAM` block between two scans at a time."""
    t_start = time.perf_counter()
    associating_setup(spec, episode)  # the episode's ids against the variant's association
    ekf = OnlineEKFSLAM(spec, episode.initial_pose, episode.odometry_cov,
                        episode.observation_cov)
    z_all = np.stack([episode.obs_range, episode.obs_bearing], axis=1)
    scale = episode_cov_scale(episode)  # bridged odometry steps, or None
    nxt = 0

    def advance(stop):
        nonlocal nxt
        if stop > nxt:
            ekf.advance(episode.odometry[nxt:stop], episode.control_dt[nxt:stop],
                        None if scale is None else scale[nxt:stop])
            nxt = stop

    for k, lo, hi in scan_bounds(episode.obs_step):
        advance(k + 1)
        ekf.observe(k, z_all[lo:hi], episode.obs_id[lo:hi])
    advance(episode.n_steps)
    return ekf.finish(time.perf_counter() - t_start, episode.obs_true_id, seed)
