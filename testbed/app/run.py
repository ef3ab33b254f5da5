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

import os
import sys
import time
from collections.abc import Iterable
from pathlib import Path

import hydra
import numpy as np
from hydra.core.hydra_config import HydraConfig

from hybridslam.episode import Episode, save_episode
from hybridslam.errors import HybridSlamError
from hybridslam.evaluation import evaluate
from hybridslam.result import RunResult
from hybridslam.variants import run_variant

from . import evidence, outputs, viz
from . import reference as posterior_reference
from .cache import CacheInfo
from .config import Settings, build_settings
from .noise import assumed_noise
from .paths import conf_dir
from .progress import Bar, progress_enabled
from .sources import SOURCES

__all__ = ["main", "run"]

SUMMARY_KEYS = (
    ("steps", "{:d}"), ("sim_time_s", "{:.1f}"), ("rmse_pose_m", "{:.3f}"),
    ("rmse_landmarks_m", "{:.3f}"), ("rmse_pose_aligned_m", "{:.3f}"),
    ("rmse_landmarks_aligned_m", "{:.3f}"), ("landmarks_mapped", "{:d}"),
    ("nees_pose_mean", "{:.3g}"), ("nees_pose_median", "{:.3g}"), ("neff_mean", "{:.1f}"),
    ("resamples", "{:d}"),
    ("ancestors_final", "{:d}"), ("waypoints_reached", "{}"), ("landmark_contacts", "{}"),
    ("goals_reached", "{:d}"), ("collision_events", "{:d}"), ("min_clearance_m", "{:.2f}"),
    ("path_length_ratio", "{:.3f}"), ("replans", "{:d}"), ("planning_wall_s", "{:.2f}"),
    ("physics_wall_s", "{:.2f}"), ("sensing_wall_s", "{:.2f}"), ("filter_wall_s", "{:.2f}"),
    ("total_wall_s", "{:.2f}"),
)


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

    The episode comes from the source of the run's mode (:data:`testbed.app.sources.SOURCES`:
    simulate, replay or dataset); unless the source ran the filter already (closed loop), the
    variant runs over it; then the metrics, tables and plots are written.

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
    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    # the snapshots of the animation / Rerun recording: a closed loop filters while it
    # simulates, so its collector exists first (a source that does not filter ignores it)
    snap = viz.snapshot_collector(s) if s.mode == "simulate" else None
    src = SOURCES[s.mode](s, [snap] if snap else [], ev)
    cache_info = src.cache or CacheInfo("not-simulated")
    episode, result = src.episode, src.result
    _write_episode(episode, out, s.episode)

    nominal, (odo_cov, obs_cov), sources = assumed_noise(s, episode if src.recorded else None)
    if result is None:
        spec = dict(s.variant)
        for key, cov in zip(("odometry_cov", "observation_cov"), nominal, strict=True):
            if spec.get(key) is None:
                spec[key] = cov.tolist()
        if s.record_weights:
            spec["record_weights"] = True
        bar = Bar(progress_enabled(s.progress), episode.n_steps,
                  f"filtering with {spec.get('name')}")
        snap = viz.snapshot_collector(s, episode)
        cpu0 = time.process_time()
        try:
            result = run_variant(episode, spec, ev.filter_seed, progress=bar.callback,
                                 collect=[snap] if snap else [])
        finally:
            bar.close()
        filter_cpu = {"filter_cpu_us_per_step": evidence.cpu_us_per_step(cpu0, episode)}
    else:
        filter_cpu = {}
    metrics = {
        "variant": result.variant,
        "world": src.world_name,
        "seed": s.seed,
        "particles": int(result.particles),
        "mode": s.mode,
        "episode": str(s.episode) if s.episode is not None else None,
        "steer_by": src.steer_by,
    }
    metrics.update(evaluate(result, episode))
    metrics["seed"] = s.seed  # evaluate() reports the filter's seed
    metrics.update(evidence.identity_metrics(episode, src.keys, ev, cache_info.status))
    metrics.update(posterior_reference.reference_metrics(episode, result, nominal, ev,
                                                         metrics["mode"]))
    metrics.update(filter_cpu)
    extra = dict(src.extra)
    nav_record = extra.pop("_nav", None)  # task=navigate: what the plot and plans.json need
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
    if nav_record is not None:
        from .navigation import write_navigation

        write_navigation(out, nav_record, episode, s.world, s.plots,
                         f"{metrics['variant']} navigating {metrics['world']} "
                         f"(seed {metrics['seed']}, steer by {src.steer_by})")
    if snap is not None:
        viz.write(out, s, result, episode, snap, progress=progress_enabled(s.progress))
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

    arrays = weights_record_arrays(result)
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
