"""Planar geometry of disc obstacles and polylines, vectorised over the discs.

A disc set is ``centres`` (N, 2) [m] and ``radii`` (N,) [m]. A point ``p`` is free when
``|p - c_i| > r_i`` for every ``i``; a segment ``a -> b`` is free when its distance to every
centre exceeds the radius (exact, no sampling along the segment)::

    t_i = clip((c_i - a) . (b - a) / |b - a|^2, 0, 1),   d_i = |a + t_i (b - a) - c_i|
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "segment_distances",
    "segment_free",
    "polyline_distances",
    "polyline_free",
    "polyline_length",
    "point_clearance",
    "shortcut",
]


def segment_distances(a, b, centres) -> np.ndarray:
    """Distance from each centre (N, 2) to the segment ``a -> b`` ((2,) each) [m], (N,)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    c = np.asarray(centres, float).reshape(-1, 2)
    ab = b - a
    denom = max(float(ab @ ab), 1e-18)
    t = np.clip((c - a) @ ab / denom, 0.0, 1.0)
    return np.hypot(*(a + t[:, None] * ab - c).T)


def segment_free(a, b, centres, radii) -> bool:
    """Whether the segment ``a -> b`` misses every disc."""
    if len(radii) == 0:
        return True
    return bool(np.all(segment_distances(a, b, centres) > radii))


def polyline_distances(path, centres) -> np.ndarray:
    """Distance from each centre (N, 2) to each segment of ``path`` (P, 2): (P-1, N) [m]."""
    p = np.asarray(path, float).reshape(-1, 2)
    c = np.asarray(centres, float).reshape(-1, 2)
    a, ab = p[:-1], np.diff(p, axis=0)  # (S, 2)
    denom = np.maximum(np.sum(ab * ab, axis=1), 1e-18)
    t = np.clip(np.einsum("snk,sk->sn", c[None] - a[:, None], ab) / denom[:, None], 0.0, 1.0)
    closest = a[:, None] + t[..., None] * ab[:, None]
    return np.linalg.norm(closest - c[None], axis=2)


def polyline_free(path, centres, radii) -> bool:
    """Whether every segment of ``path`` (P, 2) misses every disc (a single point: the point)."""
    p = np.asarray(path, float).reshape(-1, 2)
    if len(radii) == 0 or p.shape[0] == 0:
        return True
    if p.shape[0] == 1:
        return bool(np.all(point_clearance(p, centres, radii) > 0))
    return bool(np.all(polyline_distances(p, centres) > np.asarray(radii)[None]))


def polyline_length(path) -> float:
    """Length of the polyline (P, 2) [m]."""
    p = np.asarray(path, float).reshape(-1, 2)
    return float(np.sum(np.hypot(*np.diff(p, axis=0).T))) if p.shape[0] > 1 else 0.0


def point_clearance(points, centres, radii) -> np.ndarray:
    """Signed clearance ``min_i |p - c_i| - r_i`` of each point (P, 2) [m]; ``inf`` if no disc."""
    p = np.asarray(points, float).reshape(-1, 2)
    if len(radii) == 0:
        return np.full(p.shape[0], np.inf)
    c = np.asarray(centres, float).reshape(-1, 2)
    d = np.linalg.norm(p[:, None] - c[None], axis=2) - np.asarray(radii)[None]
    return d.min(axis=1)


def shortcut(path, centres, radii, free=None) -> np.ndarray:
    """Deterministic string pulling: from each kept vertex jump to the farthest later vertex
    that a free straight segment reaches. Never longer than ``path`` (P, 2); keeps its ends.
    A segment of ``path`` that is itself blocked is kept as it is. ``free(ax, ay, bx, by)``:
    the segment test to use (e.g. :meth:`testbed.nav.disc_grid.DiscGrid.segment_free`, the
    same answer faster); default :func:`segment_free` over ``centres``, ``radii``."""
    p = np.asarray(path, float).reshape(-1, 2)
    if p.shape[0] <= 2 or len(radii) == 0:
        return p[[0, -1]] if p.shape[0] >= 2 and len(radii) == 0 else p.copy()
    if free is None:
        def free(ax, ay, bx, by):
            return segment_free((ax, ay), (bx, by), centres, radii)
    keep, i = [0], 0
    while i < p.shape[0] - 1:
        j = p.shape[0] - 1
        while j > i + 1 and not free(p[i, 0], p[i, 1], p[j, 0], p[j, 1]):
            j -= 1
        keep.append(j)
        i = j
    return p[keep]
