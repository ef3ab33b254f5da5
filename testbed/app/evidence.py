"""What a run records so that sweeps can be trusted: identity, filter seed, cache, NEES series.

The app's options of this layer (``conf/config.yaml``)::

    filter_seed: null          # the filter's seed; null = seed (the episode's)
    cache: false               # the episode cache (testbed.app.cache); presets turn it on
    cache_dir: null            # null = $HYBRIDSLAM_CACHE_DIR or the user's cache directory
    reference: false           # the posterior reference (testbed.app.reference)
    reference_particles: 10000
    reference_seed: 0
    reference_runs: 1          # R >= 2 pools R runs and measures the reference's own error

:func:`identity_metrics` gives the keys every ``metrics.json`` carries for the report:
``episode_sha256`` (the data the filter saw), ``episode_key`` (the config that made it; None
for a recorded dataset or a replayed file that does not record one), ``condition_key`` (the
same without the seed), ``filter_seed`` and ``cache``. A replayed or cached run also records
``filter_cpu_us_per_step`` (:func:`cpu_us_per_step`). :func:`write_nees_csv` writes
``nees.csv``, the pose and position NEES at every ``stride``-th step (at most
:data:`NEES_ROWS` rows), for the report's NEES-over-time figure and its share of steps in
the chi-square band.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hybridslam.checks import check_int
from hybridslam.identity import episode_sha256
from hybridslam.metrics import pose_nees, position_nees

from . import outputs

__all__ = ["NEES_ROWS", "EvidenceOptions", "identity_metrics", "options", "write_nees_csv"]

NEES_ROWS = 1000


@dataclass(frozen=True)
class EvidenceOptions:
    """The checked options of this layer (see the module docstring)."""

    filter_seed: int
    cache: bool
    cache_dir: str | None
    reference: bool
    reference_particles: int
    reference_seed: int
    reference_runs: int


def options(cfg, seed: int) -> EvidenceOptions:
    """Read and check the options from the composed config; ``seed`` is the run's seed."""
    fs = cfg.get("filter_seed")
    filter_seed = seed if fs is None else check_int("config", "filter_seed", fs, lo=0)
    cache_dir = cfg.get("cache_dir")
    return EvidenceOptions(
        filter_seed=filter_seed,
        cache=bool(cfg.get("cache", False)),
        cache_dir=None if cache_dir in (None, "") else str(cache_dir),
        reference=bool(cfg.get("reference", False)),
        reference_particles=check_int("config", "reference_particles",
                                      cfg.get("reference_particles", 10_000), lo=1),
        reference_seed=check_int("config", "reference_seed", cfg.get("reference_seed", 0),
                                 lo=0),
        reference_runs=check_int("config", "reference_runs", cfg.get("reference_runs", 1),
                                 lo=1),
    )


def identity_metrics(episode, keys: tuple[str | None, str | None], opts: EvidenceOptions,
                     cache_status: str) -> dict:
    """The identity keys of ``metrics.json``; ``keys`` is ``(episode_key, condition_key)`` of a
    simulated run, else ``(None, None)`` (then whatever the episode file records is used)."""
    episode_key, condition = keys
    meta = episode.meta
    return {
        "episode_sha256": episode_sha256(episode),
        "episode_key": episode_key if episode_key is not None else meta.get("episode_key"),
        "condition_key": condition if condition is not None else meta.get("condition_key"),
        "filter_seed": int(opts.filter_seed),
        "cache": cache_status,
    }


def cpu_us_per_step(cpu0: float, episode) -> float:
    """CPU time of this process since ``cpu0`` (``time.process_time``) per control step [us]:
    the filter's cost without the wall-time noise of other jobs sharing the machine."""
    import time

    return 1e6 * (time.process_time() - cpu0) / max(episode.n_steps, 1)


def write_nees_csv(path: Path, result, episode) -> Path | None:
    """``nees.csv``: ``step,t,nees_pose,nees_position`` every ``stride``-th control step, with
    ``stride = ceil(K / NEES_ROWS)``; nothing without truth or covariances."""
    if episode.truth_pose is None or result.pose_cov is None:
        return None
    nees = pose_nees(result.pose_mean, result.pose_cov, episode.truth_pose)
    if not np.any(np.isfinite(nees)):
        return None
    pos = position_nees(result.pose_mean, result.pose_cov, episode.truth_pose)
    stride = max(1, math.ceil(episode.n_steps / NEES_ROWS))
    idx = np.arange(stride - 1, episode.n_steps, stride)

    def fmt(x):
        return "" if not np.isfinite(x) else f"{x:.6g}"

    def write(fh):
        fh.write("step,t,nees_pose,nees_position\n")
        for k in idx:
            fh.write(f"{k},{episode.control_t[k]:.6g},{fmt(nees[k])},{fmt(pos[k])}\n")

    return outputs.write_atomic(path, write)
