"""FastSLAM 1.0 and 2.0 over a :class:`~hybridslam.particles.ParticleSet`.

FastSLAM factors the SLAM posterior into a particle filter over robot paths and, per particle,
independent landmark EKFs (Montemerlo et al., AAAI 2002)::

    p(x_1:t, m | z_1:t, u_1:t) = p(x_1:t | z_1:t, u_1:t) prod_n p(m_n | x_1:t, z_1:t)

One observation epoch, per particle (all particles at once), in :meth:`FastSLAM.update_slots`:

1. snapshot the observed landmarks into an :class:`~hybridslam.fastslam.epoch.Epoch`;
2. the proposal's ``refine`` (FastSLAM 2.0 samples the refined pose here,
   :mod:`hybridslam.fastslam.proposal`);
3. the stages placed at ``proposal`` (e.g. PSO);
4. commit: landmark EKF update / initialisation at the current poses and
   ``w *= prod_j N(z_j; h(x_t, mu_j), H S_j H^T + R)`` over known landmarks;
5. the stages placed at ``weights`` (e.g. the GA);
6. the resampling policy (:class:`~hybridslam.resampling.ResamplingPolicy`);
7. the stages placed at ``after_resampling``;
8. close: a new motion prior starts at the sampled poses; log weights shifted to max 0.

Weights are logs throughout. Stages see an :class:`~hybridslam.fastslam.epoch.EpochContext`,
never the filter. Landmarks are addressed by slot; with known association a landmark id maps to
one slot for every particle (:class:`~hybridslam.fastslam.slots.SlotMap`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..angles import wrap_angle
from ..checks import check_finite_array, count_below
from ..errors import ConfigError, InputError
from ..particles import ParticleSet, distinct_count
from ..resampling import ResamplingPolicy, effective_sample_size
from .epoch import Epoch, EpochContext, EpochRecord
from .proposal import MotionProposal, make_proposal
from .slots import SlotMap

PLACEMENTS = ("proposal", "weights", "after_resampling")


@dataclass
class EpochReport:
    """What one observation epoch did to the particle set."""

    neff: float  # effective sample size after the weight update, before resampling
    resampled: bool
    ancestors: int  # distinct initial ancestors alive after the epoch
    record: EpochRecord  # what the stages did


class FastSLAM:
    """A Rao-Blackwellised particle filter for landmark SLAM (FastSLAM 1.0 or 2.0).

    Parameters
    ----------
    config : FilterConfig (its ``stages`` run at their placements)
    initial_pose : (3,) [m, m, rad]
    odometry_cov : (2, 2) [(m/s)^2, (rad/s)^2] assumed noise of the odometry ``[v, omega]``
    observation_cov : (2, 2) [m^2, rad^2] assumed noise of ``[range, bearing]``
    rng : numpy.random.Generator
    track_prior : keep each particle's motion prior over the epoch (also on when a stage
        ``needs_prior``)

    The initial belief is ``N(initial_pose, diag(config.initial_pose_std)^2)``: FastSLAM 1.0
    samples its particles from it (with ``rng``), FastSLAM 2.0 starts every particle's carried
    Gaussian there (a zero standard deviation: the pose is known exactly).
    """

    def __init__(self, config, initial_pose, odometry_cov, observation_cov,
                 rng: np.random.Generator, track_prior: bool = False):
        self.config = config
        self.rng = rng
        self.odometry_cov = np.asarray(odometry_cov, dtype=float)
        self.observation_cov = np.asarray(observation_cov, dtype=float)
        self.stages = {place: [s for s in config.stages if s.placement == place]
                       for place in PLACEMENTS}
        for stage in config.stages:  # a new run: no stage carries the last one's state
            if hasattr(stage, "start_run"):
                stage.start_run()
        track_prior = track_prior or any(s.needs_prior for s in config.stages)
        self.proposal = make_proposal(config.proposal, self.odometry_cov, track_prior)
        self.resampling = ResamplingPolicy(config.resampler, config.resample_policy,
                                           config.resample_threshold)
        self.particles = ParticleSet.at_pose(
            check_finite_array("FastSLAM", "initial_pose", initial_pose, (3,))[0],
            config.particles,
            pose_cov=np.zeros((3, 3)) if self.track_prior else None,
        )
        p0 = np.diag(np.square(np.asarray(config.initial_pose_std, dtype=float)))
        if np.any(p0):
            if isinstance(self.proposal, MotionProposal):
                # the particles are samples of the initial belief
                self.particles.poses = self.particles.poses + (
                    rng.standard_normal((config.particles, 3)) * np.sqrt(np.diag(p0)))
                self.particles.poses[:, 2] = wrap_angle(self.particles.poses[:, 2])
            else:
                self.particles.pose_covs = np.broadcast_to(p0, (config.particles, 3, 3)).copy()
        self.prior_mean = self.particles.poses.copy()
        # (B, M, 3, 3) per-step pose covariances of the last predicted block (FastSLAM 2.0)
        self.path_pose_covs = None
        self.slots = SlotMap()
        # unknown association (hybridslam.association.UnknownAssociation), made on first use
        self.associator = None
        self.resample_count = 0

    @property
    def track_prior(self) -> bool:
        return self.proposal.tracks_prior

    @property
    def slot_ids(self) -> np.ndarray:
        return self.slots.slot_ids

    def pose_covs(self):
        """The pose covariances (M, 3, 3) the particles carry (FastSLAM 2.0), else None."""
        return self.proposal.carried_pose_covs(self.particles)

    # --- prediction ------------------------------------------------------------------------
    def predict(self, odometry, dt, cov_scale=None):
        """Move every particle through ``B`` control steps.

        Parameters
        ----------
        odometry : (B, 2) [m/s, rad/s]; dt : (B,) [s], >= 0
        cov_scale : (B,) or None, a factor >= 1 on step k's odometry covariance (a bridged
            reading, :mod:`hybridslam.readings`): its noise is scaled by ``sqrt(cov_scale[k])``
            (FastSLAM 1.0) and its covariance growth by ``cov_scale[k]`` (FastSLAM 2.0)

        Returns
        -------
        (B, M, 3) the particles' poses after each step ((0, M, 3) for an empty block).

        Raises
        ------
        InputError
            a non-finite or mis-shaped input, naming it and its first bad row.
        """
        odometry = check_finite_array("FastSLAM.predict", "odometry", odometry, (2,))
        dt = check_finite_array("FastSLAM.predict", "dt", dt)
        if dt.shape[0] != odometry.shape[0]:
            raise InputError(f"FastSLAM.predict: odometry has {odometry.shape[0]} rows but dt "
                             f"{dt.shape[0]}")
        if count_below(dt, 0.0):
            raise InputError(f"FastSLAM.predict: dt must be >= 0 s, got {dt[dt < 0][0]!r}")
        if cov_scale is not None:
            cov_scale = check_finite_array("FastSLAM.predict", "cov_scale", cov_scale)
            if cov_scale.shape != dt.shape or np.any(cov_scale <= 0):
                raise InputError(f"FastSLAM.predict: cov_scale must be {dt.shape[0]} positive "
                                 f"factors, got shape {cov_scale.shape}")
        if odometry.shape[0] == 0:
            return np.zeros((0, self.particles.size, 3))
        path, self.prior_mean, covs = self.proposal.predict(
            self.particles, self.prior_mean, odometry, dt, self.rng, cov_scale)
        if covs is not None:
            self.path_pose_covs = covs
        return path

    # --- update ----------------------------------------------------------------------------
    def slots_for_ids(self, ids) -> np.ndarray:
        """Slots (J,) of landmark ids (J,), allocating slots (and capacity) for new ids."""
        out = self.slots.slots_for_ids(ids)
        self.particles.ensure_capacity(len(self.slots))
        return out

    def update(self, z, ids) -> EpochReport:
        """Process one observation epoch with known association.

        Parameters
        ----------
        z : (J, 2) ``[range, bearing]`` [m, rad]
        ids : (J,) landmark ids, each at most once in the epoch
        """
        z = check_finite_array("FastSLAM.update", "z", z, (2,))
        ids = np.asarray(ids).reshape(-1)
        if ids.shape[0] != z.shape[0] or not (ids.size == 0 or np.issubdtype(ids.dtype,
                                                                              np.integer)):
            raise InputError(f"FastSLAM.update: ids must be {z.shape[0]} integers (one per row "
                             f"of z), got {ids.dtype} shape {ids.shape}")
        id_list = ids.tolist()  # a handful of ids: Python's set beats numpy's unique here
        if id_list and min(id_list) < 0:  # first: splitting cannot help hidden ids
            raise ConfigError(
                "observations with unknown association (id -1) need association=unknown"
            )
        if len(set(id_list)) != len(id_list):
            raise ConfigError("an epoch must observe each landmark id at most once; split it")
        slots = np.repeat(self.slots_for_ids(ids)[None], self.particles.size, axis=0)
        return self.update_slots(z, slots)

    def update_unknown(self, z) -> EpochReport:
        """Process one scan with unknown association: every particle associates on its own
        (:mod:`hybridslam.association`, options from ``config.association_options``)."""
        if self.associator is None:
            from ..association import UnknownAssociation, association_options

            self.associator = UnknownAssociation(
                association_options(self.config.association_options)
            )
        z = check_finite_array("FastSLAM.update_unknown", "z", z, (2,))
        scan = self.associator.associate(self.particles, z, self.observation_cov,
                                         self.pose_covs())
        report = self.update_slots(z, scan.slots, used=scan.used,
                                   association_log_weight=scan.log_weight)
        self.associator.remember(scan, self.particles)
        return report

    def update_slots(self, z, slots, used=None, association_log_weight=None) -> EpochReport:
        """Process one epoch whose observation j is landmark slot ``slots[m, j]`` of particle m
        (the steps of the module docstring).

        ``used`` (M, J) bool masks the observations a particle ignores (their slot is arbitrary);
        ``association_log_weight`` (M,) is added with the likelihood (see
        :func:`~hybridslam.fastslam.epoch.commit`).
        """
        p = self.particles
        mu, S, known = p.gather(slots)
        epoch = Epoch(
            z=z,
            slots=np.array(slots),
            mu=mu,
            S=S,
            known=known if used is None else known & used,
            prior_mean=self.prior_mean,
            prior_cov=p.pose_covs if p.pose_covs is not None else np.zeros((p.size, 3, 3)),
            log_weights_before=p.log_weights.copy(),
            used=None if used is None else np.array(used, dtype=bool),
            association_log_weight=association_log_weight,
        )
        ctx = EpochContext(p, epoch, self.rng, self.observation_cov)
        self.proposal.refine(ctx)
        for stage in self.stages["proposal"]:
            stage(ctx)
        ctx.commit()
        for stage in self.stages["weights"]:
            stage(ctx)
        neff = effective_sample_size(ctx.particles.log_weights)
        idx = self.resampling(ctx.particles.log_weights, self.rng, neff)
        if idx is not None:
            ctx.resample(idx)
            self.prior_mean = self.prior_mean[idx]
            self.resample_count += 1
        self.particles = ctx.particles
        for stage in self.stages["after_resampling"]:
            stage(ctx)
        self._close_epoch()
        return EpochReport(
            neff=float(neff),
            resampled=idx is not None,
            ancestors=distinct_count(self.particles.ancestors),
            record=ctx.record,
        )

    def _close_epoch(self):
        # the sampled pose is now exact: a new motion prior starts from it
        p = self.particles
        if self.track_prior:
            self.prior_mean = p.poses.copy()
            p.pose_covs = np.zeros_like(p.pose_covs)
        # keep weights near zero in the log domain (only their differences matter)
        p.log_weights = p.log_weights - p.log_weights.max()
