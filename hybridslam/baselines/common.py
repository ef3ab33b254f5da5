"""What the baselines share: their variant mapping, the noise they assume
(:func:`hybridslam.noise.resolve_estimator_noise`, as every estimator), their RunResult, and the
comparison of a run with a reference run where no truth exists."""

from __future__ import annotations

import time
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


def online_setup(spec: Mapping, odometry_cov, observation_cov, where: str = "variant"):
    """The checks and choices every associating baseline starts with, given the nominal
    covariances (2, 2) (the episode's, or a simulator's in closed loop).

    Returns ``(spec, odometry_cov, observation_cov, unknown, association_options)``, the
    covariances after the variant's own keys (:func:`hybridslam.noise.resolve_estimator_noise`)
    and ``unknown`` whether the baseline must associate the observations itself.
    """
    from ..association import association_options

    spec = check_spec(spec, COMMON_KEYS | ASSOCIATION_KEYS, where)
    odo_cov, obs_cov = resolve_estimator_noise(spec, odometry_cov, observation_cov, where)
    unknown = spec.get("association", "known") == "unknown"
    options = association_options(spec.get("association_options"), f"{where}.association_options")
    return spec, odo_cov, obs_cov, unknown, options


def associating_setup(spec: Mapping, episode, where: str = "variant"):
    """:func:`online_setup` with the episode's covariances; known association on an episode
    with hidden ids (``obs_id`` -1) is a ConfigError."""
    out = online_setup(spec, episode.odometry_cov, episode.observation_cov, where)
    if not out[3] and np.any(episode.obs_id < 0):
        raise ConfigError(f"{where}: the episode has observations with unknown association "
                          "(obs_id -1); use association: unknown")
    return out


class OnlineBaseline:
    """A single-hypothesis estimator driven one control block at a time, as
    :class:`hybridslam.runner.OnlineRun` drives a particle filter: ``advance(odometry, dt,
    cov_scale)``, ``observe(step, z, ids)``, ``pose_estimate()``, ``map_estimate()`` and
    ``finish(total_wall_s, obs_true_id)``. Subclasses write ``_advance``, ``_observe``,
    ``pose_estimate``, ``map_estimate`` and ``_path``; the time spent in ``advance`` and
    ``observe`` is the filter time.

    ``_observe(step, z, ids, rows)`` gets the scan's episode rows ``rows`` (for unknown
    association, whose statistics score the association by observation row).
    """

    kind = "baseline"

    def __init__(self, spec: Mapping, initial_pose, odometry_cov, observation_cov,
                 where: str = "variant"):
        self.spec, self.odometry_cov, self.observation_cov, self.unknown, self.options = (
            online_setup(spec, odometry_cov, observation_cov, where))
        self.initial_cov = initial_pose_cov(self.spec, where)
        self.initial_pose = np.asarray(initial_pose, dtype=float).copy()
        self.epoch_step: list[int] = []
        self.scan_rows: list[np.ndarray] = []
        self.filter_wall_s = 0.0
        self._n_obs = 0
        self._extras: dict = {}
        from ..association import UnknownAssociation

        self.tracker = UnknownAssociation(self.options)  # the scans' slots, for the statistics

    def advance(self, odometry, dt, cov_scale=None) -> None:
        """Move through ``B`` control steps (B, 2) [m/s, rad/s], (B,) [s]; ``cov_scale`` (B,)
        or None a factor on each step's odometry covariance."""
        t0 = time.perf_counter()
        if len(dt):
            self._advance(np.asarray(odometry, dtype=float).reshape(-1, 2),
                          np.asarray(dt, dtype=float).reshape(-1),
                          None if cov_scale is None else np.asarray(cov_scale, dtype=float))
        self.filter_wall_s += time.perf_counter() - t0

    def observe(self, step: int, z, ids) -> None:
        """The scan (J, 2) [m, rad] with ids (J,) (-1 unknown) taken after step ``step``."""
        t0 = time.perf_counter()
        z = np.asarray(z, dtype=float).reshape(-1, 2)
        rows = self._n_obs + np.arange(len(z))
        self._n_obs += len(z)
        if not self.unknown and np.any(np.asarray(ids) < 0):
            raise ConfigError(f"{self.kind}: observations with unknown association (id -1); "
                              "use association: unknown")
        self.epoch_step.append(int(step))
        self._observe(int(step), z, np.asarray(ids, dtype=np.int64), rows)
        if self.unknown:
            self.scan_rows.append(rows)
        self.filter_wall_s += time.perf_counter() - t0

    def finish(self, total_wall_s: float = 0.0, obs_true_id=None, seed: int = 0) -> RunResult:
        """The run's :class:`RunResult`; ``obs_true_id`` (J_total,) scores an unknown
        association (``extras``)."""
        poses, covs = self._path()
        ids, mean, cov = self.map_estimate()
        extras = dict(self._extras)
        if self.unknown:
            extras["ids_are_slots"] = True
            if obs_true_id is not None:
                extras.update(self.tracker.statistics(0, self.scan_rows, np.asarray(obs_true_id),
                                                      np.ones(len(ids), dtype=bool)))
        return baseline_result(self.spec.get("name", self.kind), seed, poses, covs,
                               self.epoch_step, ids, mean, cov, self.filter_wall_s,
                               total_wall_s, extras)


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
