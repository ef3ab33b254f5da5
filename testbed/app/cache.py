"""Record once, replay many: the episode cache of ``hybridslam-run`` (``cache=true``).

A sweep runs many variants (and filter seeds) on the same simulated episode; the physics is
most of a run's wall time. With ``cache=true`` the first run of an :func:`episode key
<simulation_key>` simulates and stores the episode under ``cache_dir``; every later run of that
key loads it instead.

- **Key.** :func:`hybridslam.identity.episode_key` of exactly what decides the simulation
  (:func:`simulation_config`: the world after loading, robot, sensor, simulated noise, sim,
  controller, seed) and :data:`testbed.sim.version.SIM_VERSION` (which changes with the
  simulator's source). The estimator's assumptions (``noise.filter_*``), the variant and the
  filter seed are not part of it.
- **Never stale.** A file is used only if its recorded key equals the wanted key and its arrays
  hash to the recorded ``episode_sha256``; anything else (absent, unreadable, other key,
  corrupt) is a miss, and the miss overwrites it.
- **Parallel writers.** Files are written to a unique temporary name beside the target and
  moved onto it with ``os.replace`` (atomic on one file system), so a reader sees the old file
  or the new one, never half of one. Jobs of the same key also take an exclusive ``flock`` on
  ``KEY.lock`` while they look up or simulate, so that parallel jobs simulate a key once (the
  others wait and then hit); without ``fcntl`` (not POSIX) they may simulate twice, harmlessly.
- **Closed loop** (``sim.steer_by=estimate``) is never cached: the episode depends on the
  filter steering the robot. The run says so.

Layout: ``cache_dir/episodes/KEY[:2]/KEY.npz`` (and the reference estimates beside them, see
:mod:`testbed.app.reference`). ``cache_dir`` defaults to ``$HYBRIDSLAM_CACHE_DIR`` or the
user's cache directory (``platformdirs.user_cache_dir("hybridslam")``, on Linux
``$XDG_CACHE_HOME/hybridslam`` or ``~/.cache/hybridslam``). Deleting it is always safe.
"""

from __future__ import annotations

import contextlib
import json
import os
import time
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from hybridslam.episode import Episode, load_episode
from hybridslam.errors import HybridSlamError
from hybridslam.identity import episode_key, episode_sha256

from . import outputs

try:  # POSIX
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None

__all__ = ["CacheInfo", "EpisodeCache", "cache_root", "cached_simulation", "condition_key",
           "simulation_config", "simulation_key", "world_condition"]

#: keys of the simulator's outcome that a cached episode carries, so that a hit reports them
OUTCOME_KEYS = ("waypoints_reached", "waypoints_visited", "waypoints_total",
                "landmark_contacts", "landmarks_touched", "faults")
WALL_KEYS = ("physics_wall_s", "sensing_wall_s", "control_wall_s")


def cache_root(setting=None) -> Path:
    """The cache directory: ``setting`` if given, else ``$HYBRIDSLAM_CACHE_DIR``, else the user's
    cache directory (``platformdirs.user_cache_dir("hybridslam")``)."""
    if setting not in (None, ""):
        return Path(os.path.expanduser(str(setting)))
    env = os.environ.get("HYBRIDSLAM_CACHE_DIR")
    if env:
        return Path(os.path.expanduser(env))
    import platformdirs

    return Path(platformdirs.user_cache_dir("hybridslam", appauthor=False))


#: generator keys that pick one draw of a random world, not the kind of world it is
_DRAW_KEYS = ("seed", "attempt")


def simulation_config(s, with_seed: bool = True) -> dict:
    """What decides a simulated episode, from the run's :class:`~testbed.app.config.Settings`.

    The world's ``source`` (a path) and ``generator`` (provenance of a random world, whose
    landmarks are included anyway), its ``goals`` unless a task drives to them, and
    ``sim.gui`` do not change the episode and are left out.
    A navigation run (``task``) adds the task and the planner, which steer it; active faults
    (``faults``, which change the odometry, the scans and even the robot's pose) are added too,
    so a clean run's key is what it was before faults existed.

    ``with_seed=False`` gives the *condition*: everything but the seeds, so that replicates
    pool. A random world (one with a ``generator``) is then its generator's parameters without
    its seed: each draw of a ``forest`` is a replicate of the condition "a forest of this kind".
    """
    navigating = getattr(s, "task", None) is not None
    if not with_seed and getattr(s.world, "generator", None):
        world = world_condition(s.world)
    else:
        world = {f.name: getattr(s.world, f.name) for f in fields(s.world)
                 if f.name not in ("source", "generator")}
    if not navigating:  # only a navigation task drives to the goals
        world.pop("goals", None)
    sim = {f.name: getattr(s.sim, f.name) for f in fields(s.sim) if f.name != "gui"}
    out = {"world": world, "robot": s.robot, "sensor": s.sensor, "noise": s.noise, "sim": sim,
           "controller": s.controller}
    if navigating:
        out["task"] = s.task
        out["planner"] = s.planner
    if getattr(s, "faults", None) is not None:  # None unless a fault is active
        out["faults"] = s.faults
    if with_seed:
        out["seed"] = s.seed
    return out


def world_condition(world) -> dict:
    """A generated world's condition: its generator's parameters without the draw
    (:data:`_DRAW_KEYS`) and every field of the world that no draw decides (name, loops,
    landmark radius and height, start pose, and waypoints given rather than drawn), so that two
    worlds of one kind pool and worlds of two kinds never do."""
    gen = world.generator
    out = {k: v for k, v in gen.items() if k not in _DRAW_KEYS}
    drawn = {"landmarks", "landmark_ids", "goals", "source", "generator"}
    if not gen.get("waypoints_given"):
        drawn.add("waypoints")
    out.update({f.name: getattr(world, f.name) for f in fields(world) if f.name not in drawn})
    return out


def simulation_key(s) -> str:
    """The episode key of the run's simulation (:func:`hybridslam.identity.episode_key`)."""
    from ..sim.version import SIM_VERSION

    return episode_key(simulation_config(s), SIM_VERSION)


def condition_key(s) -> str:
    """The key of everything but the seed: runs of one condition (world, noise, ...) on
    different seeds share it; the report never pools runs of different conditions."""
    from ..sim.version import SIM_VERSION

    return episode_key(simulation_config(s, with_seed=False), SIM_VERSION)


class EpisodeCache:
    """Episodes stored by key below ``root`` (see the module docstring)."""

    def __init__(self, root):
        self.root = Path(root)

    def path(self, key: str) -> Path:
        return self.root / "episodes" / key[:2] / f"{key}.npz"

    @contextlib.contextmanager
    def lock(self, key: str):
        """An exclusive lock on ``key`` (a no-op without ``fcntl``)."""
        path = self.path(key).with_suffix(".lock")
        path.parent.mkdir(parents=True, exist_ok=True)
        if fcntl is None:  # pragma: no cover
            yield
            return
        with open(path, "a") as fh:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(fh.fileno(), fcntl.LOCK_UN)

    def load(self, key: str) -> Episode | None:
        """The stored episode of ``key``, or None (absent, unreadable, other key, corrupt)."""
        path = self.path(key)
        if not path.is_file():
            return None
        try:
            episode = load_episode(path)
        except HybridSlamError:
            return None
        meta = episode.meta
        if meta.get("episode_key") != key or meta.get("episode_sha256") != episode_sha256(
                episode):
            return None
        return episode

    def store(self, key: str, episode: Episode) -> Path:
        """Write ``episode`` under ``key`` atomically (unique temporary name, then rename)."""
        path = self.path(key)
        path.parent.mkdir(parents=True, exist_ok=True)
        meta = dict(episode.meta, episode_key=key, episode_sha256=episode_sha256(episode))
        arrays = dict(episode.arrays(), meta_json=np.array(json.dumps(meta, default=str)))
        with outputs.atomic_writer(path, "wb") as fh:
            np.savez_compressed(fh, **arrays)
        return path


@dataclass
class CacheInfo:
    """What the cache did for one run: ``status`` is ``off``, ``hit``, ``miss``,
    ``closed-loop`` (never cached) or ``not-simulated`` (replay, dataset)."""

    status: str
    path: str | None = None
    saved_wall_s: float | None = None

    def line(self) -> str:
        """The line the run prints."""
        if self.status == "hit":
            return (f"episode cache: hit {self.path} (simulation of {self.saved_wall_s:.2f} s "
                    "skipped)")
        if self.status == "miss":
            return f"episode cache: miss, simulated and stored {self.path}"
        if self.status == "closed-loop":
            return ("episode cache: not used: a closed loop (sim.steer_by=estimate) depends on "
                    "the filter, so its episode is never cached")
        return f"episode cache: {self.status}"


def cached_simulation(s, simulate, enabled: bool, root=None, keys=None):
    """``simulate(s) -> (episode, result, extra)`` through the cache.

    ``keys``: ``(episode_key, condition_key)`` of another generator (the kinematic source,
    :mod:`testbed.app.kinematic`); default: the physics simulation's.

    Returns ``(episode, result, extra, CacheInfo)``. On a hit ``extra`` holds the stored
    simulator outcome (waypoints, contacts) and zero physics/sensing/control wall times (none
    was spent); ``CacheInfo.saved_wall_s`` is the wall time the original simulation took.
    """
    key, cond = keys if keys is not None else (simulation_key(s), condition_key(s))

    def fresh():
        episode, result, extra = simulate(s)
        # provenance for a later replay of the file (the arrays, and so the hash, are untouched)
        episode.meta.update(episode_key=key, condition_key=cond)
        return episode, result, extra

    if s.sim.steer_by == "estimate" or getattr(s, "task", None) is not None:
        # the filter (closed loop) or the planner (task=navigate) shaped the episode
        return (*fresh(), CacheInfo("closed-loop" if enabled else "off"))
    if not enabled:
        return (*fresh(), CacheInfo("off"))
    cache = EpisodeCache(cache_root(root))
    with cache.lock(key):
        episode = cache.load(key)
        if episode is not None:
            outcome = episode.meta.get("sim_outcome", {})
            extra = {"filter_initial_pose": episode.initial_pose.tolist(), **outcome,
                     **dict.fromkeys(WALL_KEYS, 0.0)}
            saved = float(episode.meta.get("sim_wall_s", float("nan")))
            extra["simulation_skipped_wall_s"] = saved
            return episode, None, extra, CacheInfo("hit", str(cache.path(key)), saved)
        t0 = time.perf_counter()
        episode, result, extra = fresh()
        episode.meta["sim_outcome"] = {k: extra[k] for k in OUTCOME_KEYS if k in extra}
        episode.meta["sim_wall_s"] = time.perf_counter() - t0
        path = cache.store(key, episode)
        return episode, result, extra, CacheInfo("miss", str(path))
