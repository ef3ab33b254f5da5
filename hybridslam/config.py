"""Typed options of the filters, checked on construction.

The Hydra app builds these from ``conf/variant/*.yaml``; library users build them directly.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import ConfigError
from .resampling import RESAMPLERS

PROPOSALS = ("fastslam1", "fastslam2")
RESAMPLE_POLICIES = ("ess", "always", "never")
MAP_ESTIMATES = ("weighted", "best")
ASSOCIATIONS = ("known", "unknown")


def _choice(name, value, choices):
    if value not in choices:
        raise ConfigError(f"{name}={value!r} is not one of {', '.join(choices)}")


def as_cov2(name, value):
    """A (2, 2) covariance from a (2,2) array, or from ``[std_a, std_b]`` standard deviations."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{name} must be a (2, 2) covariance or two standard deviations, "
                          f"got {value!r}") from err
    if arr.shape == (2,):
        if not np.all(arr > 0) or not np.all(np.isfinite(arr)):
            # squaring would turn a negative standard deviation into a valid variance
            raise ConfigError(f"{name}: standard deviations must be positive and finite, "
                              f"got {value!r}")
        arr = np.diag(arr**2)
    if arr.shape == (2, 2) and not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be finite, got {value!r}")
    if arr.shape != (2, 2) or not np.allclose(arr, arr.T) or np.any(np.linalg.eigvalsh(arr) <= 0):
        raise ConfigError(
            f"{name} must be a symmetric positive definite (2, 2) covariance or two positive "
            f"standard deviations, got {value!r}"
        )
    return arr


@dataclass
class FilterConfig:
    """Options of a particle-filter SLAM run.

    Attributes
    ----------
    name : label written into results
    proposal : ``fastslam1`` (motion-model proposal) or ``fastslam2`` (proposal refined by the
        observed landmarks)
    particles : M
    resampler : ``multinomial``, ``stratified``, ``systematic`` or ``residual``
    resample_policy : ``ess`` (when ESS < ``resample_threshold`` * M), ``always`` or ``never``
    resample_threshold : fraction of M, in (0, 1]
    map_estimate : ``weighted`` over particles, or the ``best`` particle's map
    odometry_cov : (2, 2) [(m/s)^2, (rad/s)^2] or None to take the episode's
    observation_cov : (2, 2) [m^2, rad^2] or None to take the episode's
    odometry_cov_scale, observation_cov_scale : inflation factors applied to either source
    association : ``known`` (from ``obs_id``) or ``unknown``
    stages : soft-computing stages (GA, PSO) in pipeline order; see :mod:`hybridslam.soft`
    record_weights : record every epoch's log weights before and after each stage into the
        run's ``extras["weights"]`` (see :func:`hybridslam.soft.weights_record_arrays`)
    """

    name: str = "fastslam1"
    proposal: str = "fastslam1"
    particles: int = 100
    resampler: str = "systematic"
    resample_policy: str = "ess"
    resample_threshold: float = 0.75
    map_estimate: str = "weighted"
    odometry_cov: np.ndarray | None = None
    observation_cov: np.ndarray | None = None
    odometry_cov_scale: float = 1.0
    observation_cov_scale: float = 1.0
    association: str = "known"
    association_options: dict = field(default_factory=dict)
    stages: list = field(default_factory=list)
    record_weights: bool = False

    def __post_init__(self):
        _choice("proposal", self.proposal, PROPOSALS)
        _choice("resampler", self.resampler, tuple(RESAMPLERS))
        _choice("resample_policy", self.resample_policy, RESAMPLE_POLICIES)
        _choice("map_estimate", self.map_estimate, MAP_ESTIMATES)
        _choice("association", self.association, ASSOCIATIONS)
        if int(self.particles) != self.particles or self.particles < 1:
            raise ConfigError(f"particles must be a positive integer, got {self.particles!r}")
        self.particles = int(self.particles)
        if not 0.0 < float(self.resample_threshold) <= 1.0:
            raise ConfigError(
                f"resample_threshold must lie in (0, 1], got {self.resample_threshold!r}"
            )
        for name in ("odometry_cov_scale", "observation_cov_scale"):
            if not float(getattr(self, name)) > 0:
                raise ConfigError(f"{name} must be positive, got {getattr(self, name)!r}")
        for name in ("odometry_cov", "observation_cov"):
            if getattr(self, name) is not None:
                setattr(self, name, as_cov2(name, getattr(self, name)))
