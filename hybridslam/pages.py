"""Copy-on-write pages of landmark slots, shared between particles (issue 13, target 2).

A particle's map is ``capacity`` slots (mean (2,), covariance (2, 2), known flag), cut into
pages of :data:`PAGE` consecutive slots. The pages live in one :class:`PagePool`; a particle set
holds a page table ``(M, n_pages)`` of page ids and a flag per entry saying whether that page is
its row's alone. Resampling copies page *tables* (``M x n_pages`` integers) and marks every
entry shared; a write to a shared page first copies that one page (:meth:`PagePool.alloc`), so
the cost and memory of resampling grow with the landmarks particles change, not with the map.
Growing the capacity points the new pages of every particle at one blank page (page 0: means
0, covariances I, nothing known), which is copied on first write.

Pages no live particle set refers to are reclaimed when the pool is full (a mark over the page
tables of the live sets, which the pool holds weakly) before the pool doubles.
"""

from __future__ import annotations

import weakref

import numpy as np

PAGE = 16  # slots per page: a page is 16 x 49 bytes
# writeable although empty: a read-only array would compile a second form of the page kernels
_NO_PAGES = np.zeros(0, dtype=np.int64)


class PagePool:
    """The storage of landmark pages: ``means (P, PAGE, 2)``, ``covs (P, PAGE, 2, 2)``,
    ``known (P, PAGE)``; page 0 is the blank page and is never written."""

    def __init__(self, pages: int = 64):
        pages = max(int(pages), 2)
        self.means = np.zeros((pages, PAGE, 2))
        self.covs = np.broadcast_to(np.eye(2), (pages, PAGE, 2, 2)).copy()
        self.known = np.zeros((pages, PAGE), dtype=bool)
        self._free = np.arange(pages - 1, 0, -1)  # a stack; page 0 is the blank page
        self._users = weakref.WeakSet()

    @property
    def size(self) -> int:
        return self.means.shape[0]

    def register(self, user) -> None:
        """Let the pool see ``user.page_table`` (M, n_pages) when it reclaims pages."""
        self._users.add(user)

    def alloc(self, n: int) -> np.ndarray:
        """``n`` unused page ids (their content is arbitrary: the caller copies into them)."""
        if not n:  # the usual write: every page it touches is the writer's already
            return _NO_PAGES
        if self._free.size < n:
            self._reclaim()
            # keep a quarter free after a reclaim, so that reclaims stay rare (amortised)
            if self._free.size < max(n, self.size // 4):
                self._grow(max(2 * self.size, self.size + n))
        out = self._free[-n:][::-1].copy()
        self._free = self._free[: self._free.size - n]
        return out

    def _reclaim(self) -> None:
        live = np.zeros(self.size, dtype=bool)
        live[0] = True
        for user in list(self._users):
            live[user.page_table.ravel()] = True
        self._free = np.flatnonzero(~live)[::-1]

    def _grow(self, pages: int) -> None:
        old = self.size
        means = np.zeros((pages, PAGE, 2))
        means[:old] = self.means
        covs = np.broadcast_to(np.eye(2), (pages, PAGE, 2, 2)).copy()
        covs[:old] = self.covs
        known = np.zeros((pages, PAGE), dtype=bool)
        known[:old] = self.known
        self.means, self.covs, self.known = means, covs, known
        self._free = np.concatenate([np.arange(pages - 1, old - 1, -1), self._free])


def pages_for(capacity: int) -> int:
    """Pages that hold ``capacity`` slots."""
    return -(-int(capacity) // PAGE)
