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

Unknown keys are an error naming the key, so a typo never silently runs the default.
"""

from __future__ import annotations

from collections.abc import Mapping

from .config import FilterConfig
from .errors import ConfigError

_FIELDS = {
    "name", "proposal", "particles", "resampler", "resample_policy", "resample_threshold",
    "map_estimate", "association", "association_options", "odometry_cov", "observation_cov",
    "odometry_cov_scale", "observation_cov_scale", "stages", "record_weights",
}
# keys a variant file may carry for other layers (the app's bookkeeping, a baseline's own kind)
_IGNORED = {"kind", "description"}


def filter_config_from_mapping(spec: Mapping, where: str = "variant") -> FilterConfig:
    """Build and validate a FilterConfig from a variant mapping; errors name ``where.key``."""
    spec = dict(spec)
    unknown = set(spec) - _FIELDS - _IGNORED
    if unknown:
        raise ConfigError(
            f"{where}: unknown key(s) {', '.join(sorted(unknown))}; "
            f"known keys are {', '.join(sorted(_FIELDS))}"
        )
    for key in _IGNORED:
        spec.pop(key, None)
    stages = spec.pop("stages", None) or []
    try:
        config = FilterConfig(**spec)
    except ConfigError as err:
        raise ConfigError(f"{where}: {err}") from err
    if stages:
        from .soft import build_stages

        config.stages = build_stages(stages, where=f"{where}.stages")
    return config


# Estimators that are not particle filters (baselines, smoothing) register a runner here:
# ``runner(episode, spec: dict, seed: int) -> RunResult``; a variant mapping selects one with
# ``kind: NAME``. Particle-filter variants have no kind (or ``kind: particle_filter``).
BASELINE_RUNNERS: dict = {}


def _load_baselines():
    from . import baselines  # noqa: F401  (registers its runners)


def run_variant(episode, spec: Mapping, seed: int = 0, where: str = "variant", progress=None,
                collect=()):
    """Run the variant a mapping describes over ``episode``; see :data:`BASELINE_RUNNERS`.
    ``progress(steps_done, total)`` reports a particle filter's progress (baselines run in one
    go and do not call it); ``collect`` are a particle filter's collectors (see
    :class:`hybridslam.runner.OnlineRun`; a baseline with collectors is an error)."""
    from .runner import run_filter

    spec = dict(spec)
    kind = spec.get("kind", "particle_filter")
    if kind in (None, "particle_filter"):
        return run_filter(episode, filter_config_from_mapping(spec, where), seed, progress,
                          collect=collect)
    if collect:
        raise ConfigError(f"{where}.kind={kind!r} is not a particle filter: it has no epochs "
                          f"for collectors ({', '.join(c.name for c in collect)})")
    _load_baselines()
    if kind not in BASELINE_RUNNERS:
        raise ConfigError(
            f"{where}.kind={kind!r} is not one of particle_filter, "
            + ", ".join(sorted(BASELINE_RUNNERS))
        )
    return BASELINE_RUNNERS[kind](episode, spec, seed)
