"""Named variants as plain mappings -> :class:`~hybridslam.config.FilterConfig`.

A variant mapping is what ``conf/variant/*.yaml`` holds (and what a script may write by hand)::

    name: fastslam1
    proposal: fastslam1          # fastslam1 | fastslam2
    particles: 100
    resampler: systematic
    resample_policy: ess         # ess | always | never
    resample_threshold: 0.75
    map_estimate: weighted       # weighted | best
    association: known           # known | unknown
    odometry_cov_scale: 1.0
    observation_cov_scale: 1.0
    stages: []                   # soft-computing stages, see hybridslam.soft

Unknown keys are an error naming the key, so a typo never silently runs the default. The keys
are :class:`FilterConfig`'s fields (:data:`FIELDS`). A mapping with a ``kind`` names another
estimator; :func:`run_variant` (from :mod:`hybridslam.estimators`) runs any of them.
"""

from __future__ import annotations

from collections.abc import Mapping

from .config import FIELDS, FilterConfig
from .estimators import ESTIMATORS, run_variant

__all__ = ["ESTIMATORS", "FIELDS", "filter_config_from_mapping", "run_variant"]


def filter_config_from_mapping(spec: Mapping, where: str = "variant") -> FilterConfig:
    """Build and validate a FilterConfig from a variant mapping; errors name ``where.key``."""
    return FilterConfig.from_mapping(spec, where)
