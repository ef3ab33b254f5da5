"""The particle set: one struct of arrays, ``M`` first.

Every particle owns its map. Indexing with ancestor indices (:meth:`ParticleSet.take`) uses
numpy fancy indexing, which copies every array, so no two particles share a buffer that a later
update writes (the bug of shallow-copied particle objects).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class ParticleSet:
    """Particles of a Rao-Blackwellised landmark filter.

    Attributes
    ----------
    poses : (M, 3) [m, m, rad]
    log_weights : (M,) unnormalised log importance weights
    means : (M, N, 2) [m] landmark means; meaningful only where ``known``
    covs : (M, N, 2, 2) [m^2] landmark covariances
    known : (M, N) bool, whether particle m has landmark slot n in its map
    ancestors : (M,) int, index of the initial particle each particle descends from
    pose_covs : (M, 3, 3) or None, the Gaussian pose uncertainty a particle carries between
        samples (FastSLAM 2.0 proposal, and the motion prior of corrected GA/PSO moves)
    hits, misses : (M, N) int or None, per slot the sightings and the expected but missed
        sightings of a tentative landmark (unknown association, :mod:`hybridslam.association`)
    lineage : (M,) int or None, index at the start of the current scan of the particle each
        particle descends from (unknown association traces the best particle's associations)
    """

    poses: np.ndarray
    log_weights: np.ndarray
    means: np.ndarray
    covs: np.ndarray
    known: np.ndarray
    ancestors: np.ndarray
    pose_covs: np.ndarray | None = None
    hits: np.ndarray | None = None
    misses: np.ndarray | None = None
    lineage: np.ndarray | None = None

    @classmethod
    def at_pose(cls, pose, n_particles: int, capacity: int = 8, pose_cov=None) -> ParticleSet:
        m = int(n_particles)
        pose_covs = None
        if pose_cov is not None:
            pose_covs = np.broadcast_to(pose_cov, (m, 3, 3)).copy()
        return cls(
            poses=np.broadcast_to(np.asarray(pose, dtype=float), (m, 3)).copy(),
            log_weights=np.zeros(m),
            means=np.zeros((m, capacity, 2)),
            covs=np.broadcast_to(np.eye(2), (m, capacity, 2, 2)).copy(),
            known=np.zeros((m, capacity), dtype=bool),
            ancestors=np.arange(m),
            pose_covs=pose_covs,
        )

    @property
    def size(self) -> int:
        return self.poses.shape[0]

    @property
    def capacity(self) -> int:
        return self.means.shape[1]

    def take(self, indices) -> ParticleSet:
        """A new set of the particles ``indices`` (M',), every array copied, weights reset."""
        idx = np.asarray(indices)
        return ParticleSet(
            poses=self.poses[idx],
            log_weights=np.zeros(idx.shape[0]),
            means=self.means[idx],
            covs=self.covs[idx],
            known=self.known[idx],
            ancestors=self.ancestors[idx],
            pose_covs=_take_optional(self.pose_covs, idx),
            hits=_take_optional(self.hits, idx),
            misses=_take_optional(self.misses, idx),
            lineage=_take_optional(self.lineage, idx),
        )

    def ensure_capacity(self, n_slots: int) -> None:
        """Grow the landmark arrays (doubling) so that ``n_slots`` slots fit."""
        cap = self.capacity
        if n_slots <= cap:
            return
        new = max(n_slots, 2 * cap)
        m = self.size
        means = np.zeros((m, new, 2))
        means[:, :cap] = self.means
        covs = np.broadcast_to(np.eye(2), (m, new, 2, 2)).copy()
        covs[:, :cap] = self.covs
        known = np.zeros((m, new), dtype=bool)
        known[:, :cap] = self.known
        self.means, self.covs, self.known = means, covs, known
        for name in ("hits", "misses"):
            old = getattr(self, name)
            if old is not None:
                grown = np.zeros((m, new), dtype=old.dtype)
                grown[:, :cap] = old
                setattr(self, name, grown)

    def ensure_association_arrays(self) -> None:
        """Create the per-slot counters of unknown association (zeros) if absent."""
        if self.hits is None:
            self.hits = np.zeros(self.known.shape, dtype=np.int64)
        if self.misses is None:
            self.misses = np.zeros(self.known.shape, dtype=np.int64)
        if self.lineage is None:
            self.lineage = np.arange(self.size)

    def weights(self) -> np.ndarray:
        """Normalised linear weights (M,)."""
        lw = self.log_weights - np.max(self.log_weights)
        w = np.exp(lw)
        return w / np.sum(w)


def _take_optional(array, idx):
    return None if array is None else array[idx]
