"""``SIM_VERSION``: the simulator's version string, part of every episode's cache key.

An episode cache is only as safe as this string: it must change whenever the code that turns a
config into an episode changes. So it joins three parts, fixed at import:

- ``SIM_RELEASE``, bumped by hand on a deliberate change of the simulation's behaviour;
- the sha256 (first 16 hex digits) of the source of every module of ``testbed.sim``, so that any
  edit of the simulator (even a comment: a spurious miss is cheap, a stale hit is not) makes a
  new key;
- the installed pybullet version (a different physics engine may move the robot differently).

Nothing here imports pybullet (its version comes from the package metadata).
"""

from __future__ import annotations

import hashlib
from importlib import metadata
from pathlib import Path

__all__ = ["SIM_RELEASE", "SIM_VERSION", "source_digest"]

#: bump on a deliberate change of simulated behaviour (the source digest catches the rest)
SIM_RELEASE = "1"


def source_digest() -> str:
    """sha256 over the names and bytes of ``testbed/sim/*.py`` (sorted), first 16 hex digits."""
    h = hashlib.sha256()
    for path in sorted(Path(__file__).resolve().parent.glob("*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def _pybullet_version() -> str:
    try:
        return metadata.version("pybullet")
    except metadata.PackageNotFoundError:
        return "unknown"


SIM_VERSION = f"{SIM_RELEASE}+src.{source_digest()}+pybullet.{_pybullet_version()}"
