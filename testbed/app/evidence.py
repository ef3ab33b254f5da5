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
same without the seed), ``filter_seed`` and ``cache``; :func:`provenance` the code that made
the run (``filter_code_version``, ``git_commit``, ``git_dirty``). A replayed or cached run
also records ``filter_cpu_us_per_step`` (:func:`cpu_us_per_step`). :func:`write_nees_csv`
writes ``nees.csv``, the pose and position NEES at every ``stride``-th step (at most
:data:`NEES_ROWS` rows), for the report's NEES-over-time figure and its share of steps in the
chi-square band.
"""

from __future__ import annotations

import math
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hybridslam.checks import check_int
from hybridslam.identity import episode_sha256
from hybridslam.metrics import pose_nees, position_nees

from . import outputs

__all__ = ["NEES_ROWS", "EvidenceOptions", "git_provenance", "identity_metrics", "options",
           "provenance", "write_nees_csv"]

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


def provenance() -> dict:
    """What code made a run, so that a report can tell two sweeps' code apart:
    ``filter_code_version``, the digest of the filters' source that keys the posterior
    reference's cache (:func:`testbed.app.reference.filter_code_version`), and the git commit
    of the checkout the testbed runs from (:func:`git_provenance`)."""
    from .reference import filter_code_version

    return {"filter_code_version": filter_code_version(), **git_provenance()}


#: the checkout the testbed runs from, when it is one (testbed/app/evidence.py -> the root)
SOURCE_ROOT = Path(__file__).resolve().parents[2]


def git_provenance(root: Path = SOURCE_ROOT) -> dict:
    """``git_commit`` (HEAD) and ``git_dirty`` (tracked files edited since) of the git work
    tree whose top is ``root``; both None where ``root`` is no work tree's top (an installed
    package, which a surrounding repository must not be taken for), git is missing or fails:
    provenance never fails a run."""
    top = _git(root, "rev-parse", "--show-toplevel")
    commit = _git(root, "rev-parse", "HEAD")
    if top is None or commit is None or Path(top).resolve() != Path(root).resolve():
        return {"git_commit": None, "git_dirty": None}
    changes = _git(root, "status", "--porcelain", "--untracked-files=no")
    return {"git_commit": commit, "git_dirty": None if changes is None else bool(changes)}


def _git(root: Path, *args: str) -> str | None:
    """``git -C root ARGS``' output, stripped, or None where it cannot be had."""
    try:
        # --no-optional-locks: `git status` would refresh the index under index.lock, and a
        # commit the user makes meanwhile would fail on the lock
        proc = subprocess.run(["git", "--no-optional-locks", "-C", str(root), *args],
                              capture_output=True, text=True, timeout=10, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return proc.stdout.strip() if proc.returncode == 0 else None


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
