"""The ``forest`` world: a dense random field of cylinders, a start on one side and goals
across it, generated from a seed and valid by construction.

Layout (``area = [width, height]`` [m], centred on the origin): the start is ``edge`` in from
the left side at ``y = 0``, heading +x; goal ``i`` of ``n_goals`` sits at
``x = -width/2 + (width - 2 edge) (i + 1) / n_goals + edge`` with ``y`` uniform in the middle
80 % of the height, so the goals lead across the field. ``n_trees`` (or ``density`` [1/m^2])
cylinders are drawn uniform in the area, at least ``min_separation`` [m] apart and
``clearance`` [m] from the start and every goal (:func:`place_trees`).

Valid by construction: the field is accepted only if the start and every goal lie in one
connected component of the free space of a disc robot of radius ``passage / 2`` (grid of
``cell`` [m], trees grown by ``tree radius + passage / 2``, ``scipy.ndimage.label``); otherwise
it is drawn again from the next child of ``SeedSequence(seed)`` (at most ``MAX_TRIES``). So a
path exists on the true map for any robot narrower than ``passage``.
"""

from __future__ import annotations

import numpy as np

from hybridslam.checks import check_int, check_number
from hybridslam.errors import ConfigError

__all__ = ["FOREST_KEYS", "forest_layout", "free_space_connected", "place_trees", "MAX_TRIES"]

MAX_TRIES = 50
FOREST_KEYS = {
    "kind", "name", "seed", "area", "n_trees", "density", "n_goals", "min_separation",
    "clearance", "passage", "edge", "cell", "landmark_radius", "landmark_height", "loops",
}
FOREST_DEFAULTS = {
    "seed": 0, "area": [60.0, 40.0], "n_trees": 60, "density": None, "n_goals": 3,
    "min_separation": 4.0, "clearance": 3.0, "passage": 2.6, "edge": 3.0, "cell": 0.25,
}


def place_trees(n, area, rng, keep_clear, clearance, min_separation, where="forest"):
    """``n`` points (n, 2) [m] uniform in ``area`` (centred on the origin), each at least
    ``clearance`` from every point of ``keep_clear`` (Q, 2) and ``min_separation`` from each
    other (sequential rejection sampling over batches of candidates)."""
    half = np.asarray(area, float) / 2
    keep_clear = np.asarray(keep_clear, float).reshape(-1, 2)
    trees: list = []
    for _ in range(200):
        if len(trees) >= n:
            break
        cand = rng.uniform(-half, half, size=(max(2 * (n - len(trees)), 16), 2))
        d = np.linalg.norm(cand[:, None] - keep_clear[None], axis=2).min(axis=1)
        for c in cand[d >= clearance]:
            if len(trees) >= n:
                break
            if not trees or np.min(np.sum((np.asarray(trees) - c) ** 2, axis=1)) >= \
                    min_separation ** 2:
                trees.append(c)
    if len(trees) < n:
        raise ConfigError(f"{where}: cannot place {n} trees {min_separation} m apart in "
                          f"{area[0]:g} m x {area[1]:g} m (placed {len(trees)}); lower "
                          f"'n_trees' or 'min_separation'")
    return np.asarray(trees, float).reshape(-1, 2)


def free_space_connected(trees, tree_radius, points, area, passage, cell) -> bool:
    """Whether ``points`` (Q, 2) [m] are all in one free component of the rectangle ``area``
    (centred on the origin) for a disc robot of diameter ``passage`` [m] among ``trees``."""
    half = np.asarray(area, float) / 2
    nx, ny = (int(np.ceil(2 * h / cell)) + 1 for h in half)
    xs = np.linspace(-half[0], half[0], nx)
    ys = np.linspace(-half[1], half[1], ny)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    free = np.ones(gx.shape, bool)
    grow = tree_radius + passage / 2
    for cx, cy in np.asarray(trees, float).reshape(-1, 2):
        free &= (gx - cx) ** 2 + (gy - cy) ** 2 > grow * grow
    from scipy.ndimage import label

    labels, _ = label(free)
    idx = [(int(round((p[0] + half[0]) / (2 * half[0]) * (nx - 1))),
            int(round((p[1] + half[1]) / (2 * half[1]) * (ny - 1)))) for p in points]
    ids = {int(labels[i, j]) for i, j in idx}
    return 0 not in ids and len(ids) == 1


def forest_layout(data: dict, where: str) -> dict:
    """The forest's keys -> ``dict(landmarks, goals, start_pose, generator)`` (see the module
    docstring). Raises :class:`ConfigError` naming the key for bad values, or when no valid
    field is found in :data:`MAX_TRIES` draws."""
    unknown = sorted(set(data) - FOREST_KEYS)
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {', '.join(map(repr, unknown))} for "
                          f"kind: forest; valid keys: {', '.join(sorted(FOREST_KEYS))}")
    g = {k: data.get(k) if data.get(k) is not None else v for k, v in FOREST_DEFAULTS.items()}
    seed = check_int(where, "seed", g["seed"], lo=0)
    area = g["area"] if not isinstance(g["area"], (int, float)) else [g["area"]] * 2
    if len(area) != 2:
        raise ConfigError(f"{where}: key 'area' must be [width, height] [m], got {g['area']!r}")
    area = [check_number(where, "area", a, lo=0.0, lo_open=True, unit="m") for a in area]
    n_trees = check_int(where, "n_trees", g["n_trees"], lo=0)
    if g["density"] is not None:
        density = check_number(where, "density", g["density"], lo=0.0, lo_open=True,
                               unit="trees/m^2")
        n_trees = int(round(density * area[0] * area[1]))
    n_goals = check_int(where, "n_goals", g["n_goals"], lo=1)
    sep = check_number(where, "min_separation", g["min_separation"], lo=0.0, unit="m")
    clearance = check_number(where, "clearance", g["clearance"], lo=0.0, unit="m")
    passage = check_number(where, "passage", g["passage"], lo=0.0, lo_open=True, unit="m")
    edge = check_number(where, "edge", g["edge"], lo=0.0, hi=min(area) / 2, unit="m")
    cell = check_number(where, "cell", g["cell"], lo=0.0, lo_open=True, unit="m")
    radius = check_number(where, "landmark_radius", data.get("landmark_radius", 0.3), lo=0.0,
                          lo_open=True, unit="m")

    w, h = area
    start = np.array([-w / 2 + edge, 0.0, 0.0])
    for attempt, child in enumerate(np.random.SeedSequence(seed).spawn(MAX_TRIES)):
        rng = np.random.default_rng(child)
        gx = -w / 2 + edge + (w - 2 * edge) * (np.arange(n_goals) + 1) / n_goals
        goals = np.column_stack([gx, rng.uniform(-0.4 * h, 0.4 * h, n_goals)])
        keep_clear = np.vstack([start[:2], goals])
        trees = place_trees(n_trees, area, rng, keep_clear, clearance, sep, where)
        if free_space_connected(trees, radius, keep_clear, area, passage, cell):
            gen = {"kind": "forest", "seed": seed, "area": area, "n_trees": n_trees,
                   "n_goals": n_goals, "min_separation": sep, "clearance": clearance,
                   "passage": passage, "edge": edge, "cell": cell, "attempt": attempt}
            return {"landmarks": trees, "goals": goals, "start_pose": start, "generator": gen}
    raise ConfigError(
        f"{where}: no forest of {n_trees} trees in {w:g} m x {h:g} m with a passage of "
        f"{passage} m from the start to every goal in {MAX_TRIES} draws; lower 'n_trees' or "
        f"'density', or 'passage'"
    )
