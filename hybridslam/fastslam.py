"""FastSLAM 1.0 and 2.0 over a :class:`~hybridslam.particles.ParticleSet`.

FastSLAM factors the SLAM posterior into a particle filter over robot paths and, per particle,
independent landmark EKFs (Montemerlo et al., AAAI 2002)::

    p(x_1:t, m | z_1:t, u_1:t) = p(x_1:t | z_1:t, u_1:t) prod_n p(m_n | x_1:t, z_1:t)

One observation epoch, per particle (all particles at once):

FastSLAM 1.0 (proposal = motion model)
    x_t ~ p(x_t | x_t-1, u_t)                    sampled every control step (``predict``)
    w  *= prod_j N(z_j; h(x_t, mu_j), H S_j H^T + R)  over known landmarks
    landmark EKF update / initialisation          (:mod:`hybridslam.landmarks`)

FastSLAM 2.0 (Montemerlo et al., IJCAI 2003; Probabilistic Robotics table 13.3)
    between epochs the pose is carried as a Gaussian ``N(x_bar, P)``, propagated with the
    linearised motion model; at an epoch the Gaussian is refined by each observed known
    landmark in turn (an EKF update of the pose with innovation covariance ``H_m S H_m^T + R``),
    the pose is sampled from the refined proposal ``q``, and::

        w *= p(z | x_t, m) p(x_t | x_t-1, u_t) / q(x_t)

    as in Bailey and Nieto's toolbox (``sample_proposal``).

Weights are logs throughout. Resampling happens after the update when the policy says so.
Landmarks are addressed by slot; with known association a landmark id maps to one slot for
every particle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .angles import wrap_angle
from .config import FilterConfig
from .errors import ConfigError
from .gaussian import inv2, log_gaussian, sandwich
from .landmarks import ekf_update
from .models.motion import block_pose_cov, motion_jacobians, propagate, propagate_block
from .models.observation import innovation, observation_jacobians, predict_observation
from .particles import ParticleSet
from .resampling import effective_sample_size, get_resampler

# a floor on pose covariances so that a Cholesky factor exists after zero-length steps
_POSE_JITTER = 1e-12 * np.eye(3)


@dataclass
class EpochReport:
    """What one observation epoch did to the particle set."""

    neff: float  # effective sample size after the weight update, before resampling
    resampled: bool
    ancestors: int  # distinct initial ancestors alive after the epoch


@dataclass
class Epoch:
    """One epoch's observations and the observed landmarks' state *before* the update.

    Stages that move poses (GA, PSO) rescore and recommit from this snapshot, so a particle's
    path and map never disagree.
    """

    z: np.ndarray  # (J, 2)
    slots: np.ndarray  # (M, J)
    mu: np.ndarray  # (M, J, 2)
    S: np.ndarray  # (M, J, 2, 2)
    known: np.ndarray  # (M, J)
    prior_mean: np.ndarray  # (M, 3) motion-prior mean of x_t given x_t-1, u_t
    prior_cov: np.ndarray  # (M, 3, 3)
    log_weights_before: np.ndarray  # (M,) weights entering the epoch
    # set on the copy the resampled stages receive when this epoch resampled
    resampled: bool = False
    # unknown association: (M, J) which observations update (or start) a landmark, None = all;
    # ``known`` is already False where not used
    used: np.ndarray | None = None
    # unknown association: (M,) log weight of the new and ignored observations
    association_log_weight: np.ndarray | None = None

    def take(self, idx) -> Epoch:
        return Epoch(
            self.z,
            self.slots[idx],
            self.mu[idx],
            self.S[idx],
            self.known[idx],
            self.prior_mean[idx],
            self.prior_cov[idx],
            self.log_weights_before[idx],
            used=None if self.used is None else self.used[idx],
            association_log_weight=(
                None if self.association_log_weight is None else self.association_log_weight[idx]
            ),
        )


class FastSLAM:
    """A Rao-Blackwellised particle filter for landmark SLAM (FastSLAM 1.0 or 2.0).

    Parameters
    ----------
    config : FilterConfig
    initial_pose : (3,) [m, m, rad]
    odometry_cov : (2, 2) [(m/s)^2, (rad/s)^2] assumed noise of the odometry ``[v, omega]``
    observation_cov : (2, 2) [m^2, rad^2] assumed noise of ``[range, bearing]``
    rng : numpy.random.Generator
    track_prior : keep each particle's motion prior over the epoch (needed by corrected moves)
    """

    def __init__(
        self,
        config: FilterConfig,
        initial_pose,
        odometry_cov,
        observation_cov,
        rng: np.random.Generator,
        track_prior: bool = False,
    ):
        self.config = config
        self.rng = rng
        self.odometry_cov = np.asarray(odometry_cov, dtype=float)
        self.observation_cov = np.asarray(observation_cov, dtype=float)
        self._odometry_chol = np.linalg.cholesky(self.odometry_cov)
        self._resample = get_resampler(config.resampler)
        self.track_prior = track_prior or config.proposal == "fastslam2"
        self.particles = ParticleSet.at_pose(
            initial_pose,
            config.particles,
            pose_cov=np.zeros((3, 3)) if self.track_prior else None,
        )
        self.prior_mean = self.particles.poses.copy()
        # (B, M, 3, 3) per-step pose covariances of the last predicted block (FastSLAM 2.0)
        self.path_pose_covs = None
        self.slot_of_id: dict[int, int] = {}
        self.slot_ids = np.zeros(0, dtype=np.int64)
        # unknown association (hybridslam.association.UnknownAssociation), made on first use
        self.associator = None
        self.resample_count = 0
        # per-run records of stages (weights before/after a stage, acceptance rates, ...)
        self.extras: dict = {"record_weights": True} if config.record_weights else {}
        # stages by position in the pipeline; each is a callable(filter, epoch) -> None
        self.proposal_stages: list = []
        self.weight_stages: list = []
        self.resampled_stages: list = []

    # --- prediction ------------------------------------------------------------------------
    def predict(self, odometry, dt):
        """Move every particle through ``B`` control steps.

        Parameters
        ----------
        odometry : (B, 2) [m/s, rad/s]; dt : (B,) [s]

        Returns
        -------
        (B, M, 3) the particles' poses after each step.
        """
        odometry = np.asarray(odometry, dtype=float).reshape(-1, 2)
        dt = np.asarray(dt, dtype=float).reshape(-1)
        p = self.particles
        if self.config.proposal == "fastslam2":
            path = propagate_block(p.poses, odometry, dt)
            self.path_pose_covs = self._grow_pose_covs(p.poses, path, odometry, dt)
            p.poses = path[-1].copy()
            self.prior_mean = p.poses
            return path
        path = propagate(p.poses, odometry, dt, self.odometry_cov, self.rng, self._odometry_chol)
        if self.track_prior:
            prior_path = propagate_block(self.prior_mean, odometry, dt)
            p.pose_covs = block_pose_cov(
                self.prior_mean, prior_path, odometry, dt, self.odometry_cov, p.pose_covs
            )
            self.prior_mean = prior_path[-1].copy()
        p.poses = path[-1].copy()
        return path

    def _grow_pose_covs(self, start, path, odometry, dt):
        # P_k = G P_k-1 G^T + V odometry_cov V^T, linearised along the mean path
        P = self.particles.pose_covs
        before = np.concatenate([start[None], path[:-1]], axis=0)
        stack = np.empty((odometry.shape[0],) + P.shape)
        for b in range(odometry.shape[0]):
            G, V = motion_jacobians(before[b], odometry[b, 0], odometry[b, 1], dt[b])
            P = sandwich(G, P) + sandwich(V, self.odometry_cov)
            stack[b] = P
        self.particles.pose_covs = P
        return stack

    # --- landmark slots --------------------------------------------------------------------
    def slots_for_ids(self, ids) -> np.ndarray:
        """Slots (J,) of landmark ids (J,), allocating slots for ids never seen."""
        out = np.empty(len(ids), dtype=np.int64)
        for j, lid in enumerate(np.asarray(ids).tolist()):
            slot = self.slot_of_id.get(lid)
            if slot is None:
                slot = len(self.slot_of_id)
                self.slot_of_id[lid] = slot
                self.slot_ids = np.append(self.slot_ids, lid)
            out[j] = slot
        self.particles.ensure_capacity(len(self.slot_of_id))
        return out

    # --- update ----------------------------------------------------------------------------
    def update(self, z, ids) -> EpochReport:
        """Process one observation epoch with known association.

        Parameters
        ----------
        z : (J, 2) ``[range, bearing]`` [m, rad]
        ids : (J,) landmark ids, each at most once in the epoch
        """
        z = np.asarray(z, dtype=float).reshape(-1, 2)
        ids = np.asarray(ids)
        if len(np.unique(ids)) != len(ids):
            raise ConfigError("an epoch must observe each landmark id at most once; split it")
        if np.any(ids < 0):
            raise ConfigError(
                "observations with unknown association (id -1) need association=unknown"
            )
        slots = np.broadcast_to(self.slots_for_ids(ids), (self.particles.size, len(ids)))
        return self.update_slots(z, slots)

    def update_unknown(self, z) -> EpochReport:
        """Process one scan with unknown association: every particle associates on its own
        (:mod:`hybridslam.association`, options from ``config.association_options``)."""
        if self.associator is None:
            from .association import UnknownAssociation, association_options

            self.associator = UnknownAssociation(
                association_options(self.config.association_options)
            )
        return self.associator.update(self, np.asarray(z, dtype=float).reshape(-1, 2))

    def update_slots(self, z, slots, used=None, association_log_weight=None) -> EpochReport:
        """Process one epoch whose observation j is landmark slot ``slots[m, j]`` of particle m.

        ``used`` (M, J) bool masks the observations a particle ignores (their slot is arbitrary);
        ``association_log_weight`` (M,) is added with the likelihood (see :meth:`commit`).
        """
        p = self.particles
        rows = np.arange(p.size)[:, None]
        known = p.known[rows, slots]
        epoch = Epoch(
            z=z,
            slots=np.array(slots),
            mu=p.means[rows, slots],
            S=p.covs[rows, slots],
            known=known if used is None else known & used,
            prior_mean=self.prior_mean,
            prior_cov=p.pose_covs if p.pose_covs is not None else np.zeros((p.size, 3, 3)),
            log_weights_before=p.log_weights.copy(),
            used=None if used is None else np.array(used, dtype=bool),
            association_log_weight=association_log_weight,
        )
        if self.config.proposal == "fastslam2":
            p.log_weights = p.log_weights + self._sample_refined_proposal(epoch)
        for stage in self.proposal_stages:
            stage(self, epoch)
        self.commit(epoch)
        for stage in self.weight_stages:
            stage(self, epoch)
        neff = effective_sample_size(p.log_weights)
        policy = self.config.resample_policy
        resampled = policy == "always" or (
            policy == "ess" and neff < self.config.resample_threshold * p.size
        )
        if resampled:
            idx = self._resample(p.log_weights, self.rng)
            self.particles = p.take(idx)
            self.prior_mean = self.prior_mean[idx]
            epoch = epoch.take(idx)
            epoch.resampled = True
            self.resample_count += 1
        for stage in self.resampled_stages:
            stage(self, epoch)
        self._close_epoch()
        return EpochReport(
            neff=float(neff),
            resampled=bool(resampled),
            ancestors=int(np.unique(self.particles.ancestors).size),
        )

    def commit(self, epoch: Epoch, mask=None, extra_log_weight=None, reweight=True) -> None:
        """Update the observed landmarks of the particles in ``mask`` from the epoch's snapshot
        at their current poses and, with ``reweight``, add the measurement log likelihood (and
        ``extra_log_weight``, and the epoch's ``association_log_weight``) to their log weights.

        Called once by :meth:`update`; again by a stage for the particles it moved, after it
        set their weights to what they should be before this epoch's likelihood (typically
        ``epoch.log_weights_before``). ``reweight=False`` serves moves that keep the weight
        (a Metropolis-Hastings move after resampling).
        """
        p = self.particles
        sel = slice(None) if mask is None else np.flatnonzero(mask)
        loglik, mu, S = ekf_update(
            p.poses[sel], epoch.z, epoch.mu[sel], epoch.S[sel], epoch.known[sel],
            self.observation_cov,
        )
        rows = np.arange(p.size)[sel][:, None]
        slots = epoch.slots[sel]
        if epoch.used is None:
            p.means[rows, slots] = mu
            p.covs[rows, slots] = S
            p.known[rows, slots] = True
        else:
            # ignored observations share arbitrary slots: write only the used ones
            r, c = np.nonzero(epoch.used[sel])
            target = (rows[r, 0], slots[r, c])
            p.means[target] = mu[r, c]
            p.covs[target] = S[r, c]
            p.known[target] = True
        if not reweight:
            return
        p.log_weights[sel] = p.log_weights[sel] + loglik
        if epoch.association_log_weight is not None:
            p.log_weights[sel] = p.log_weights[sel] + epoch.association_log_weight[sel]
        if extra_log_weight is not None:
            p.log_weights[sel] = p.log_weights[sel] + extra_log_weight

    def _close_epoch(self):
        # the sampled pose is now exact: a new motion prior starts from it
        p = self.particles
        if self.track_prior:
            self.prior_mean = p.poses.copy()
            p.pose_covs = np.zeros_like(p.pose_covs)
        # keep weights near zero in the log domain (only their differences matter)
        p.log_weights = p.log_weights - np.max(p.log_weights)

    def _sample_refined_proposal(self, epoch: Epoch) -> np.ndarray:
        """FastSLAM 2.0: refine ``N(x_bar, P)`` by each known observed landmark, sample, and
        return ``log p(x) - log q(x)`` (M,) (the likelihood enters through :meth:`commit`)."""
        p = self.particles
        mean = p.poses.copy()
        P = p.pose_covs.copy()
        R = self.observation_cov
        for j in range(epoch.z.shape[0]):
            k = epoch.known[:, j]
            if not k.any():
                continue
            mu, S = epoch.mu[:, j], epoch.S[:, j]
            z_pred = predict_observation(mean, mu)
            Hx, Hm = observation_jacobians(mean, mu)
            # pose EKF update with the landmark's uncertainty folded into the noise
            noise = sandwich(Hm, S) + R
            S_z = sandwich(Hx, P) + noise
            K = P @ np.swapaxes(Hx, -1, -2) @ inv2(S_z)  # (M, 3, 2)
            nu = innovation(epoch.z[j], z_pred)
            new_mean = mean + (K @ nu[:, :, None])[..., 0]
            new_mean[:, 2] = wrap_angle(new_mean[:, 2])
            I_KH = np.eye(3) - K @ Hx
            new_P = sandwich(I_KH, P) + sandwich(K, noise)
            mean = np.where(k[:, None], new_mean, mean)
            P = np.where(k[:, None, None], new_P, P)
        chol = np.linalg.cholesky(P + _POSE_JITTER)
        x = mean + (chol @ self.rng.standard_normal((p.size, 3, 1)))[..., 0]
        x[:, 2] = wrap_angle(x[:, 2])
        d_prior = x - epoch.prior_mean
        d_prior[:, 2] = wrap_angle(d_prior[:, 2])
        d_prop = x - mean
        d_prop[:, 2] = wrap_angle(d_prop[:, 2])
        log_prior = log_gaussian(d_prior, 0.0, epoch.prior_cov + _POSE_JITTER)
        log_prop = log_gaussian(d_prop, 0.0, P + _POSE_JITTER)
        p.poses = x
        return log_prior - log_prop
