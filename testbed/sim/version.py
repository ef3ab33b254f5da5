"""``SIM_VERSION``: the simulator's version string, part of every episode's cache key.

An episode cache is only as safe as this string: it must change whenever the code that turns a
config into an episode changes. So it joins three parts, fixed at import:

- ``SIM_RELEASE``, bumped by hand on a deliberate change of the simulation's behaviour;
- the sha256 (first 16 hex digits) of the source of every module of ``testbed.sim`` and of the
  two library modules the simulator computes with (``hybridslam/angles.py``, whose wrap the
  sensor applies, and ``hybridslam/episode.py``, which builds the recording), so that any edit
  of them (even a comment: a spurious miss is cheap, a stale hit is not) makes a new key;
- the installed pybullet version (a different physics engine may move the robot differently)
  and numpy's (its ``Generator`` streams, every noise of an episode, may change between
  versions).

Nothing here imports pybullet (its version comes from the package metadata).
"""

from __future__ import annotations

import hashlib
import importlib.util
from importlib import metadata
from pathlib import Path

__all__ = ["SIM_RELEASE", "SIM_VERSION", "source_digest"]

#: bump on a deliberate change of simulated behaviour (the source digest catches the rest)
SIM_RELEASE = "1"


#: the library modules whose code shapes a simulated episode
LIBRARY_MODULES = ("angles.py", "episode.py")


def source_digest() -> str:
    """sha256 over the names and bytes of ``testbed/sim/*.py`` (sorted), then of
    :data:`LIBRARY_MODULES` of ``hybridslam``, first 16 hex digits."""
    here = Path(__file__).resolve().parent
    # found, not imported: the library's import is heavier than this module's
    library = Path(importlib.util.find_spec("hybridslam").submodule_search_locations[0])
    h = hashlib.sha256()
    for path in [*sorted(here.glob("*.py")), *(library / name for name in LIBRARY_MODULES)]:
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def _version(package: str) -> str:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return "unknown"


SIM_VERSION = (f"{SIM_RELEASE}+src.{source_digest()}+pybullet.{_version('pybullet')}"
               f"+numpy.{_version('numpy')}")
