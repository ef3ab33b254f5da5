"""The particle set: one struct of arrays, ``M`` first, maps in shared copy-on-write pages.

Poses, weights and the other per-particle arrays are plain ``(M, ...)`` arrays; indexing with
ancestor indices (:meth:`ParticleSet.take`) copies them. The landmark maps live in pages of a
:class:`~hybridslam.pages.PagePool` that resampled particles share until one of them writes a
landmark (:mod:`hybridslam.pages`), so no particle ever sees another's update (the bug of
shallow-copied particle objects) and resampling costs ``O(M x pages)``, not ``O(M x slots)``.

Landmark state is read and written through these accessors (stable; stages and moves use them):

- :meth:`ParticleSet.gather` ``(slots (M, J)) -> mu (M, J, 2), S (M, J, 2, 2), known (M, J)``
  and :meth:`ParticleSet.gather_pairs` ``(rows (n,), slots (n,)) -> mu (n, 2)``;
- :meth:`ParticleSet.set_maps` overwrites whole slots of every particle (hand-built scenes);
- :meth:`ParticleSet.scatter` ``(rows (n,), slots (n,), mu (n, 2), S (n, 2, 2))`` writes
  landmarks and marks them known; :meth:`ParticleSet.forget` ``(rows, slots)`` unmarks them;
- :attr:`means`, :attr:`covs`, :attr:`known`: the whole maps ``(M, N, ...)`` as *read-only*
  dense copies (the association's and the map estimate's view; a write raises).
"""

from __future__ import annotations

import numba
import numpy as np

from .compiled import ThreadedKernel, kernel
from .pages import PAGE, PagePool, pages_for
from .resampling import normalized_weights


class ParticleSet:
    """Particles of a Rao-Blackwellised landmark filter.

    Attributes
    ----------
    poses : (M, 3) [m, m, rad]
    log_weights : (M,) unnormalised log importance weights
    means : (M, N, 2) [m] landmark means (read-only copy); meaningful only where ``known``
    covs : (M, N, 2, 2) [m^2] landmark covariances (read-only copy)
    known : (M, N) bool, whether particle m has landmark slot n in its map (read-only copy)
    ancestors : (M,) int, index of the initial particle each particle descends from
    pose_covs : (M, 3, 3) or None, the Gaussian pose uncertainty a particle carries between
        samples (FastSLAM 2.0 proposal, and the motion prior of corrected GA/PSO moves)
    hits, misses : (M, N) int or None, per slot the sightings and the expected but missed
        sightings of a tentative landmark (unknown association, :mod:`hybridslam.association`)
    lineage : (M,) int or None, index at the start of the current scan of the particle each
        particle descends from (unknown association traces the best particle's associations)
    page_table : (M, n_pages) int64 page ids of each particle's map in its pool
    """

    def __init__(self, poses, log_weights, ancestors, capacity: int = 8, pose_covs=None,
                 hits=None, misses=None, lineage=None, pool: PagePool | None = None,
                 page_table=None):
        self.poses = poses
        self.log_weights = log_weights
        self.ancestors = ancestors
        self.pose_covs = pose_covs
        self.hits, self.misses, self.lineage = hits, misses, lineage
        m = poses.shape[0]
        self._capacity = int(capacity)
        self.pool = pool if pool is not None else PagePool(2 * m * pages_for(capacity) + 2)
        if page_table is None:
            page_table = np.zeros((m, pages_for(capacity)), dtype=np.int64)  # all blank
        self.page_table = page_table
        # whether entry (m, g) of the table is row m's alone (writable in place)
        self._owned = np.zeros(page_table.shape, dtype=bool)
        self.pool.register(self)

    @classmethod
    def at_pose(cls, pose, n_particles: int, capacity: int = 8, pose_cov=None) -> ParticleSet:
        m = int(n_particles)
        pose_covs = None
        if pose_cov is not None:
            pose_covs = np.broadcast_to(pose_cov, (m, 3, 3)).copy()
        return cls(
            poses=np.broadcast_to(np.asarray(pose, dtype=float), (m, 3)).copy(),
            log_weights=np.zeros(m),
            ancestors=np.arange(m),
            capacity=capacity,
            pose_covs=pose_covs,
        )

    @property
    def size(self) -> int:
        return self.poses.shape[0]

    @property
    def capacity(self) -> int:
        return self._capacity

    # --- landmark state ----------------------------------------------------------------------
    def _dense(self, arr):
        m = self.size
        out = arr[self.page_table].reshape((m, -1) + arr.shape[2:])[:, : self._capacity]
        out.flags.writeable = False
        return out

    @property
    def means(self) -> np.ndarray:
        return self._dense(self.pool.means)

    @property
    def covs(self) -> np.ndarray:
        return self._dense(self.pool.covs)

    @property
    def known(self) -> np.ndarray:
        return self._dense(self.pool.known)

    def gather(self, slots):
        """The state of slots ``slots`` (M, J) of every particle: mu (M, J, 2), S (M, J, 2, 2),
        known (M, J), copies."""
        slots = np.ascontiguousarray(slots, dtype=np.int64)
        m, j = slots.shape
        mu, S = np.empty((m, j, 2)), np.empty((m, j, 2, 2))
        known = np.empty((m, j), dtype=bool)
        pool = self.pool
        _gather(slots.size, self.page_table, slots, pool.means, pool.covs, pool.known, mu, S, known)
        return mu, S, known

    def gather_pairs(self, rows, slots):
        """The means (n, 2) of slot ``slots[i]`` of particle ``rows[i]`` (pairs (n,))."""
        rows, slots = np.asarray(rows), np.asarray(slots)
        return self.pool.means[self.page_table[rows, slots // PAGE], slots % PAGE]

    def max_trace(self) -> np.ndarray:
        """(M,) the largest ``tr S`` over each particle's known landmarks (0 if none), from the
        pages: O(pool + M x pages), without the dense covariances."""
        pool = self.pool
        tr = np.where(pool.known, pool.covs[..., 0, 0] + pool.covs[..., 1, 1], 0.0)
        return np.max(tr.max(axis=1)[self.page_table], axis=1, initial=0.0)

    def _write(self, rows, slots, mu=None, S=None) -> None:
        """Write landmarks ``mu``, ``S`` (n, 2), (n, 2, 2) to the (row, slot) pairs (n,) and
        mark them known, or with ``mu`` None mark them unknown, after copying the pages they
        share with another particle (copy on write)."""
        rows = np.ascontiguousarray(rows, dtype=np.int64).ravel()
        slots = np.ascontiguousarray(slots, dtype=np.int64).ravel()
        if not rows.size:
            return
        # pages first: allocating them may grow (reallocate) the pool's arrays
        new = self.pool.alloc(_count_shared(rows, slots, self._owned))
        pool = self.pool
        if mu is None:
            mu, S, value = _NO_MU, _NO_S, False
        else:
            mu = np.ascontiguousarray(mu, dtype=np.float64).reshape(-1, 2)
            S = np.ascontiguousarray(S, dtype=np.float64).reshape(-1, 2, 2)
            value = True
        source, target = np.empty_like(rows), np.empty_like(rows)
        _plan_pages(rows, slots, self.page_table, self._owned, new, source, target)
        _copy_and_write(rows.size, slots, source, target, pool.means, pool.covs, pool.known,
                        mu, S, value)

    def scatter(self, rows, slots, mu, S) -> None:
        """Write landmarks: slot ``slots[i]`` of particle ``rows[i]`` gets mean ``mu[i]`` (2,)
        and covariance ``S[i]`` (2, 2) and is known; pairs (n,) distinct."""
        self._write(rows, slots, mu, S)

    def forget(self, rows, slots) -> None:
        """Mark slot ``slots[i]`` of particle ``rows[i]`` unknown (pairs (n,))."""
        self._write(rows, slots)

    def set_maps(self, means, covs, known, slots=None) -> None:
        """Overwrite slots ``slots`` (N',) (default ``0..N'-1``) of every particle with
        ``means`` (M, N', 2), ``covs`` (M, N', 2, 2), ``known`` (M, N') (broadcast; for tests
        and hand-built scenes)."""
        m = self.size
        known = np.asarray(known, dtype=bool)
        n = np.shape(known)[-1] if np.ndim(known) else np.shape(means)[-2]
        slots = np.arange(n) if slots is None else np.asarray(slots)
        known = np.broadcast_to(known, (m, slots.size))
        rows = np.broadcast_to(np.arange(m)[:, None], known.shape)
        cols = np.broadcast_to(slots, known.shape)
        mu = np.broadcast_to(means, (m, slots.size, 2))
        S = np.broadcast_to(covs, (m, slots.size, 2, 2))
        self.scatter(rows.ravel(), cols.ravel(), mu.reshape(-1, 2), S.reshape(-1, 2, 2))
        self.forget(rows[~known], cols[~known])

    # --- particles ---------------------------------------------------------------------------
    def take(self, indices) -> ParticleSet:
        """A new set of the particles ``indices`` (M',), weights reset: its arrays are copies,
        its maps share this set's pages until either side writes one."""
        idx = np.asarray(indices)
        self._owned[:] = False  # every page may now have a second user
        return ParticleSet(
            poses=self.poses[idx],
            log_weights=np.zeros(idx.shape[0]),
            ancestors=self.ancestors[idx],
            capacity=self._capacity,
            pose_covs=_take_optional(self.pose_covs, idx),
            hits=_take_optional(self.hits, idx),
            misses=_take_optional(self.misses, idx),
            lineage=_take_optional(self.lineage, idx),
            pool=self.pool,
            page_table=self.page_table[idx],
        )

    def ensure_capacity(self, n_slots: int) -> None:
        """Grow the maps (doubling) so that ``n_slots`` slots fit; new slots are unknown."""
        cap = self._capacity
        if n_slots <= cap:
            return
        new = max(n_slots, 2 * cap)
        m = self.size
        extra = pages_for(new) - self.page_table.shape[1]
        if extra:
            self.page_table = np.concatenate(
                [self.page_table, np.zeros((m, extra), dtype=self.page_table.dtype)], axis=1)
            self._owned = np.concatenate([self._owned, np.zeros((m, extra), dtype=bool)],
                                         axis=1)
        self._capacity = new
        for name in ("hits", "misses"):
            old = getattr(self, name)
            if old is not None:
                grown = np.zeros((m, new), dtype=old.dtype)
                grown[:, :cap] = old
                setattr(self, name, grown)

    def ensure_association_arrays(self) -> None:
        """Create the per-slot counters of unknown association (zeros) if absent."""
        if self.hits is None:
            self.hits = np.zeros((self.size, self._capacity), dtype=np.int64)
        if self.misses is None:
            self.misses = np.zeros((self.size, self._capacity), dtype=np.int64)
        if self.lineage is None:
            self.lineage = np.arange(self.size)

    def weights(self) -> np.ndarray:
        """Normalised linear weights (M,)."""
        return normalized_weights(self.log_weights)


_NO_MU, _NO_S = np.empty((0, 2)), np.empty((0, 2, 2))


@kernel
def distinct_count(labels):
    """How many distinct values a 1-D array of non-negative integers holds (the ancestors
    alive: ``count_nonzero(bincount(labels))`` in one pass)."""
    if labels.shape[0] == 0:
        return 0
    top = labels[0]
    for v in labels:
        top = max(top, v)
    seen = np.zeros(top + 1, np.bool_)
    n = 0
    for v in labels:
        if not seen[v]:
            seen[v] = True
            n += 1
    return n


@ThreadedKernel
def _gather(page_table, slots, means, covs, known, mu, S, kn):
    m, j = slots.shape
    for i in numba.prange(m):
        for k in range(j):
            pg = page_table[i, slots[i, k] // PAGE]
            off = slots[i, k] % PAGE
            mu[i, k, 0], mu[i, k, 1] = means[pg, off, 0], means[pg, off, 1]
            S[i, k, 0, 0], S[i, k, 0, 1] = covs[pg, off, 0, 0], covs[pg, off, 0, 1]
            S[i, k, 1, 0], S[i, k, 1, 1] = covs[pg, off, 1, 0], covs[pg, off, 1, 1]
            kn[i, k] = known[pg, off]


@kernel
def _count_shared(rows, slots, owned):
    # distinct (row, page) entries of the pairs that are not their row's alone
    seen = np.zeros(rows.shape[0], np.int64)
    n = 0
    for i in range(rows.shape[0]):
        g = slots[i] // PAGE
        if not owned[rows[i], g]:
            owned[rows[i], g] = True  # counted once; unmarked below
            seen[n] = i
            n += 1
    for t in range(n):
        owned[rows[seen[t]], slots[seen[t]] // PAGE] = False
    return n


@kernel
def _plan_pages(rows, slots, page_table, owned, new, source, target):
    # in pair order, the first write to a shared (row, page) takes the next new page: the pair
    # records the page it copies from (source, -1 if none) and the page it writes (target)
    used = 0
    for i in range(rows.shape[0]):
        r, g = rows[i], slots[i] // PAGE
        source[i] = -1
        if not owned[r, g]:
            source[i] = page_table[r, g]
            page_table[r, g] = new[used]
            owned[r, g] = True
            used += 1
        target[i] = page_table[r, g]


@ThreadedKernel
def _copy_and_write(slots, source, target, means, covs, known, mu, S, value):
    # every copy before any write: two pairs of one particle and page share the target page
    # that the first of them copies into. Within each loop the pairs are independent (the new
    # pages are distinct, so are the written (page, offset) pairs)
    n = slots.shape[0]
    for i in numba.prange(n):
        old, pg = source[i], target[i]
        if old >= 0:
            for o in range(PAGE):
                means[pg, o, 0], means[pg, o, 1] = means[old, o, 0], means[old, o, 1]
                for u in range(2):
                    for v in range(2):
                        covs[pg, o, u, v] = covs[old, o, u, v]
                known[pg, o] = known[old, o]
    for i in numba.prange(n):
        pg, off = target[i], slots[i] % PAGE
        if value:
            means[pg, off, 0], means[pg, off, 1] = mu[i, 0], mu[i, 1]
            for u in range(2):
                for v in range(2):
                    covs[pg, off, u, v] = S[i, u, v]
        known[pg, off] = value


def _take_optional(array, idx):
    return None if array is None else array[idx]
