"""The pose proposals of FastSLAM: one object, chosen once from ``FilterConfig.proposal``.

``fastslam1`` -> :class:`MotionProposal` (FastSLAM 1.0)
    x_t ~ p(x_t | x_t-1, u_t), sampled every control step in :meth:`predict`; nothing happens
    at an epoch. With ``track_prior`` (a stage asks) the motion prior ``N(prior_mean, P)`` of
    the epoch is carried along the noiseless path
    (:func:`~hybridslam.models.motion.block_pose_cov`).

``fastslam2`` -> :class:`RefinedProposal` (Montemerlo et al., IJCAI 2003; Probabilistic
Robotics table 13.3)
    between epochs the pose is carried as a Gaussian ``N(x_bar, P)``, propagated with the
    linearised motion model; at an epoch (:meth:`RefinedProposal.refine`) the Gaussian is
    refined by each observed known landmark in turn (an EKF update of the pose with innovation
    covariance ``H_m S H_m^T + R``), the pose is sampled from the refined proposal ``q``, and::

        w *= p(x_t | x_t-1, u_t) / q(x_t)        (the likelihood enters through the commit)

    as in Bailey and Nieto's toolbox (``sample_proposal``). The refinement and the sampling are
    one compiled kernel (:mod:`hybridslam.fastslam.refined`), the covariance growth another
    (:func:`~hybridslam.models.motion.grow_pose_covs`).

A proposal has ``predict(particles, prior_mean, odometry, dt, rng, cov_scale=None) -> (path,
prior_mean, path_covs)`` (``cov_scale`` (B,): a factor on each step's odometry covariance),
``refine(ctx)``, ``tracks_prior`` and ``carried_pose_covs(particles)`` (the pose covariances the
estimate and the association add, None for FastSLAM 1.0).
"""

from __future__ import annotations

import numpy as np

from ..models.motion import block_pose_cov, grow_pose_covs, propagate, propagate_block
from ..normals import standard_normal
from .refined import refine_and_sample


class MotionProposal:
    """FastSLAM 1.0: the motion model is the proposal (see the module docstring)."""

    def __init__(self, odometry_cov, track_prior: bool = False):
        self.odometry_cov = np.asarray(odometry_cov, dtype=float)
        self._chol = np.linalg.cholesky(self.odometry_cov)
        self.tracks_prior = bool(track_prior)

    def predict(self, p, prior_mean, odometry, dt, rng, cov_scale=None):
        """Sample ``B`` steps (B, 2), (B,) for every particle; (B, M, 3) path."""
        path = propagate(p.poses, odometry, dt, self.odometry_cov, rng, self._chol, cov_scale)
        if self.tracks_prior:
            prior_path = propagate_block(prior_mean, odometry, dt)
            p.pose_covs = block_pose_cov(
                prior_mean, prior_path, odometry, dt, self.odometry_cov, p.pose_covs, cov_scale
            )
            prior_mean = prior_path[-1].copy()
        p.poses = path[-1].copy()
        return path, prior_mean, None

    def refine(self, ctx) -> None:
        """Nothing at an epoch: the pose was sampled by :meth:`predict`."""

    def carried_pose_covs(self, p):
        return None


class RefinedProposal:
    """FastSLAM 2.0: the proposal refined by the observed landmarks (module docstring)."""

    tracks_prior = True

    def __init__(self, odometry_cov):
        self.odometry_cov = np.asarray(odometry_cov, dtype=float)

    def predict(self, p, prior_mean, odometry, dt, rng, cov_scale=None):
        """Propagate the Gaussians' means and covariances through ``B`` steps; returns the
        (B, M, 3) mean path, the prior mean and the (B, M, 3, 3) covariances per step."""
        path = propagate_block(p.poses, odometry, dt)
        # P_k = G P_k-1 G^T + V odometry_cov V^T, linearised along the mean path
        covs = grow_pose_covs(p.poses, path, odometry, dt, self.odometry_cov, p.pose_covs,
                              cov_scale)
        p.pose_covs = covs[-1].copy()
        p.poses = path[-1].copy()
        return path, p.poses, covs

    def carried_pose_covs(self, p):
        return p.pose_covs

    def refine(self, ctx) -> None:
        """Sample every particle's pose from its refined Gaussian and add
        ``log p(x) - log q(x)`` (M,) to its log weight."""
        p = ctx.particles
        p.log_weights = p.log_weights + self._sample(ctx)

    def _sample(self, ctx) -> np.ndarray:
        # one compiled pass over the particles (hybridslam.fastslam.refined); the normals are
        # drawn here, (M, 3, 1) as before, so the generator is consumed as it was
        p, epoch = ctx.particles, ctx.epoch
        normals = standard_normal(ctx.rng, (p.size, 3, 1))[..., 0]
        x, log_w = refine_and_sample(p.poses, p.pose_covs, epoch.z, epoch.mu, epoch.S,
                                     epoch.known, ctx.observation_cov, normals,
                                     epoch.prior_mean, epoch.prior_cov)
        p.poses = x
        return log_w


def _motion(odometry_cov, track_prior):
    return MotionProposal(odometry_cov, track_prior)


def _refined(odometry_cov, track_prior):
    return RefinedProposal(odometry_cov)


# ``FilterConfig.proposal`` -> a factory ``(odometry_cov, track_prior) -> proposal``
PROPOSALS = {"fastslam1": _motion, "fastslam2": _refined}


def make_proposal(name: str, odometry_cov, track_prior: bool = False):
    """The proposal object a config names (checked by :class:`~hybridslam.config.FilterConfig`)."""
    return PROPOSALS[name](odometry_cov, track_prior)
