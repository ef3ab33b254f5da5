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

import dataclasses
import os
import signal
import sys
import time
from collections.abc import Iterable
from pathlib import Path

import hydra
import numpy as np
from hydra.core.hydra_config import HydraConfig
from omegaconf import OmegaConf

from hybridslam.episode import Episode, save_episode
from hybridslam.errors import HybridSlamError
from hybridslam.evaluation import evaluate
from hybridslam.result import RunResult
from hybridslam.variants import run_variant
from hybridslam.warmup import CompileAhead

from . import evidence, outputs, viz
from . import reference as posterior_reference
from .cache import CacheInfo
from .config import Settings, build_settings
from .noise import assumed_noise
from .paths import conf_dir
from .preflight import require_memory
from .progress import Bar, progress_enabled
from .rundir import (
    Interrupted,
    RunFolder,
    install_signal_handlers,
    job_identity,
    mark_unstarted,
    raise_pending,
    read_status,
    remove_unstarted,
    signal_of,
)
from .sources import SOURCES

__all__ = ["EXIT_INCOMPLETE", "incomplete_reasons", "main", "run", "world_arguments"]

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


def _summary(metrics: dict, out: Path, particle_filter: bool = True) -> str:
    """The summary printed at a run's end; a baseline (``particle_filter=False``: dead
    reckoning, EKF-SLAM, smoothing, whose ``particles`` is 1) names no particle count."""
    count = f", {metrics['particles']} particles" if particle_filter else ""
    head = (f"{metrics['variant']} on {metrics['world']}, seed {metrics['seed']}{count} "
            f"({metrics['mode']})")
    lines = [head]
    for key, fmt in SUMMARY_KEYS:
        value = metrics.get(key)
        if value is None:
            continue
        lines.append(f"  {key:<26}{fmt.format(value)}")
    lines.append(f"output: {out}")
    return "\n".join(lines)


#: exit status of a run that finished but is ``incomplete`` (metrics.json ``status``)
EXIT_INCOMPLETE = 3


def incomplete_reasons(metrics: dict) -> list[str]:
    """Why a simulated run did not do what it was set to: a timeout before its waypoints, time
    in contact with a landmark. Empty for a complete run, for replays and datasets (whose
    recorded outcome is the recording's) and for a navigation run (``task=navigate``), whose
    missed goals and collisions are what it measures (goal_share, collision_events): leaving
    such runs out of a report would keep only the estimators' successes."""
    reasons = []
    if metrics.get("mode") not in ("simulate", "kinematic") or "goals_total" in metrics:
        return reasons
    if metrics.get("waypoints_reached") is False:
        visited = metrics.get("waypoints_visited")  # None: the kinematic source does not count
        reasons.append(f"timed out (sim.max_duration_s) after "
                       f"{'some' if visited is None else visited} "
                       f"of {metrics.get('waypoints_total')} waypoints")
    if metrics.get("landmark_contacts"):
        reasons.append(f"{metrics['landmark_contacts']} step(s) in contact with landmark(s) "
                       f"{metrics.get('landmarks_touched')}")
    return reasons


def _landmark_count(s: Settings, episode: Episode | None) -> int:
    if episode is None:
        return len(s.world.landmarks) if s.world is not None else 0
    ids = episode.landmark_ids if episode.landmark_ids is not None else episode.obs_true_id
    if ids is None:
        ids = episode.obs_id
    n = len(np.unique(ids))
    # unknown association: every observation may start a landmark, but not more than 4N do
    return n if s.filter_config is None or s.filter_config.association == "known" else 4 * n


def _require_memory(s: Settings, episode: Episode | None) -> None:
    if s.filter_config is not None:
        require_memory(s.filter_config.particles, _landmark_count(s, episode),
                     s.filter_config.association == "unknown")


def run(cfg, output_dir: str | os.PathLike, overrides: Iterable[str] = ()) -> dict:
    """Run the experiment ``cfg`` describes and write its files into ``output_dir``.

    The settings are checked first (:func:`~testbed.app.config.build_settings`, the memory the
    filter needs, :mod:`testbed.app.preflight`); a folder that holds a run already is refused
    unless ``overwrite`` or ``resume`` (:class:`~testbed.app.rundir.RunFolder`). The episode
    comes from the source of the run's mode (:data:`testbed.app.sources.SOURCES`: simulate,
    replay or dataset); unless the source ran the filter already (closed loop), the variant
    runs over it; then the metrics, tables and plots are written, and ``run_status.json``
    last. A run that fails before its work starts leaves no folder.

    Parameters
    ----------
    cfg : a config composed from ``conf/config.yaml`` (see :mod:`testbed.app.config`)
    output_dir : created if missing
    overrides : the command line's overrides (decide a replay's estimator noise)

    Returns
    -------
    the metrics written to ``metrics.json`` (``status``: ``complete`` or ``incomplete``, with
    ``incomplete_reasons``); a resumed run that was finished already returns its metrics.
    """
    t_start = time.perf_counter()
    s = build_settings(cfg, overrides)
    ev = evidence.options(cfg, s.seed)
    out = Path(output_dir)
    keep = [s.episode] if s.episode is not None and s.episode.exists() else []
    job = job_identity(OmegaConf.to_container(cfg, resolve=True), overrides)
    folder = RunFolder(out, overwrite=s.overwrite, resume=s.resume, keep=keep, job=job)
    if folder.skip:
        print(f"skipped (finished already): {out}")
        return outputs.read_metrics(out / "metrics.json")
    with folder.guard():
        if s.mode == "simulate":
            _require_memory(s, None)
            folder.start()
        return _run(s, ev, out, folder, t_start)


def _run(s: Settings, ev, out: Path, folder: RunFolder, t_start: float) -> dict:
    """The run after its checks; ``ev``: the evidence options (:mod:`testbed.app.evidence`)."""
    # the snapshots of the animation / Rerun recording: a closed loop filters while it
    # simulates, so its collector exists first (a source that does not filter ignores it)
    snap = viz.snapshot_collector(s) if s.mode == "simulate" else None
    # a fresh install's kernels compile on the other core while the physics runs (open loop:
    # a closed loop filters as it simulates)
    ahead = CompileAhead(s.variant, enabled=s.compile_ahead and s.mode == "simulate"
                         and s.sim.steer_by != "estimate")
    try:
        src = SOURCES[s.mode](s, [snap] if snap else [], ev)
    except BaseException:
        ahead.stop()
        raise
    ahead.wait()
    cache_info = src.cache or CacheInfo("not-simulated")
    episode, result = src.episode, src.result
    if not folder.started:  # a recording was loaded: check it fits before filtering
        _require_memory(s, episode)
        folder.start()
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
    metrics.update(evidence.provenance())  # the code that made it, for the reports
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
        # what a report must not pool across: the simulated noise (None for recordings)
        "sim_noise": None if src.recorded else dataclasses.asdict(s.noise),
    })
    reasons = incomplete_reasons(metrics)
    metrics["status"] = "incomplete" if reasons else "complete"
    metrics["incomplete_reasons"] = reasons
    metrics["total_wall_s"] = time.perf_counter() - t_start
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
        viz.write(out, s, result, episode, snap, progress=progress_enabled(s.progress),
                  navigator=None if nav_record is None else nav_record["navigator"])
    folder.mark(metrics["status"], reasons=reasons)  # last: the run's outputs are complete
    print(_summary(metrics, out, particle_filter=s.filter_config is not None))
    print(cache_info.line())
    if posterior_reference.describe(metrics):
        print(posterior_reference.describe(metrics))
    if reasons:
        print(f"incomplete: {'; '.join(reasons)}", file=sys.stderr)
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

    count = f", M = {metrics['particles']}" if s.filter_config is not None else ""
    title = f"{metrics['variant']} on {metrics['world']} (seed {metrics['seed']}{count})"
    waypoints = s.world.waypoints if s.world is not None else None
    plots.plot_map(out / "map.png", result, episode, waypoints, title=title)
    threshold = s.filter_config.resample_threshold if s.filter_config is not None else None
    plots.plot_errors(out / "errors.png", result, episode, threshold, title=title)


def _one_line(err: BaseException) -> str:
    return " ".join(str(err).split())


#: sweep jobs that ended incomplete in this process (a sweep goes on; main exits 3 at its end)
_INCOMPLETE: list[str] = []


@hydra.main(version_base="1.3", config_path=str(conf_dir(strict=False)), config_name="config")
def hydra_main(cfg) -> None:
    """Hydra's task function: one run (one job of a sweep)."""
    from hydra.types import RunMode

    hc = HydraConfig.get()
    try:
        metrics = run(cfg, hc.runtime.output_dir, hc.overrides.task)
    except HybridSlamError as err:
        if hc.mode == RunMode.MULTIRUN:  # its folder, if it holds no run, is marked failed
            mark_unstarted(hc.runtime.output_dir, _one_line(err), hc.overrides.task)
        elif read_status(hc.runtime.output_dir) is None:
            remove_unstarted(hc.runtime.output_dir)  # the folder Hydra made for nothing
        print(f"hybridslam-run: error: {_one_line(err)}", file=sys.stderr)
        sys.exit(2)
    if metrics.get("status") == "incomplete":
        if hc.mode == RunMode.MULTIRUN:
            _INCOMPLETE.append(str(hc.runtime.output_dir))
        else:
            sys.exit(EXIT_INCOMPLETE)


_WORLD_SUFFIXES = (".yaml", ".yml")


def world_arguments(argv: list[str]) -> list[str]:
    """The command line with ``world=PATH.yaml`` (or a sweep ``world=a.yaml,b.yaml``) turned
    into ``world_file=...``: Hydra reads ``world=X`` as an option of the config group
    ``world``, and a group option cannot be a file path, so the app routes a value that ends
    in ``.yaml`` / ``.yml`` to the ``world_file`` key, whose file is read as data with
    ``yaml.safe_load`` (never composed by Hydra, so it cannot carry Hydra directives).
    Names of the group (``world=simple``) stay as they are."""
    out = []
    for arg in argv:
        key, sep, value = arg.partition("=")
        parts = value.split(",")
        if (sep and key in ("world", "+world")
                and all(p.strip().endswith(_WORLD_SUFFIXES) for p in parts)):
            out.append(f"world_file={value}")
        else:
            out.append(arg)
    return out


def main() -> None:
    """``hybridslam-run`` (``python -m testbed.app.run``): ``world=PATH.yaml`` becomes
    ``world_file=PATH.yaml`` (:func:`world_arguments`), then Hydra runs :func:`hydra_main`.

    Exit status: 0 a complete run (or sweep); 2 bad input (one line on stderr, before any
    work); 3 a run (or some job of a sweep) ``incomplete``; 130 / 143 interrupted by SIGINT /
    SIGTERM (one line ``interrupted``; the job's folder is marked ``interrupted``)."""
    sys.argv = [sys.argv[0], *world_arguments(sys.argv[1:])]
    install_signal_handlers()
    try:
        hydra_main()
        raise_pending()  # one whose exception a finaliser dropped after the last job's check
    except (KeyboardInterrupt, Interrupted) as err:
        signum = signal_of(err)
        print(f"hybridslam-run: interrupted ({signal.Signals(signum).name})", file=sys.stderr)
        sys.exit(128 + signum)
    if _INCOMPLETE:
        print(f"hybridslam-run: {len(_INCOMPLETE)} job(s) incomplete: "
              f"{', '.join(_INCOMPLETE)}", file=sys.stderr)
        sys.exit(EXIT_INCOMPLETE)


if __name__ == "__main__":
    main()
