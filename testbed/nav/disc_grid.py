"""Exact point and segment tests against a fixed disc set, with a uniform grid as a prefilter.

The planner's state and motion checks are OMPL calling back into Python once per check (some
thousand per plan), so the cost of a check is mostly per-call overhead: a numpy test over all
``N`` discs costs ~10 numpy calls (~30 us) however few discs are near. :class:`DiscGrid` is built
once per plan: each disc ``(c, r)`` is listed in every cell of side ``h`` that its bounding box
``[c - r, c + r]`` touches. A query looks only at the discs listed in the cells of its own
bounding box and tests them with scalar float arithmetic; the test itself is the same as
:mod:`testbed.nav.geometry`'s (free when the squared distance exceeds ``r^2``, strictly)::

    t = clip((c - a) . (b - a) / |b - a|^2, 0, 1),   free  <=>  |a + t (b - a) - c|^2 > r^2

A disc that can touch a segment has its bounding box overlap the segment's, so it is listed in
one of the cells visited: the prefilter never drops a disc that matters (exact, not sampled).
A segment whose box spans more than :data:`MAX_CELLS` cells is tested against every disc at once
in numpy instead (long rewiring edges, PRM* query edges).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["DiscGrid", "MAX_CELLS"]

MAX_CELLS = 16  # beyond this many cells a segment's test is one numpy pass over all discs


class DiscGrid:
    """Discs ``centres`` (N, 2) [m], ``radii`` (N,) [m]; cell side ``cell`` [m] (default: the
    largest diameter, so a disc spans at most 2 x 2 cells)."""

    def __init__(self, centres, radii, cell: float | None = None):
        self.centres = np.ascontiguousarray(centres, float).reshape(-1, 2)
        self.radii = np.ascontiguousarray(radii, float).reshape(-1)
        self.r2 = self.radii * self.radii
        self.n = int(self.radii.shape[0])
        if self.n == 0:
            return
        r_max = float(self.radii.max())
        h = float(cell) if cell is not None else max(2.0 * r_max, 0.5)
        lo = (self.centres - self.radii[:, None]).min(axis=0)
        hi = (self.centres + self.radii[:, None]).max(axis=0)
        self.x0, self.y0, self.h = float(lo[0]), float(lo[1]), h
        self.nx = int(math.floor((hi[0] - lo[0]) / h)) + 1
        self.ny = int(math.floor((hi[1] - lo[1]) / h)) + 1
        cells: list[list] = [[] for _ in range(self.nx * self.ny)]
        for (cx, cy), r in zip(self.centres.tolist(), self.radii.tolist(), strict=True):
            i0, i1 = self._ix(cx - r), self._ix(cx + r)
            j0, j1 = self._iy(cy - r), self._iy(cy + r)
            for i in range(i0, i1 + 1):
                for j in range(j0, j1 + 1):
                    cells[i * self.ny + j].append((cx, cy, r * r))
        self._cells = [tuple(c) for c in cells]

    def _ix(self, x: float) -> int:
        return min(max(int((x - self.x0) // self.h), 0), self.nx - 1)

    def _iy(self, y: float) -> int:
        return min(max(int((y - self.y0) // self.h), 0), self.ny - 1)

    def point_free(self, x: float, y: float) -> bool:
        """Whether ``(x, y)`` is outside every disc."""
        if self.n == 0:
            return True
        i, j = int((x - self.x0) // self.h), int((y - self.y0) // self.h)
        if not (0 <= i < self.nx and 0 <= j < self.ny):
            return True  # outside the box of every disc's bounding box
        for cx, cy, r2 in self._cells[i * self.ny + j]:
            if (x - cx) ** 2 + (y - cy) ** 2 <= r2:
                return False
        return True

    def segment_free(self, ax: float, ay: float, bx: float, by: float) -> bool:
        """Whether the segment ``(ax, ay) -> (bx, by)`` misses every disc."""
        if self.n == 0:
            return True
        i0, i1 = self._ix(min(ax, bx)), self._ix(max(ax, bx))
        j0, j1 = self._iy(min(ay, by)), self._iy(max(ay, by))
        dx, dy = bx - ax, by - ay
        l2 = max(dx * dx + dy * dy, 1e-18)
        if (i1 - i0 + 1) * (j1 - j0 + 1) > MAX_CELLS:
            return self._segment_free_all(ax, ay, dx, dy, l2)
        ny, cells = self.ny, self._cells
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                for cx, cy, r2 in cells[i * ny + j]:
                    t = ((cx - ax) * dx + (cy - ay) * dy) / l2
                    t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
                    ex, ey = ax + t * dx - cx, ay + t * dy - cy
                    if ex * ex + ey * ey <= r2:
                        return False
        return True

    def _segment_free_all(self, ax, ay, dx, dy, l2) -> bool:
        cx, cy = self.centres[:, 0], self.centres[:, 1]
        t = np.minimum(np.maximum(((cx - ax) * dx + (cy - ay) * dy) / l2, 0.0), 1.0)
        ex, ey = ax + t * dx - cx, ay + t * dy - cy
        return bool(np.all(ex * ex + ey * ey > self.r2))

    def polyline_free(self, path) -> bool:
        """Whether every segment of ``path`` (P, 2) misses every disc (one point: the point)."""
        p = np.asarray(path, float).reshape(-1, 2).tolist()
        if len(p) == 1:
            return self.point_free(*p[0])
        return all(self.segment_free(a[0], a[1], b[0], b[1])
                   for a, b in zip(p, p[1:], strict=False))
