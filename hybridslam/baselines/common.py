"""What the baselines share: their variant mapping, the noise they assume
(:func:`hybridslam.noise.resolve_estimator_noise`, as every estimator), their RunResult, and the
comparison of a run with a reference run where no truth exists."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..checks import check_choice, check_keys
from ..config import ASSOCIATIONS, INITIAL_POSE_STD, check_initial_pose_std
from ..errors import ConfigError
from ..metrics import (
    apply_rigid_2d,
    landmark_rmse_assigned,
    position_errors,
    rigid_align_2d,
    rmse,
)
from ..noise import resolve_estimator_noise
from ..result import RunResult

# keys every baseline reads; a baseline may add its own
COMMON_KEYS = {
    "kind", "name", "description", "odometry_cov", "observation_cov", "odometry_cov_scale",
    "observation_cov_scale", "initial_pose_std",
}
ASSOCIATION_KEYS = {"association", "association_options"}


def check_spec(spec: Mapping, allowed: set, where: str) -> dict:
    """The mapping as a dict; a key outside ``allowed`` is a ConfigError naming it."""
    spec = check_keys(spec, allowed, f"{where} (kind {dict(spec).get('kind')!r})")
    check_choice(where, "association", spec.get("association", "known"), ASSOCIATIONS)
    return spec


def assumed_noise(spec: Mapping, episode, where: str) -> tuple[np.ndarray, np.ndarray]:
    """``(odometry_cov, observation_cov)`` the variant's keys and the episode give
    (:func:`hybridslam.noise.resolve_estimator_noise`, as for a particle filter)."""
    return tuple(resolve_estimator_noise(spec, episode.odometry_cov, episode.observation_cov,
                                         where))


def initial_pose_cov(spec: Mapping, where: str = "variant") -> np.ndarray:
    """(3, 3) ``diag(initial_pose_std)^2``, the covariance of the initial pose
    (:data:`hybridslam.config.INITIAL_POSE_STD` unless the variant sets the key)."""
    std = spec.get("initial_pose_std")
    std = check_initial_pose_std(where, INITIAL_POSE_STD if std is None else std)
    return np.diag(np.square(std))


def associating_setup(spec: Mapping, episode, where: str = "variant"):
    """The checks and choices every associating baseline starts with.

    Returns ``(spec, odometry_cov, observation_cov, unknown, association_options)``, where
    ``unknown`` says whether the baseline must associate the observations itself; known
    association on an episode with hidden ids (``obs_id`` -1) is a ConfigError.
    """
    from ..association import association_options

    spec = check_spec(spec, COMMON_KEYS | ASSOCIATION_KEYS, where)
    odo_cov, obs_cov = assumed_noise(spec, episode, where)
    unknown = spec.get("association", "known") == "unknown"
    options = association_options(spec.get("association_options"), f"{where}.association_options")
    if not unknown and np.any(episode.obs_id < 0):
        raise ConfigError(f"{where}: the episode has observations with unknown association "
                          "(obs_id -1); use association: unknown")
    return spec, odo_cov, obs_cov, unknown, options


def scan_bounds(obs_step):
    """``[(step, lo, hi), ...]``: the observation rows ``lo:hi`` of each observed step."""
    steps = np.unique(obs_step)
    lo = np.searchsorted(obs_step, steps, side="left")
    hi = np.searchsorted(obs_step, steps, side="right")
    return list(zip(steps.tolist(), lo.tolist(), hi.tolist(), strict=True))


def baseline_result(name, seed, pose_mean, pose_cov, epoch_step, landmark_ids, landmark_mean,
                    landmark_cov, filter_wall_s, total_wall_s, extras=None) -> RunResult:
    """A :class:`RunResult` of a single-hypothesis estimator: one "particle", no resampling,
    ``neff`` NaN (undefined), the best pose the estimate itself."""
    e = len(epoch_step)
    return RunResult(
        variant=name,
        seed=int(seed),
        pose_mean=np.asarray(pose_mean, dtype=float),
        pose_cov=np.asarray(pose_cov, dtype=float),
        best_pose=np.asarray(pose_mean, dtype=float).copy(),
        epoch_step=np.asarray(epoch_step, dtype=np.int64),
        neff=np.full(e, np.nan),
        ancestors=np.ones(e, dtype=np.int64),
        resampled=np.zeros(e, dtype=bool),
        landmark_ids=np.asarray(landmark_ids, dtype=np.int64),
        landmark_mean=np.asarray(landmark_mean, dtype=float).reshape(-1, 2),
        landmark_cov=np.asarray(landmark_cov, dtype=float).reshape(-1, 2, 2),
        particles=1,
        filter_wall_s=float(filter_wall_s),
        total_wall_s=float(total_wall_s),
        extras=dict(extras or {}),
    )


def compare_with_reference(result, reference, gate_m: float = 5.0) -> dict:
    """Map and path differences of a run to a reference run (e.g. smoothing) without truth.

    The run's map is rigidly aligned onto the reference map on the landmarks both hold (by id;
    by optimal assignment within ``gate_m`` [m] where the run's ids are slots), and the same
    motion is applied to its path. Returns ``mapped``, ``matched``, ``map_rmse`` [m],
    ``map_max`` [m], ``path_rmse`` [m] (against the reference path) and ``wall_s``.
    """
    ref = dict(zip(reference.landmark_ids.tolist(), reference.landmark_mean, strict=True))
    if result.extras.get("ids_are_slots"):
        lm = landmark_rmse_assigned(result.landmark_mean, reference.landmark_mean, gate_m)
        est = result.landmark_mean[lm["pairs"][:, 0]]
        tru = reference.landmark_mean[lm["pairs"][:, 1]]
    else:
        both = [i for i, lid in enumerate(result.landmark_ids.tolist()) if lid in ref]
        est = result.landmark_mean[both]
        tru = np.array([ref[int(result.landmark_ids[i])] for i in both]).reshape(-1, 2)
    rot, t = rigid_align_2d(est, tru)
    err = position_errors(apply_rigid_2d(rot, t, est), tru)
    path = apply_rigid_2d(rot, t, result.pose_mean[:, :2])
    return {
        "mapped": len(result.landmark_ids),
        "matched": len(est),
        "map_rmse": rmse(err),
        "map_max": float(np.max(err)),
        "path_rmse": rmse(position_errors(path, reference.pose_mean[:, :2])),
        "wall_s": result.filter_wall_s,
    }
