"""Identity of an episode: what it *is* (its arrays) and what *made* it (its config).

Two hashes, both hexadecimal sha256 strings:

- :func:`episode_sha256` hashes what the filters read: for every set array field, in name
  order, its name, canonical dtype (``<f8`` or ``<i8``), shape and little-endian bytes; then,
  when some step was bridged, the per-step odometry variance factors that ``meta`` carries
  (:func:`hybridslam.readings.episode_cov_scale`: the estimators read them, so two episodes
  that differ only there are different data). The rest of ``meta`` (provenance) is left out,
  and so is the file's compression: an episode loaded from any ``.npz`` writing of the same
  arrays hashes the same. Two runs saw the same data exactly when their ``episode_sha256``
  agree; ``hybridslam-report`` pairs runs on nothing else, and the posterior-reference cache
  is keyed by it.
- :func:`episode_key` hashes a plain mapping (the config that defines a simulation: world after
  loading, robot, sensor, noise, sim, controller, seed) together with a simulator version
  string. It names an episode *before* it is simulated, so that a cache can look it up; it is
  only as good as the version string, which must change whenever the simulation's code does.

The mapping is serialised as canonical JSON (sorted keys, no whitespace, floats by ``repr``,
numpy arrays as nested lists, tuples as lists), so equal configs give equal keys on every
machine and Python run.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Mapping

import numpy as np

from .episode import Episode
from .readings import episode_cov_scale

__all__ = ["canonical_json", "episode_key", "episode_sha256"]


def episode_sha256(episode: Episode) -> str:
    """sha256 of the data the filters read: the arrays (names, canonical dtypes, shapes, bytes)
    and the bridged steps' odometry variance factors, the rest of ``meta`` aside.

    Episodes with no bridged step (an absent or empty ``meta["odometry_cov_scale"]``, all
    factors 1) hash their arrays only, so adding the factors changed no earlier digest.

    Parameters
    ----------
    episode : the episode (its arrays are float64 / int64 after construction)

    Returns
    -------
    64 hexadecimal characters.
    """
    h = hashlib.sha256()
    arrays = episode.arrays()
    for name in sorted(arrays):
        _update(h, name, arrays[name])
    scale = episode_cov_scale(episode)
    if scale is not None:
        _update(h, "meta.odometry_cov_scale", scale)
    return h.hexdigest()


def _update(h, name: str, value) -> None:
    a = np.asarray(value)
    a = np.ascontiguousarray(a, dtype=a.dtype.newbyteorder("<"))
    h.update(f"{name}:{a.dtype.str}:{a.shape}".encode())
    h.update(a.tobytes())


def _plain(value):
    """JSON-ready copy: dataclasses to dicts, arrays and tuples to lists, numpy scalars to
    Python numbers."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        value = {f.name: getattr(value, f.name) for f in dataclasses.fields(value)}
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def canonical_json(mapping: Mapping) -> str:
    """The canonical JSON of ``mapping`` that :func:`episode_key` hashes."""
    return json.dumps(_plain(mapping), sort_keys=True, separators=(",", ":"), allow_nan=True)


def episode_key(config_mapping: Mapping, sim_version: str) -> str:
    """sha256 of the canonical JSON of ``{"config": config_mapping, "sim_version": ...}``.

    Parameters
    ----------
    config_mapping : everything that decides the simulated episode (values may be dataclasses,
        numpy arrays, tuples); nothing else, or equal episodes get different keys
    sim_version : the simulator's version string (e.g. ``testbed.sim.version.SIM_VERSION``)

    Returns
    -------
    64 hexadecimal characters.
    """
    text = canonical_json({"config": config_mapping, "sim_version": str(sim_version)})
    return hashlib.sha256(text.encode()).hexdigest()
