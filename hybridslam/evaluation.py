"""Score a :class:`~hybridslam.result.RunResult` against an episode's ground truth.

The keys of :func:`evaluate` are the ones ``metrics.json`` carries; their formulas are in
``docs/metrics.md``. Keys that need truth the episode lacks are ``None``.
"""

from __future__ import annotations

import numpy as np

from .episode import Episode
from .metrics import (
    alignment_metrics,
    landmark_rmse,
    landmark_rmse_assigned,
    pose_nees,
    position_nees,
    rmse_position,
)

# the gate of id-free landmark matching [m]: a mapped landmark farther than this from every
# true landmark counts as spurious
ASSIGNMENT_GATE_M = 5.0


def evaluate(result, episode: Episode) -> dict:
    """Metrics of one run (a flat dict of floats, ints and strings)."""
    out = {
        "variant": result.variant,
        "seed": int(result.seed),
        "particles": int(result.particles),
        "steps": int(episode.n_steps),
        "sim_time_s": float(np.sum(episode.control_dt)),
        "epochs": int(len(result.epoch_step)),
        "landmarks_mapped": int(len(result.landmark_ids)),
        "neff_mean": float(np.mean(result.neff)) if len(result.neff) else None,
        "neff_min": float(np.min(result.neff)) if len(result.neff) else None,
        "ancestors_final": int(result.ancestors[-1]) if len(result.ancestors) else result.particles,
        "ancestors_mean": (
            float(np.mean(result.ancestors)) if len(result.ancestors) else float(result.particles)
        ),
        "resamples": int(result.resamples),
        "filter_wall_s": float(result.filter_wall_s),
        "filter_us_per_step": float(1e6 * result.filter_wall_s / max(episode.n_steps, 1)),
        "rmse_pose_m": None,
        "rmse_landmarks_m": None,
        "rmse_pose_aligned_m": None,
        "rmse_landmarks_aligned_m": None,
        "nees_pose_mean": None,
        "nees_pose_median": None,
        "nees_position_median": None,
    }
    if episode.truth_pose is not None:
        truth = episode.truth_pose
        out["rmse_pose_m"] = rmse_position(result.pose_mean, truth)
        out["final_position_error_m"] = float(
            np.hypot(*(result.pose_mean[-1, :2] - truth[-1, :2]))
        )
        nees = pose_nees(result.pose_mean, result.pose_cov, truth)
        # an estimator without covariances (NaN), or with degenerate (zero) ones, as a
        # one-particle filter, leaves NEES undefined on those steps; on every step: None
        if np.any(np.isfinite(nees)):
            out["nees_pose_mean"] = float(np.nanmean(nees))
            out["nees_pose_median"] = float(np.nanmedian(nees))
            out["nees_position_median"] = float(
                np.nanmedian(position_nees(result.pose_mean, result.pose_cov, truth))
            )
    if episode.landmarks is not None and len(result.landmark_ids):
        if np.all(np.isin(result.landmark_ids, episode.landmark_ids)) and not result.extras.get(
            "ids_are_slots", False
        ):
            lm = landmark_rmse(
                result.landmark_ids, result.landmark_mean, episode.landmark_ids, episode.landmarks
            )
            out["rmse_landmarks_m"] = lm["rmse"]
            est_ids = result.landmark_ids
            est_xy = result.landmark_mean
        else:
            lm = landmark_rmse_assigned(result.landmark_mean, episode.landmarks, ASSIGNMENT_GATE_M)
            out["rmse_landmarks_m"] = lm["rmse"]
            # give matched estimates their true ids so that alignment can use them
            est_ids = np.full(len(result.landmark_ids), -1 - np.arange(len(result.landmark_ids)))
            pairs = lm.get("pairs", np.zeros((0, 2), dtype=int))
            est_ids[pairs[:, 0]] = episode.landmark_ids[pairs[:, 1]]
            est_xy = result.landmark_mean
            out["landmarks_spurious"] = int(len(result.landmark_ids) - lm["n_matched"])
        out["landmarks_matched"] = int(lm["n_matched"])
        if episode.truth_pose is not None:
            al = alignment_metrics(
                result.pose_mean, episode.truth_pose, est_ids, est_xy,
                episode.landmark_ids, episode.landmarks,
            )
            out.update(al)
    # the collectors' figures (``ga_moved``, ``pso_accepted``), then the estimator's own facts
    out.update(result.summary)
    out.update({k: v for k, v in result.extras.items() if isinstance(v, (int, float, str))})
    return {k: _plain(v) for k, v in out.items()}


def _plain(v):
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float) and not np.isfinite(v):
        return None
    return v
