"""The one registry of estimators: :data:`ESTIMATORS` maps a variant's ``kind`` to its runner.

Every runner is ``runner(episode, spec: Mapping, seed: int = 0) -> RunResult``; a variant
mapping (``conf/variant/*.yaml``) selects one with ``kind: NAME`` (no kind is a particle
filter). :func:`run_variant` dispatches, passing ``progress`` and ``collect`` to the particle
filter (the baselines run in one go and collect nothing).

=====================  ===============================================================
kind                   runner
=====================  ===============================================================
``particle_filter``    :func:`run_particle_filter` (FastSLAM 1.0/2.0, GA/PSO stages)
``dead_reckoning``     :func:`hybridslam.baselines.run_dead_reckoning`
``ekf_slam``           :func:`hybridslam.baselines.run_ekf_slam`
``smoothing``          :func:`hybridslam.baselines.run_smoothing` (needs ``gtsam``)
=====================  ===============================================================

:func:`online_estimator` gives the same estimators (but smoothing) driven step by step, for a
simulator that steers by the estimate.
"""

from __future__ import annotations

from collections.abc import Mapping

from .baselines import run_dead_reckoning, run_ekf_slam, run_smoothing
from .baselines.dead_reckoning import OnlineDeadReckoning
from .baselines.ekf_slam import OnlineEKFSLAM
from .config import FilterConfig
from .errors import ConfigError
from .runner import OnlineRun, run_filter

PARTICLE_FILTER = "particle_filter"


def run_particle_filter(episode, spec: Mapping, seed: int = 0, where: str = "variant",
                        progress=None, collect=()):
    """A particle-filter variant: :meth:`FilterConfig.from_mapping`, then
    :func:`~hybridslam.runner.run_filter`."""
    return run_filter(episode, FilterConfig.from_mapping(spec, where), seed, progress, collect)


ESTIMATORS = {
    PARTICLE_FILTER: run_particle_filter,
    "dead_reckoning": run_dead_reckoning,
    "ekf_slam": run_ekf_slam,
    "smoothing": run_smoothing,
}


# kinds that can run online (step by step, e.g. steering a robot in closed loop); smoothing
# needs the whole episode
ONLINE_BASELINES = {"dead_reckoning": OnlineDeadReckoning, "ekf_slam": OnlineEKFSLAM}


def online_estimator(variant, initial_pose, odometry_cov, observation_cov, seed: int = 0,
                     collect=(), where: str = "variant"):
    """An estimator driven one control step at a time: ``advance``, ``observe``,
    ``pose_estimate``, ``map_estimate``, ``finish``.

    Parameters
    ----------
    variant : a :class:`FilterConfig` (an :class:`~hybridslam.runner.OnlineRun`, whose
        covariances are taken as given: the variant's scales already applied) or a variant
        mapping with ``kind`` in :data:`ONLINE_BASELINES` (whose own keys apply on top of the
        nominal covariances)
    initial_pose : (3,) [m, m, rad]; odometry_cov, observation_cov : (2, 2)
    seed : the particle filter's seed; collect : its extra collectors
    """
    if isinstance(variant, FilterConfig):
        return OnlineRun(variant, initial_pose, odometry_cov, observation_cov, seed,
                         collect=collect)
    kind = dict(variant).get("kind") or PARTICLE_FILTER
    if kind == PARTICLE_FILTER:
        return online_estimator(FilterConfig.from_mapping(variant, where), initial_pose,
                                odometry_cov, observation_cov, seed, collect, where)
    if kind not in ONLINE_BASELINES:
        raise ConfigError(f"{where}.kind={kind!r} cannot run step by step (online: "
                          f"{', '.join([PARTICLE_FILTER, *ONLINE_BASELINES])})")
    if collect:
        raise ConfigError(f"{where}: collectors (collect=) apply to particle filters only, "
                          f"not kind={kind!r}")
    return ONLINE_BASELINES[kind](variant, initial_pose, odometry_cov, observation_cov, where)


def estimator_kind(spec: Mapping) -> str:
    """The estimator a variant mapping names (``kind``; a particle filter when absent)."""
    return spec.get("kind") or PARTICLE_FILTER


def run_variant(episode, spec: Mapping, seed: int = 0, where: str = "variant", progress=None,
                collect=()):
    """Run the variant a mapping describes over ``episode`` (see :data:`ESTIMATORS`).

    ``progress(steps_done, total)`` reports a particle filter's progress; ``collect`` adds
    collectors to it (:mod:`hybridslam.collect`).
    """
    spec = dict(spec)
    kind = estimator_kind(spec)
    if kind not in ESTIMATORS:
        raise ConfigError(f"{where}.kind={kind!r} is not one of {', '.join(ESTIMATORS)}")
    if kind == PARTICLE_FILTER:
        return run_particle_filter(episode, spec, seed, where, progress, collect)
    if collect:
        raise ConfigError(f"{where}: collectors (collect=) apply to particle filters only, "
                          f"not kind={kind!r}")
    return ESTIMATORS[kind](episode, spec, seed)
