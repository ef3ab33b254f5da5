"""``hybridslam-run``: simulate (or replay) one episode, run one SLAM variant, write the results.

    hybridslam-run                                  # webmap, two loops, fastslam1, 100 particles
    hybridslam-run world=simple variant=fastslam2 variant.particles=20 seed=3
    hybridslam-run episode=outputs/.../episode.npz  # replay a recorded episode
    hybridslam-run sim.steer_by=estimate            # closed loop: steer by the estimate
    hybridslam-run -m seed=0,1,2                    # a Hydra multirun

:func:`main` is the Hydra entry point; it only hands the composed config and the output
directory to :func:`run`, which tests and scripts call directly. Known errors
(:class:`~hybridslam.errors.HybridSlamError`) become one line on stderr and exit status 2.
The files written are listed in ``docs/app.md`` and :mod:`testbed.app.outputs`.
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Iterable
from pathlib import Path
from types import SimpleNamespace

import hydra
import numpy as np
from hydra.core.hydra_config import HydraConfig

from hybridslam.episode import Episode, load_episode, save_episode
from hybridslam.errors import HybridSlamError
from hybridslam.evaluation import evaluate
from hybridslam.runner import OnlineRun, RunResult, resolve_noise
from hybridslam.variants import run_variant

from . import evidence, outputs
from . import reference as posterior_reference
from .cache import CacheInfo, cached_simulation, condition_key, simulation_key
from .config import Settings, build_settings, conf_dir
from .sources import episode_from_dataset

__all__ = ["main", "run", "ClosedLoopEstimator"]

SUMMARY_KEYS = (
    ("steps", "{:d}"), ("sim_time_s", "{:.1f}"), ("rmse_pose_m", "{:.3f}"),
    ("rmse_landmarks_m", "{:.3f}"), ("rmse_pose_aligned_m", "{:.3f}"),
    ("rmse_landmarks_aligned_m", "{:.3f}"), ("landmarks_mapped", "{:d}"),
    ("nees_pose_mean", "{:.3g}"), ("nees_pose_median", "{:.3g}"), ("neff_mean", "{:.1f}"),
    ("resamples", "{:d}"),
    ("ancestors_final", "{:d}"), ("waypoints_reached", "{}"), ("landmark_contacts", "{}"),
    ("physics_wall_s", "{:.2f}"), ("sensing_wall_s", "{:.2f}"), ("filter_wall_s", "{:.2f}"),
    ("total_wall_s", "{:.2f}"),
)

REPLAYED_META = ("waypoints_reached", "waypoints_visited", "landmark_contacts")


class ClosedLoopEstimator:
    """The estimator interface of :func:`testbed.sim.simulate.simulate` around an
    :class:`~hybridslam.runner.OnlineRun`: ``predict`` once per control step, ``update`` after a
    scan (observations of that step), ``pose_estimate`` to steer by.

    The filter starts at ``initial_pose``; if the simulator calls ``start(pose)`` with the
    settled pose before step 0, it starts there instead, so that a replay of the episode (which
    starts at ``episode.initial_pose``) reproduces the closed-loop numbers exactly.
    """

    def __init__(self, config, initial_pose, odometry_cov, observation_cov, seed: int):
        self._args = (config, odometry_cov, observation_cov, int(seed))
        self._initial_pose = np.asarray(initial_pose, dtype=float)
        self.online: OnlineRun | None = None
        self.step = -1

    @property
    def initial_pose(self) -> np.ndarray:
        """(3,) the pose the filter started from [m, m, rad]."""
        return self._initial_pose.copy()

    def start(self, initial_pose) -> None:
        config, odo, obs, seed = self._args
        self._initial_pose = np.asarray(initial_pose, dtype=float)
        self.online = OnlineRun(config, self._initial_pose, odo, obs, seed)
        self.step = -1

    def predict(self, odometry_row, dt) -> None:
        """odometry_row : (2,) [m/s, rad/s]; dt : [s]."""
        if self.online is None:
            self.start(self._initial_pose)
        self.step += 1
        self.online.advance(np.asarray(odometry_row, float)[None], np.asarray([dt], float))

    def update(self, obs_range, obs_bearing, obs_id) -> None:
        """The scan after the latest step: (J,) [m], (J,) [rad], (J,) ids (-1 unknown)."""
        z = np.column_stack([np.asarray(obs_range, float), np.asarray(obs_bearing, float)])
        self.online.observe(self.step, z, np.asarray(obs_id, dtype=np.int64))

    def pose_estimate(self) -> np.ndarray:
        """(3,) [m, m, rad]"""
        if self.online is None or self.step < 0:
            return self._initial_pose.copy()
        return self.online.pose_estimate()

    def finish(self, total_wall_s: float, obs_true_id=None) -> RunResult:
        """The run's result; ``obs_true_id`` (J,) of every observation passed to ``update``
        lets an unknown-association filter score its association."""
        if self.online is None:
            self.start(self._initial_pose)
        return self.online.finish(total_wall_s, obs_true_id=obs_true_id)


def _progress_enabled(setting) -> bool:
    return sys.stderr.isatty() if setting is None else bool(setting)


def _expected_steps(s: Settings) -> int:
    """Control steps of the route at the set speed (the progress bar's total; a guess)."""
    w = s.world
    route = np.vstack([w.start_pose[:2], np.tile(w.waypoints, (w.loops, 1))])
    length = float(np.sum(np.hypot(*np.diff(route, axis=0).T)))
    cap = int(math.ceil(s.sim.max_duration_s * s.sim.control_hz))
    return max(1, min(cap, int(length / s.controller.speed * s.sim.control_hz)))


class _Bar:
    """A tqdm bar on stderr over control steps, or nothing."""

    def __init__(self, enabled: bool, total: int, desc: str):
        self.bar = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=desc, unit="step", file=sys.stderr,
                            dynamic_ncols=True, leave=False)

    def __call__(self, step: int, total: int) -> None:
        if step > self.bar.total:
            self.bar.total = step if step == total else step + 1
        self.bar.update(step - self.bar.n)

    @property
    def callback(self):
        return self if self.bar is not None else None

    def close(self):
        if self.bar is not None:
            self.bar.close()


def assumed_noise(s: Settings, episode: Episode | None = None):
    """The estimator's noise: ``(odometry_cov, observation_cov)`` before the variant's scales
    (what a variant mapping gets), the same after them (what the filter uses), and where each
    came from (``config``, ``episode`` or ``variant``)."""
    odo, obs, sources = s.estimator_noise.covariances(s.noise, episode)
    fc = s.filter_config
    if fc is None:
        return (odo, obs), (odo, obs), sources
    for kind in ("odometry", "observation"):
        if getattr(fc, f"{kind}_cov") is not None:
            sources[kind] = "variant"
    scaled = resolve_noise(fc, SimpleNamespace(odometry_cov=odo, observation_cov=obs))
    return (odo, obs), scaled, sources


def _simulate(s: Settings, filter_seed: int | None = None):
    """Simulate; returns (episode, RunResult or None (open loop), extra metrics).
    ``filter_seed``: the closed loop's filter seed (None: ``s.seed``)."""
    from ..sim.simulate import simulate

    closed = s.sim.steer_by == "estimate"
    estimator = None
    if closed:
        _, (odo_cov, obs_cov), _ = assumed_noise(s)
        estimator = ClosedLoopEstimator(s.filter_config, s.world.start_pose, odo_cov, obs_cov,
                                        s.seed if filter_seed is None else filter_seed)
    bar = _Bar(_progress_enabled(s.progress), _expected_steps(s), f"simulating {s.world.name}")
    t0 = time.perf_counter()
    try:
        sim = simulate(s.world, s.robot, s.sensor, s.noise, s.sim, s.seed, estimator=estimator,
                       progress=bar.callback, controller=s.controller)
    finally:
        bar.close()
    result = None
    if closed:
        result = estimator.finish(time.perf_counter() - t0, sim.episode.obs_true_id)
    extra = {
        # a replay starts at episode.initial_pose (the settled pose); so did the closed loop
        # only if the simulator called estimator.start
        "filter_initial_pose": (estimator.initial_pose if closed
                                else sim.episode.initial_pose).tolist(),
        "waypoints_reached": bool(sim.waypoints_reached),
        "waypoints_visited": int(sim.waypoints_visited),
        "waypoints_total": int(sim.waypoints_total),
        "landmark_contacts": int(sim.landmark_contacts),
        "landmarks_touched": [int(i) for i in sim.landmarks_touched],
        "physics_wall_s": float(sim.physics_wall_s),
        "sensing_wall_s": float(sim.sensing_wall_s),
        "control_wall_s": float(sim.control_wall_s),
    }
    return sim.episode, result, extra


def _world_name(episode: Episode, path: Path) -> str:
    world = episode.meta.get("world")
    if isinstance(world, dict) and world.get("name"):
        return str(world["name"])
    return str(episode.meta.get("world_name") or path.stem)


def _write_episode(episode: Episode, out: Path, source: Path | None) -> None:
    target = out / "episode.npz"
    if source is not None and target.exists() and os.path.samefile(source, target):
        return  # replaying the episode of this very directory: it is already there
    save_episode(episode, target)


def _summary(metrics: dict, out: Path) -> str:
    head = (f"{metrics['variant']} on {metrics['world']}, seed {metrics['seed']}, "
            f"{metrics['particles']} particles ({metrics['mode']})")
    lines = [head]
    for key, fmt in SUMMARY_KEYS:
        value = metrics.get(key)
        if value is None:
            continue
        lines.append(f"  {key:<26}{fmt.format(value)}")
    lines.append(f"output: {out}")
    return "\n".join(lines)


def run(cfg, output_dir: str | os.PathLike, overrides: Iterable[str] = ()) -> dict:
    """Run the experiment ``cfg`` describes and write its files into ``output_dir``.

    Parameters
    ----------
    cfg : a config composed from ``conf/config.yaml`` (see :mod:`testbed.app.config`)
    output_dir : created if missing
    overrides : the command line's overrides (decide a replay's estimator noise)

    Returns
    -------
    the metrics written to ``metrics.json``.
    """
    t_start = time.perf_counter()
    s = build_settings(cfg, overrides)
    ev = evidence.options(cfg, s.seed)
    keys, cache_info = (None, None), CacheInfo("not-simulated")
    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    if s.dataset is not None:
        episode = episode_from_dataset(s.dataset)
        result = None
        extra = {"filter_initial_pose": episode.initial_pose.tolist()}
        world_name = str(episode.meta.get("world_name") or s.dataset.get("name"))
        steer_by = None
    elif s.episode is not None:
        episode = load_episode(s.episode)
        result = None
        # the recording's closed-loop outcome, when the simulator recorded one
        extra = {k: episode.meta[k] for k in REPLAYED_META if k in episode.meta}
        extra["filter_initial_pose"] = episode.initial_pose.tolist()
        world_name = _world_name(episode, s.episode)
        steer_by = episode.meta.get("config", {}).get("sim", {}).get("steer_by")
    else:
        episode, result, extra, cache_info = cached_simulation(
            s, lambda s_: _simulate(s_, ev.filter_seed), ev.cache, ev.cache_dir)
        keys = (simulation_key(s), condition_key(s))
        world_name, steer_by = s.world.name, s.sim.steer_by
    _write_episode(episode, out, s.episode)

    # a simulated episode records the config's noise: only a replay or a recorded dataset may
    # take the episode's
    recorded = s.episode is not None or s.dataset is not None
    nominal, (odo_cov, obs_cov), sources = assumed_noise(s, episode if recorded else None)
    if result is None:
        spec = dict(s.variant)
        for key, cov in zip(("odometry_cov", "observation_cov"), nominal, strict=True):
            if spec.get(key) is None:
                spec[key] = cov.tolist()
        if s.record_weights:
            spec["record_weights"] = True
        bar = _Bar(_progress_enabled(s.progress), episode.n_steps,
                   f"filtering with {spec.get('name')}")
        cpu0 = time.process_time()
        try:
            result = run_variant(episode, spec, ev.filter_seed, progress=bar.callback)
        finally:
            bar.close()
        extra["filter_cpu_us_per_step"] = evidence.cpu_us_per_step(cpu0, episode)
    metrics = {
        "variant": result.variant,
        "world": world_name,
        "seed": s.seed,
        "particles": int(result.particles),
        "mode": "dataset" if s.dataset is not None else (
            "replay" if s.episode is not None else "simulate"
        ),
        "episode": str(s.episode) if s.episode is not None else None,
        "steer_by": steer_by,
    }
    metrics.update(evaluate(result, episode))
    metrics["seed"] = s.seed  # evaluate() reports the filter's seed
    metrics.update(evidence.identity_metrics(episode, keys, ev, cache_info.status))
    metrics.update(posterior_reference.reference_metrics(episode, result, nominal, ev,
                                                         metrics["mode"]))
    metrics.update(extra)
    metrics.update({
        "estimator_noise_source": sources,
        "estimator_odometry_std": np.sqrt(np.diag(odo_cov)).tolist(),
        "estimator_observation_std": np.sqrt(np.diag(obs_cov)).tolist(),
        "total_wall_s": time.perf_counter() - t_start,
    })
    outputs.write_metrics(out / "metrics.json", metrics)
    _write_tables(out, result, episode)
    evidence.write_nees_csv(out / "nees.csv", result, episode)
    if s.record_weights:
        _write_weights(out, result, s.plots)
    if s.plots:
        _write_plots(out, result, episode, s, metrics)
    print(_summary(metrics, out))
    print(cache_info.line())
    if posterior_reference.describe(metrics):
        print(posterior_reference.describe(metrics))
    return metrics


def _write_tables(out: Path, result: RunResult, episode: Episode) -> None:
    t = episode.control_t
    outputs.write_trajectory_csv(out / "trajectory.csv", t, result.pose_mean, result.pose_cov,
                                 episode.truth_pose)
    outputs.write_landmarks_csv(out / "landmarks.csv", episode.landmark_ids, episode.landmarks,
                                result.landmark_ids, result.landmark_mean, result.landmark_cov)
    outputs.write_tum(out / "estimate.tum", t, result.pose_mean)
    if episode.truth_pose is not None:
        outputs.write_tum(out / "groundtruth.tum", t, episode.truth_pose)


def _write_weights(out: Path, result: RunResult, plots: bool) -> None:
    """``weights.npz`` (every epoch's log weights before and after each stage) and its plot."""
    from hybridslam.soft import weights_record_arrays

    arrays = weights_record_arrays(result.extras)
    with outputs.atomic_writer(out / "weights.npz", "wb") as fh:
        np.savez_compressed(fh, **arrays)
    if plots:
        from .plots_weights import plot_weights

        plot_weights(out / "weights.png", arrays, title=f"{result.variant}: weights per stage")


def _write_plots(out: Path, result, episode, s: Settings, metrics: dict) -> None:
    from . import plots

    title = (f"{metrics['variant']} on {metrics['world']} (seed {metrics['seed']}, "
             f"M = {metrics['particles']})")
    waypoints = s.world.waypoints if s.world is not None else None
    plots.plot_map(out / "map.png", result, episode, waypoints, title=title)
    threshold = s.filter_config.resample_threshold if s.filter_config is not None else None
    plots.plot_errors(out / "errors.png", result, episode, threshold, title=title)


def _one_line(err: BaseException) -> str:
    return " ".join(str(err).split())


@hydra.main(version_base="1.3", config_path=str(conf_dir(strict=False)), config_name="config")
def main(cfg) -> None:
    """Hydra entry point (``hybridslam-run``, ``python -m testbed.app.run``)."""
    hc = HydraConfig.get()
    try:
        run(cfg, hc.runtime.output_dir, hc.overrides.task)
    except HybridSlamError as err:
        print(f"hybridslam-run: error: {_one_line(err)}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
