"""What every estimator returns: :class:`RunResult` (particle filters and baselines alike)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class RunResult:
    """Estimates over time and the run's bookkeeping.

    Attributes
    ----------
    variant : name of the configuration
    seed : the filter's seed
    pose_mean : (K, 3) weighted mean pose after each control step [m, m, rad]
    pose_cov : (K, 3, 3) its covariance
    best_pose : (K, 3) the highest-weight particle's pose
    epoch_step : (E,) control step of each observation epoch
    neff : (E,) effective sample size after each epoch's weight update
    ancestors : (E,) distinct initial ancestors alive after each epoch
    resampled : (E,) bool
    landmark_ids : (L,) ids of the estimated landmarks (slot numbers where ids are unknown)
    landmark_mean : (L, 2) [m]; landmark_cov : (L, 2, 2) [m^2]
    particles : M (1 for a single-hypothesis baseline)
    filter_wall_s : wall time spent in the filter (prediction, update, estimates) [s]
    total_wall_s : wall time of the whole call [s]
    extras : facts of the estimator (``ids_are_slots``, association scores, a baseline's own
        solver figures); scalars among them go into the metrics
    records : a particle filter's collector results by collector name
        (:mod:`hybridslam.collect`: ``pose_track``, ``epochs``, ``moves``, ``stage_weights``,
        and any collector passed with ``collect=``)
    summary : the collectors' scalar figures for the metrics (``ga_moved``, ``pso_accepted``)
    """

    variant: str
    seed: int
    pose_mean: np.ndarray
    pose_cov: np.ndarray
    best_pose: np.ndarray
    epoch_step: np.ndarray
    neff: np.ndarray
    ancestors: np.ndarray
    resampled: np.ndarray
    landmark_ids: np.ndarray
    landmark_mean: np.ndarray
    landmark_cov: np.ndarray
    particles: int
    filter_wall_s: float = 0.0
    total_wall_s: float = 0.0
    extras: dict = field(default_factory=dict)
    records: dict = field(default_factory=dict)
    summary: dict = field(default_factory=dict)

    @property
    def resamples(self) -> int:
        return int(np.sum(self.resampled))
