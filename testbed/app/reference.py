"""The posterior reference of a run (``reference=true``): a large FastSLAM 1.0 on the same episode.

:func:`reference_metrics` runs :func:`hybridslam.reference.reference_variant` (FastSLAM 1.0,
``reference_particles`` particles; ``reference_runs`` runs, seeds ``reference_seed``,
``reference_seed + 1``, ...) once per episode and assumed noise, caches each run's estimate
beside the episode cache (``cache_dir/references/SHA[:2]/SHA.KEY.npz``, keyed by the episode's
``episode_sha256``, the reference's spec and seed, and :func:`filter_code_version`, so every
variant and filter seed of an episode shares it and an edit of the filter's code never serves
a reference the old code computed, while an edit of the scoring alone keeps it), and scores
the run's estimate against their pool (:func:`hybridslam.reference.posterior_distances`).
Formulas and validity: ``docs/metrics.md``.
"""

from __future__ import annotations

import hashlib
import time
from functools import lru_cache
from importlib import metadata
from pathlib import Path

import numpy as np

from hybridslam.errors import ConfigError
from hybridslam.identity import canonical_json, episode_sha256
from hybridslam.metrics import rmse_position
from hybridslam.reference import pool_references, posterior_distances, reference_variant
from hybridslam.variants import run_variant

from . import outputs
from .cache import EpisodeCache, cache_root

__all__ = ["SCORING_MODULES", "filter_code_version", "reference_estimate", "reference_metrics"]


#: modules of ``hybridslam`` that score an estimate and never run in a reference's computation
#: (``tests/test_identity_cache.py`` checks it: none executes during a reference run, none is
#: imported by one that does, none holds a compiled kernel). An edit of them (the scoring, the
#: statistics, the pooling) leaves the cached references valid; the reference's spec, which
#: ``reference.py`` defines, is in the key itself.
SCORING_MODULES = ("reference.py", "metrics.py", "stats.py", "evaluation.py")


@lru_cache(maxsize=1)
def filter_code_version() -> str:
    """What computes a reference: the sha256 (16 hex digits) of the names and bytes of every
    module of the ``hybridslam`` package but :data:`SCORING_MODULES`, with the numpy and numba
    versions. Like the episode cache's ``SIM_VERSION``, any edit of them (even a comment) makes
    a new key: a spurious miss costs one reference run, a stale hit a wrong distance in every
    run that reads it."""
    import hybridslam

    root = Path(hybridslam.__file__).resolve().parent
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        name = path.relative_to(root).as_posix()
        if name in SCORING_MODULES:
            continue
        h.update(name.encode())
        h.update(path.read_bytes())
    versions = []
    for package in ("numpy", "numba"):
        try:
            versions.append(f"{package}-{metadata.version(package)}")
        except metadata.PackageNotFoundError:
            versions.append(f"{package}-none")
    return "+".join([h.hexdigest()[:16], *versions])


def _load(path: Path, key: str):
    try:
        with np.load(path, allow_pickle=False) as data:
            if str(data["key"]) != key:
                return None
            return {name: data[name] for name in data.files}
    except (OSError, KeyError, ValueError):
        return None


def reference_estimate(episode, nominal_noise, particles: int, seed: int, use_cache: bool,
                       root=None):
    """``(arrays, status)``: the reference's ``pose_mean`` (K, 3), ``landmark_ids`` (L,),
    ``landmark_mean`` (L, 2), ``filter_wall_s``; ``status`` is ``hit``, ``miss`` or ``off``."""
    spec = reference_variant(particles)
    spec["odometry_cov"] = np.asarray(nominal_noise[0]).tolist()
    spec["observation_cov"] = np.asarray(nominal_noise[1]).tolist()
    sha = episode_sha256(episode)
    key = hashlib.sha256(canonical_json({"episode_sha256": sha, "spec": spec,
                                         "seed": int(seed),
                                         "code": filter_code_version()}).encode()).hexdigest()

    def compute():
        t0 = time.perf_counter()
        result = run_variant(episode, spec, int(seed), where="reference")
        return {"key": np.array(key), "pose_mean": result.pose_mean,
                "landmark_ids": result.landmark_ids, "landmark_mean": result.landmark_mean,
                "filter_wall_s": np.array(time.perf_counter() - t0)}

    if not use_cache:
        return compute(), "off"
    cache = EpisodeCache(cache_root(root))
    path = cache.root / "references" / sha[:2] / f"{sha}.{key[:16]}.npz"
    path.parent.mkdir(parents=True, exist_ok=True)
    with cache.lock(f"ref-{key}"):
        found = _load(path, key) if path.is_file() else None
        if found is not None:
            return found, "hit"
        arrays = compute()
        with outputs.atomic_writer(path, "wb") as fh:
            np.savez_compressed(fh, **arrays)
        return arrays, "miss"


def reference_metrics(episode, result, nominal_noise, options, mode: str) -> dict:
    """The ``*_ref_*`` metrics of a run (see :mod:`hybridslam.reference`), or ``{}`` when
    ``options.reference`` is off. A recorded dataset has no reference (its noise is not the
    filter's model): a :class:`ConfigError`."""
    if not options.reference:
        return {}
    if mode == "dataset":
        raise ConfigError("reference=true compares with a large filter whose noise model is the "
                          "simulation's; it is not valid for recorded data (dataset=...)")
    if np.any(episode.obs_id < 0):
        raise ConfigError("reference=true runs FastSLAM 1.0 with known association, but this "
                          "episode hides the landmark ids (sensor.association=unknown)")
    seeds = range(options.reference_seed, options.reference_seed + options.reference_runs)
    refs, statuses = zip(*(reference_estimate(episode, nominal_noise,
                                              options.reference_particles, seed,
                                              options.cache, options.cache_dir)
                           for seed in seeds), strict=True)
    for seed, r in zip(seeds, refs, strict=True):
        if r["pose_mean"].shape == result.pose_mean.shape and np.array_equal(
                r["pose_mean"], result.pose_mean):
            # the reference's own filter at one of its seeds: a reference run, not a sample
            # apart from the pool (its msd would come out low by a factor (R - 2) / R)
            raise ConfigError(
                f"this run is reference run {seed} itself (FastSLAM 1.0 with "
                f"{options.reference_particles} particles at filter_seed {seed}): its distance "
                "to the reference measures nothing; give a filter_seed outside "
                f"{options.reference_seed}..{options.reference_seed + options.reference_runs - 1}"
                " or another reference_seed")
    ref = pool_references([r["pose_mean"] for r in refs], [r["landmark_ids"] for r in refs],
                          [r["landmark_mean"] for r in refs])
    out = posterior_distances(result.pose_mean, result.landmark_ids, result.landmark_mean, ref,
                              bool(result.extras.get("ids_are_slots", False)))
    status = (statuses[0] if len(set(statuses)) == 1
              else ", ".join(f"{statuses.count(k)} {k}" for k in sorted(set(statuses))))
    out.update({"reference_particles": int(options.reference_particles),
                "reference_seed": int(options.reference_seed), "reference_cache": status,
                "reference_wall_s": float(sum(float(r["filter_wall_s"]) for r in refs))})
    if episode.truth_pose is not None:
        out["reference_rmse_pose_m"] = rmse_position(ref.pose, episode.truth_pose)
    return out


def describe(metrics: dict) -> str:
    """One line for the run's output."""
    if "rmse_pose_ref_m" not in metrics:
        return ""
    return (f"reference: FastSLAM 1.0 x {metrics['reference_particles']} "
            f"({metrics['reference_cache']}, {metrics['reference_wall_s']:.1f} s); "
            f"rmse_pose_ref_m {metrics['rmse_pose_ref_m']:.3f}"
            + (f", reference's (pool's) own rmse_pose_m {metrics['reference_rmse_pose_m']:.3f}"
               if metrics.get("reference_rmse_pose_m") is not None else "")
            + (f"; {metrics['reference_runs']} runs, one run's Monte Carlo error "
               f"{metrics['reference_mc_pose_m']:.3f}, rmse_pose_post_m "
               f"{metrics['rmse_pose_post_m']:.3f}"
               if metrics.get("reference_mc_pose_m") is not None else ""))

