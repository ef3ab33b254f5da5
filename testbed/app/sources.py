"""Where a run's episode comes from: one table, :data:`SOURCES`, keyed by the run's mode.

=============  ===========================================  ===================================
mode           chosen by                                    the episode
=============  ===========================================  ===================================
``simulate``   neither ``episode`` nor ``dataset`` set       a pybullet simulation of ``world``
                                                            (closed loop: the filter steers)
``kinematic``  ``sim.engine=kinematic``                     the kinematic generator on ``world``
                                                            (:mod:`testbed.app.kinematic`)
``replay``     ``episode=PATH``                              a recorded ``.npz``
``dataset``    ``dataset=mrclam`` / ``dataset=victoria_park`` a recorded dataset's loader
=============  ===========================================  ===================================

Every source is a function ``Settings -> Sourced``: the episode, the closed loop's
:class:`~hybridslam.result.RunResult` (None: the app runs the variant over the episode), the
metrics the source adds, the world's name and ``steer_by``. A new source is one function and
one row of :data:`SOURCES`.

The ``dataset`` group (``conf/dataset/*.yaml``) names a loader of
:data:`hybridslam.datasets.DATASETS`; its keys are that loader's options dataclass
(:class:`~hybridslam.datasets.MrclamOptions`, ...), so a typo is an error naming the key, never a
silent default; the loaders check values and files (errors name the file and the line).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hybridslam.checks import from_mapping
from hybridslam.datasets import DATASETS
from hybridslam.episode import Episode, load_episode
from hybridslam.errors import ConfigError

from ..sim.estimator import ClosedLoopEstimator
from .noise import assumed_noise
from .progress import Bar, progress_enabled

__all__ = ["SOURCES", "Sourced", "episode_from_dataset"]

# what a replay reports of the recording's closed-loop outcome, when the simulator recorded one
REPLAYED_META = ("waypoints_reached", "waypoints_visited", "landmark_contacts")


@dataclass
class Sourced:
    """What an episode source gives the run.

    Attributes
    ----------
    episode : Episode
    result : RunResult or None
        The closed loop's filter result; None: the app runs the variant over ``episode``.
    extra : dict
        Metrics the source adds (``filter_initial_pose`` always).
    world_name : str
    steer_by : str or None
        ``truth`` / ``estimate`` of the simulation (recorded in a replay's episode), else None.
    recorded : bool
        The episode's own covariances may be the estimator's (replay, dataset); a simulated
        episode records the config's noise.
    cache, keys : what the episode cache did (:class:`testbed.app.cache.CacheInfo`) and the
        simulation's identity keys; None and ``(None, None)`` for a replay or a dataset
    """

    episode: Episode
    result: object | None
    extra: dict
    world_name: str
    steer_by: str | None
    recorded: bool
    cache: object = None  # testbed.app.cache.CacheInfo of a simulation, else None
    keys: tuple = (None, None)  # (episode_key, condition_key) of a simulation


def _expected_steps(s) -> int:
    """Control steps of the route at the set speed (the progress bar's total; a guess)."""
    w = s.world
    route = np.vstack([w.start_pose[:2], np.tile(w.waypoints, (w.loops, 1))])
    length = float(np.sum(np.hypot(*np.diff(route, axis=0).T)))
    cap = int(math.ceil(s.sim.max_duration_s * s.sim.control_hz))
    return max(1, min(cap, int(length / s.controller.speed * s.sim.control_hz)))


def from_simulation(s, collect=(), ev=None) -> Sourced:
    """Simulate ``s.world``, through the episode cache when ``ev.cache`` (the evidence options,
    :mod:`testbed.app.evidence`); in closed loop (``sim.steer_by=estimate``) the filter runs
    inside, with the extra collectors ``collect`` and the seed ``ev.filter_seed``, and nothing
    is cached."""
    from .cache import cached_simulation, condition_key, simulation_key

    seed = s.seed if ev is None else ev.filter_seed
    episode, result, extra, info = cached_simulation(
        s, lambda s_: _simulate(s_, collect, seed), ev is not None and ev.cache,
        None if ev is None else ev.cache_dir)
    return Sourced(episode, result, extra, s.world.name, s.sim.steer_by, recorded=False,
                   cache=info, keys=(simulation_key(s), condition_key(s)))


def _simulate(s, collect, filter_seed):
    """``(episode, closed-loop RunResult or None, extra metrics)`` of one simulation."""
    from ..sim.simulate import simulate

    closed = s.sim.steer_by == "estimate"
    estimator = None
    if closed:
        _, (odo_cov, obs_cov), _ = assumed_noise(s)
        # a baseline (no filter_config) applies its variant's noise keys itself
        variant = s.filter_config if s.filter_config is not None else s.variant
        estimator = ClosedLoopEstimator(variant, s.world.start_pose, odo_cov, obs_cov,
                                        filter_seed, collect=collect)
    navigator, sim_cfg = None, s.sim
    if s.task is not None:  # task=navigate (testbed/app/navigation.py)
        from .navigation import limited_sim, make_navigator

        navigator, sim_cfg = make_navigator(s, estimator), limited_sim(s)
    bar = Bar(progress_enabled(s.progress), _expected_steps(s), f"simulating {s.world.name}")
    t0 = time.perf_counter()
    try:
        sim = simulate(s.world, s.robot, s.sensor, s.noise, sim_cfg, s.seed, estimator=estimator,
                       progress=bar.callback, controller=s.controller, faults=s.faults,
                       navigator=navigator)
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
    if sim.faults is not None:
        extra["faults"] = sim.faults
    if navigator is not None:
        from .navigation import navigation_results

        extra.update(navigation_results(navigator, sim, s))
    return sim.episode, result, extra


def from_kinematic(s, collect=(), ev=None) -> Sourced:
    """Generate ``s.world``'s kinematic episode (:mod:`testbed.app.kinematic`), through the
    episode cache when ``ev.cache``, under a key of its own (it names the engine)."""
    from .cache import WALL_KEYS, cached_simulation
    from .kinematic import kinematic_episode, kinematic_key

    keys = kinematic_key(s)
    episode, _, extra, info = cached_simulation(
        s, kinematic_episode, ev is not None and ev.cache, None if ev is None else ev.cache_dir,
        keys=keys)
    # a hit reports the physics timers as zero; a kinematic episode has none
    extra = {k: v for k, v in extra.items() if k not in WALL_KEYS}
    extra["engine"] = "kinematic"
    return Sourced(episode, None, extra, s.world.name, "truth", recorded=False, cache=info,
                   keys=keys)


def _world_name(episode: Episode, path: Path) -> str:
    world = episode.meta.get("world")
    if isinstance(world, dict) and world.get("name"):
        return str(world["name"])
    return str(episode.meta.get("world_name") or path.stem)


def from_replay(s, collect=(), ev=None) -> Sourced:
    """Load the recorded episode ``s.episode`` (``invalid_readings``: drop or error)."""
    episode = load_episode(s.episode, invalid_readings=s.invalid_readings)
    extra = {k: episode.meta[k] for k in REPLAYED_META if k in episode.meta}
    extra["invalid_readings"] = episode.meta.get("invalid_readings")
    extra["filter_initial_pose"] = episode.initial_pose.tolist()
    steer_by = episode.meta.get("config", {}).get("sim", {}).get("steer_by")
    return Sourced(episode, None, extra, _world_name(episode, s.episode), steer_by,
                   recorded=True)


def from_dataset(s, collect=(), ev=None) -> Sourced:
    """Load the recorded dataset ``s.dataset`` names."""
    episode = episode_from_dataset(s.dataset, s.invalid_readings)
    extra = {"filter_initial_pose": episode.initial_pose.tolist(),
             "invalid_readings": episode.meta.get("invalid_readings")}
    if "load_report" in episode.meta:  # what the loader kept and dropped (MRCLAM's LoadReport)
        # without the folder, which names this machine (the config has the path given)
        extra["load_report"] = {k: v for k, v in episode.meta["load_report"].items()
                                if k != "dataset_dir"}
    world_name = str(episode.meta.get("world_name") or s.dataset.get("name"))
    return Sourced(episode, None, extra, world_name, None, recorded=True)


SOURCES: dict[str, Callable[..., Sourced]] = {
    "simulate": from_simulation,
    "kinematic": from_kinematic,
    "replay": from_replay,
    "dataset": from_dataset,
}


def _plain(cfg) -> dict:
    if cfg is None:
        return {}
    if not isinstance(cfg, Mapping) or type(cfg).__module__.startswith("omegaconf"):
        try:
            from omegaconf import OmegaConf

            return dict(OmegaConf.to_container(cfg, resolve=True))
        except (ImportError, ValueError) as err:
            raise ConfigError(f"dataset: expected a mapping, got {type(cfg).__name__}") from err
    return {str(k): v for k, v in cfg.items()}


def episode_from_dataset(cfg, invalid_readings: str = "drop") -> Episode:
    """The episode a ``dataset`` config (a mapping or DictConfig) describes; invalid readings
    are dropped (bridged) or refused (``invalid_readings``, :mod:`hybridslam.readings`).

    ``name`` picks the options class in :data:`hybridslam.datasets.DATASETS`; every other key
    is one of its fields (absent or null: the field's default). ``meta['world_name']`` names
    the source for the app's reports.
    """
    spec = _plain(cfg)
    name = spec.pop("name", None)
    if name not in DATASETS:
        raise ConfigError(f"dataset.name={name!r} is not one of {', '.join(DATASETS)}")
    if name == "mrclam" and spec.get("path") in (None, "", "???"):
        raise ConfigError("dataset.path is required for dataset=mrclam: a folder holding "
                          "dataset6/ (etc.) or a dataset folder")
    options = from_mapping(DATASETS[name], {k: v for k, v in spec.items() if v is not None},
                           f"dataset={name}")
    return options.load(invalid_readings=invalid_readings)
