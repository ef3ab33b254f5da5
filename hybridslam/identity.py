"""Identity of an episode: what it *is* (its arrays) and what *made* it (its config).

Two hashes, both hexadecimal sha256 strings:

- :func:`episode_sha256` hashes the episode's arrays: for every set field, in name order, its
  name, canonical dtype (``<f8`` or ``<i8``), shape and little-endian bytes. The free-form
  ``meta`` is left out, and so is the file's compression: an episode loaded from any ``.npz``
  writing of the same arrays hashes the same. Two runs saw the same data exactly when their
  ``episode_sha256`` agree; ``hybridslam-report`` pairs runs on nothing else.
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

__all__ = ["canonical_json", "episode_key", "episode_sha256"]


def episode_sha256(episode: Episode) -> str:
    """sha256 of the episode's arrays (names, canonical dtypes, shapes, bytes), meta aside.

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
        a = np.asarray(arrays[name])
        a = np.ascontiguousarray(a, dtype=a.dtype.newbyteorder("<"))
        h.update(f"{name}:{a.dtype.str}:{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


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
