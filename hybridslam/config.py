"""Typed options of the particle filters, checked on construction.

The Hydra app builds these from ``conf/variant/*.yaml`` (:meth:`FilterConfig.from_mapping`);
library users build them directly. ``stages`` may hold stage mappings (built and checked here,
see :mod:`hybridslam.soft`) or stage objects.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from .checks import check_choice, check_int, check_keys, check_number
from .errors import ConfigError
from .fastslam.proposal import PROPOSALS
from .noise import as_cov2
from .resampling import RESAMPLE_POLICIES, RESAMPLERS

MAP_ESTIMATES = ("weighted", "best")
ASSOCIATIONS = ("known", "unknown")
# keys a variant file may carry for other layers (the app's bookkeeping, a baseline's own kind)
IGNORED_KEYS = {"kind", "description"}

__all__ = ["ASSOCIATIONS", "FilterConfig", "INITIAL_POSE_STD", "MAP_ESTIMATES", "as_cov2",
           "check_initial_pose_std"]

#: [m, m, rad] the default standard deviations of every estimator's initial pose belief: small
#: against any map (1 mm, 1 mrad: a heading prior much looser lets a SLAM solution turn as a
#: whole), large enough that the first pose covariances have full rank, so that the NEES of
#: the first steps measures the estimate, not a zero covariance (docs/metrics.md)
INITIAL_POSE_STD = (0.001, 0.001, 0.001)


def check_initial_pose_std(owner: str, value) -> tuple:
    """Three finite standard deviations ``[x, y, theta]`` >= 0 [m, m, rad] (at most the
    episode's position and angle bounds), as a tuple of floats."""
    from .episode import MAX_ANGLE, MAX_COORD

    key = f"{owner}.initial_pose_std" if owner else "initial_pose_std"
    try:
        std = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{key} must be three standard deviations [m, m, rad], got "
                          f"{value!r}") from err
    if (std.shape != (3,) or not np.all(np.isfinite(std)) or np.any(std < 0)
            or np.any(std[:2] > MAX_COORD) or std[2] > MAX_ANGLE):
        raise ConfigError(f"{key} must be three finite standard deviations >= 0 [m, m, rad] "
                          f"(at most {MAX_COORD:g} m, {MAX_ANGLE:g} rad), got {value!r}")
    return tuple(float(x) for x in std)


@dataclass
class FilterConfig:
    """Options of a particle-filter SLAM run.

    Attributes
    ----------
    name : label written into results
    proposal : ``fastslam1`` (motion-model proposal) or ``fastslam2`` (proposal refined by the
        observed landmarks); see :mod:`hybridslam.fastslam.proposal`
    particles : M
    resampler : ``multinomial``, ``stratified``, ``systematic`` or ``residual``
    resample_policy : ``ess`` (when ESS < ``resample_threshold`` * M), ``always`` or ``never``
    resample_threshold : fraction of M, in (0, 1]
    map_estimate : ``weighted`` over particles, or the ``best`` particle's map
    odometry_cov : (2, 2) [(m/s)^2, (rad/s)^2] or None to take the episode's
    observation_cov : (2, 2) [m^2, rad^2] or None to take the episode's
    odometry_cov_scale, observation_cov_scale : inflation factors applied to either source
        (:func:`hybridslam.noise.resolve_estimator_noise`)
    association : ``known`` (from ``obs_id``) or ``unknown``
    association_options : see :class:`hybridslam.association.AssociationOptions`
    stages : soft-computing stages (GA, PSO) in pipeline order, as mappings with a ``kind``
        or as stage objects; see :mod:`hybridslam.soft`
    record_weights : record every epoch's log weights before and after each stage
        (the ``stage_weights`` collector; :func:`hybridslam.soft.weights_record_arrays`)
    initial_pose_std : (3,) [m, m, rad] standard deviations of the initial belief
        ``N(initial_pose, diag(std)^2)`` (:data:`INITIAL_POSE_STD`; zeros: the pose is known
        exactly, which leaves the first covariances rank-deficient and their NEES huge)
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
    initial_pose_std: tuple = INITIAL_POSE_STD

    def __post_init__(self):
        check_choice("", "proposal", self.proposal, tuple(PROPOSALS))
        check_choice("", "resampler", self.resampler, tuple(RESAMPLERS))
        check_choice("", "resample_policy", self.resample_policy, RESAMPLE_POLICIES)
        check_choice("", "map_estimate", self.map_estimate, MAP_ESTIMATES)
        check_choice("", "association", self.association, ASSOCIATIONS)
        self.particles = check_int("", "particles", self.particles, lo=1)
        check_number("", "resample_threshold", self.resample_threshold, lo=0.0, hi=1.0,
                     lo_open=True)
        for name in ("odometry_cov_scale", "observation_cov_scale"):
            check_number("", name, getattr(self, name), lo=0.0, lo_open=True)
        for name in ("odometry_cov", "observation_cov"):
            if getattr(self, name) is not None:
                setattr(self, name, as_cov2(name, getattr(self, name)))
        self.initial_pose_std = check_initial_pose_std("", self.initial_pose_std)
        self.stages = self._built_stages(self.stages, "stages")
        _last_after_resampling(self.stages)

    @staticmethod
    def _built_stages(stages, where):
        from .soft import build_stages

        if isinstance(stages, (list, tuple)) and all(callable(s) for s in stages):
            return list(stages)  # stage objects, already built
        return build_stages(stages, where=where)

    @classmethod
    def from_mapping(cls, spec: Mapping, where: str = "variant") -> FilterConfig:
        """Build and validate from a variant mapping (``conf/variant/*.yaml``); unknown keys and
        bad values are errors naming ``where.key``."""
        spec = check_keys(spec, FIELDS | IGNORED_KEYS, where)
        for key in IGNORED_KEYS:
            spec.pop(key, None)
        stages = spec.pop("stages", None) or []
        built = cls._built_stages(stages, f"{where}.stages")
        try:
            return cls(**spec, stages=built)
        except ConfigError as err:
            raise ConfigError(f"{where}: {err}") from err


FIELDS = frozenset(f.name for f in dataclasses.fields(FilterConfig))


def _last_after_resampling(stages) -> None:
    """A stage that must be the last one placed after resampling (``must_be_last``: the
    resample-move, which records the epoch's final poses) has no stage after it there."""
    after = [st for st in stages if getattr(st, "placement", None) == "after_resampling"]
    for i, st in enumerate(after[:-1]):
        if getattr(st, "must_be_last", False):
            raise ConfigError(f"stage {getattr(st, 'label', i)!r} must be the last one placed "
                              "after resampling (it records the epoch's final poses, which a "
                              "later stage would move unseen); after it: "
                              + ", ".join(str(getattr(x, "label", x)) for x in after[i + 1:]))
