"""What an animation or a Rerun recording of one run shows, as plain arrays: a :class:`RunScene`.

A scene joins the run's per-step estimate (:class:`~hybridslam.runner.RunResult`), the episode's
truth and the filter's per-epoch snapshots (:class:`hybridslam.snapshots.SnapshotCollector`).
:func:`save_scene` writes the run-specific part into the run's ``snapshots.npz`` (the episode
is already in ``episode.npz``), so that :func:`load_scene` rebuilds the scene of a finished run
(``hybridslam-compare`` reads two of them).

Optional navigation inputs (drawn when given): ``obstacles`` (O, 3) ``[x, y, radius]`` [m], the
obstacles a planner avoids, and ``plans``, a list of ``(step, (P, 2) polyline [m])``: the plan in
force from control step ``step`` on.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hybridslam.episode import Episode, load_episode
from hybridslam.errors import ConfigError, EpisodeError
from hybridslam.identity import episode_sha256
from hybridslam.metrics import pose_nees, position_errors
from hybridslam.runner import split_epochs

from .outputs import atomic_writer

__all__ = ["RunScene", "count_epochs", "load_scene", "save_scene", "scene_from_run"]

SNAPSHOTS_FILE = "snapshots.npz"


@dataclass
class RunScene:
    """One run, ready to draw. K control steps, E epochs, F snapshot frames.

    Attributes
    ----------
    label : title of the run (variant, seed, M)
    t : (K,) time after each control step [s]
    pose_mean, pose_cov : (K, 3), (K, 3, 3) the estimate [m, m, rad]
    truth : (K, 3) or None, the true pose
    pose_error : (K,) [m] or None; nees : (K,) or None (3 DoF pose NEES)
    epoch_step : (E,) control step of each epoch; epoch_t : (E,) its time [s]
    ess : (E,) [particles]; resampled : (E,) bool
    particles : M; resample_threshold : ESS share that triggers resampling, or None
    snapshots : the collector's arrays (see :mod:`hybridslam.snapshots`)
    frame_t : (F,) time of each snapshot [s] (0 for the initial frame)
    landmarks : (N, 2) [m] true landmarks or None; waypoints : (W, 2) [m] or None
    obstacles, plans : see the module docstring
    episode_sha256 : the episode's digest (:func:`hybridslam.identity.episode_sha256`)
    """

    label: str
    t: np.ndarray
    pose_mean: np.ndarray
    pose_cov: np.ndarray
    truth: np.ndarray | None
    pose_error: np.ndarray | None
    nees: np.ndarray | None
    epoch_step: np.ndarray
    epoch_t: np.ndarray
    ess: np.ndarray
    resampled: np.ndarray
    particles: int
    resample_threshold: float | None
    snapshots: dict
    frame_t: np.ndarray
    landmarks: np.ndarray | None = None
    waypoints: np.ndarray | None = None
    obstacles: np.ndarray | None = None
    plans: list = field(default_factory=list)
    episode_sha256: str = ""

    @property
    def n_frames(self) -> int:
        return int(self.frame_t.shape[0])

    def frame_step(self, f: int) -> int:
        """The control step frame ``f`` shows (-1: before step 0)."""
        return int(self.snapshots["step"][f])


def count_epochs(episode: Episode, association: str = "known") -> int:
    """How many observation epochs a filter will process on ``episode`` (what the runner does:
    a scan per step, split where it names a landmark twice, one scan per step when unknown)."""
    if association == "unknown":
        return int(np.unique(episode.obs_step).size)
    return len(split_epochs(episode.obs_step, episode.obs_id))


def _frame_times(episode: Episode, steps: np.ndarray) -> np.ndarray:
    return np.where(steps < 0, 0.0, episode.control_t[np.maximum(steps, 0)])


def scene_from_run(result, episode: Episode, snapshots: dict, *, label: str = "",
                   resample_threshold: float | None = None, waypoints=None, obstacles=None,
                   plans=None) -> RunScene:
    """The scene of a run: ``result`` a :class:`~hybridslam.runner.RunResult` (or anything with
    its ``pose_mean``, ``pose_cov``, ``epoch_step``, ``neff``, ``resampled``, ``particles``)."""
    truth = episode.truth_pose
    err = nees = None
    if truth is not None:
        err = position_errors(result.pose_mean[:, :2], truth[:, :2])
        nees = pose_nees(result.pose_mean, result.pose_cov, truth)
    steps = np.asarray(result.epoch_step, dtype=np.int64)
    return RunScene(
        label=label or str(getattr(result, "variant", "")),
        t=episode.control_t,
        pose_mean=np.asarray(result.pose_mean, float),
        pose_cov=np.asarray(result.pose_cov, float),
        truth=truth,
        pose_error=err,
        nees=nees,
        epoch_step=steps,
        epoch_t=episode.control_t[steps] if steps.size else np.zeros(0),
        ess=np.asarray(result.neff, float),
        resampled=np.asarray(result.resampled, bool),
        particles=int(result.particles),
        resample_threshold=resample_threshold,
        snapshots=snapshots,
        frame_t=_frame_times(episode, snapshots["step"]),
        landmarks=episode.landmarks,
        waypoints=None if waypoints is None else np.asarray(waypoints, float).reshape(-1, 2),
        obstacles=None if obstacles is None else np.asarray(obstacles, float).reshape(-1, 3),
        plans=list(plans or []),
        episode_sha256=episode_sha256(episode),
    )


def save_scene(path, scene: RunScene) -> Path:
    """Write the run-specific arrays of ``scene`` (not the episode's) to ``path`` (.npz)."""
    meta = {"label": scene.label, "particles": scene.particles,
            "resample_threshold": scene.resample_threshold,
            "episode_sha256": scene.episode_sha256}
    arrays = {f"snap_{k}": v for k, v in scene.snapshots.items()}
    arrays.update(run_pose_mean=scene.pose_mean, run_pose_cov=scene.pose_cov,
                  run_ess=scene.ess, run_resampled=scene.resampled,
                  run_epoch_step=scene.epoch_step,
                  meta_json=np.array(json.dumps(meta)))
    if scene.waypoints is not None:
        arrays["waypoints"] = scene.waypoints
    if scene.obstacles is not None:
        arrays["obstacles"] = scene.obstacles
    with atomic_writer(path, "wb") as fh:
        np.savez_compressed(fh, **arrays)
    return Path(path)


class _Result:
    """The fields of a RunResult that :func:`scene_from_run` reads."""

    def __init__(self, data, meta):
        self.pose_mean = data["run_pose_mean"]
        self.pose_cov = data["run_pose_cov"]
        self.neff = data["run_ess"]
        self.resampled = data["run_resampled"]
        self.epoch_step = data["run_epoch_step"]
        self.particles = int(meta["particles"])
        self.variant = meta["label"]


def load_scene(run_dir) -> RunScene:
    """The scene of a finished run directory (its ``snapshots.npz`` and ``episode.npz``)."""
    run_dir = Path(run_dir)
    path = run_dir / SNAPSHOTS_FILE
    if not run_dir.is_dir():
        what = "is not a folder" if run_dir.exists() else "does not exist"
        raise ConfigError(f"run directory '{run_dir}' {what}")
    if not path.is_file():
        raise ConfigError(f"run directory '{run_dir}' has no {SNAPSHOTS_FILE}; run it with "
                          f"plots.animation=true (or record.rerun=true) to record snapshots")
    try:
        with np.load(path, allow_pickle=False) as npz:
            data = {k: npz[k] for k in npz.files}
        meta = json.loads(str(data.pop("meta_json")))
    except (OSError, ValueError, KeyError) as err:
        raise EpisodeError(f"'{path}' is not a readable snapshots file: {err}") from err
    episode = load_episode(run_dir / "episode.npz")
    snaps = {k[len("snap_"):]: v for k, v in data.items() if k.startswith("snap_")}
    return scene_from_run(_Result(data, meta), episode, snaps, label=meta["label"],
                          resample_threshold=meta.get("resample_threshold"),
                          waypoints=data.get("waypoints"), obstacles=data.get("obstacles"))
