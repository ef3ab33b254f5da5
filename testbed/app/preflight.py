"""Checks of a run against the machine, before any simulation or filtering.

:func:`require_memory`: a particle filter holds, per particle, its pose, weight and bookkeeping,
and per particle and landmark slot a mean (2 floats), a covariance (4 floats) and flags; its
landmark arrays double when they grow, and resampling copies them, so the peak is about
``M * (PER_PARTICLE + PER_SLOT * 2 N)`` bytes (``N`` the landmarks; unknown association keeps
tentative slots too, counted as ``2 N`` more). A run whose estimate exceeds the memory
available (``MemAvailable`` of ``/proc/meminfo``, else the physical memory) is refused with
one line naming ``variant.particles``, instead of a ``MemoryError`` after the simulation.
"""

from __future__ import annotations

import os

from hybridslam.errors import ConfigError

__all__ = ["PER_PARTICLE", "PER_SLOT", "available_memory", "require_memory", "filter_bytes"]

# bytes: poses, pose covariances, prior means, weights, ancestors and a (B, M) block's noise
PER_PARTICLE = 400
# bytes per particle and slot: mean 16, covariance 32, known 1, hits/misses 16, an
# observation epoch's snapshot of mean and covariance 48, times two for a resampling's copy
PER_SLOT = 2 * (16 + 32 + 1 + 16 + 48)


def filter_bytes(particles: int, landmarks: int, unknown: bool = False) -> int:
    """The peak memory [bytes] a particle filter of ``particles`` needs for ``landmarks``."""
    slots = 2 * max(int(landmarks), 8) * (2 if unknown else 1)
    return int(particles) * (PER_PARTICLE + PER_SLOT * slots)


def available_memory() -> int | None:
    """Bytes of memory available now (Linux ``MemAvailable``), else the physical memory, else
    None (unknown: nothing is refused)."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return None


def _gb(n: float) -> str:
    return f"{n / 1e9:.3g} GB"


def require_memory(particles: int, landmarks: int, unknown: bool = False,
                 available: int | None = None) -> None:
    """ConfigError naming ``variant.particles`` when the filter would not fit in memory."""
    need = filter_bytes(particles, landmarks, unknown)
    have = available_memory() if available is None else available
    if have is not None and need > have:
        fit = max(1, int(particles * have / need))
        raise ConfigError(
            f"variant.particles={particles} with {landmarks} landmarks needs about {_gb(need)} "
            f"of memory, more than the {_gb(have)} available; use at most about {fit} particles")
