"""World specs: landmarks, waypoints and loops, from YAML files, mappings, or a random generator.

A world file is a plain YAML mapping (the app keeps its named worlds as the Hydra config group
``conf/world/``; finding a world by *name* is the app's job, :func:`testbed.app.paths.world_path`,
so this module never looks at the config tree)::

    name: webmap
    landmarks: [[x, y], ...]       # (N, 2) [m], world frame; ids are 0..N-1 in this order
    waypoints: [[x, y], ...]       # (W, 2) [m], visited in order, ``loops`` times
    loops: 2
    landmark_radius: 0.3           # [m] cylinder radius
    landmark_height: 2.0           # [m] cylinder height
    start_pose: [0.0, 0.0, 0.0]    # [m, m, rad], optional

A generated world gives ``n_landmarks`` (and ``seed``, ``area``, ...) instead of ``landmarks``;
it may also leave out ``waypoints``, which then form a loop through the area. See
:func:`random_landmarks` and :func:`loop_waypoints`. :func:`world_to_yaml` writes any world back
as an explicit file that loads as a new world.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hybridslam.checks import check_int, check_number
from hybridslam.errors import ConfigError

__all__ = [
    "WorldSpec",
    "load_world",
    "random_landmarks",
    "loop_waypoints",
    "world_to_yaml",
]


_COMMON_KEYS = {
    "name", "landmarks", "landmark_ids", "waypoints", "loops", "landmark_radius",
    "landmark_height", "start_pose", "goals",
}
_GENERATOR_KEYS = {
    "n_landmarks", "seed", "area", "density", "n_waypoints", "clearance", "min_separation",
}
_GENERATOR_DEFAULTS = {
    "seed": 0, "area": [230.0, 190.0], "density": None, "n_waypoints": 8, "clearance": 3.0,
    "min_separation": 2.0,
}


@dataclass(frozen=True, eq=False)
class WorldSpec:
    """A world the simulator builds.

    Attributes
    ----------
    name : str
    landmarks : (N, 2) [m]
        Cylinder centres in the world frame.
    landmark_ids : (N,) int
        The id each landmark reports in observations (0..N-1 unless the file says otherwise).
    waypoints : (W, 2) [m]
    loops : int
        How many times the waypoint list is driven.
    landmark_radius, landmark_height : float [m]
    start_pose : (3,) [m, m, rad]
    source : str
        The file the spec came from, or ``"<mapping>"``.
    generator : dict or None
        The generator parameters of a random world (seed, area, ...), for provenance.
    goals : (G, 2) [m] or None
        Goals of ``task=navigate`` (file key ``goals``; a ``kind: forest`` world makes them).
    """

    name: str
    landmarks: np.ndarray
    landmark_ids: np.ndarray
    waypoints: np.ndarray
    loops: int
    landmark_radius: float
    landmark_height: float
    start_pose: np.ndarray
    source: str = "<mapping>"
    generator: dict | None = None
    goals: np.ndarray | None = None

    @property
    def n_landmarks(self) -> int:
        return int(self.landmarks.shape[0])

    def describe(self) -> dict:
        """JSON-friendly provenance (no arrays), for episode metadata."""
        return {
            "name": self.name, "source": self.source, "n_landmarks": self.n_landmarks,
            "n_waypoints": int(self.waypoints.shape[0]), "loops": self.loops,
            "landmark_radius": self.landmark_radius, "landmark_height": self.landmark_height,
            "start_pose": [float(v) for v in self.start_pose], "generator": self.generator,
        } | ({} if self.goals is None else {"goals": self.goals.tolist()})


def _read_yaml(path: Path) -> dict:
    """A world file as a plain mapping, read with ``yaml.safe_load`` only: a world file is data
    (no Python tags, no Hydra directives; see ``docs/testbed.md``). Errors are one line naming
    the file and, for syntax errors and undecodable bytes, the line."""
    import yaml

    try:
        raw = path.read_bytes()
    except FileNotFoundError as err:
        raise ConfigError(f"world file '{path}' does not exist") from err
    except OSError as err:
        raise ConfigError(f"world file '{path}' cannot be read: {err}") from err
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        line = raw[: err.start].count(b"\n") + 1
        raise ConfigError(f"world file '{path}', line {line}: not UTF-8 text (byte "
                          f"{raw[err.start]:#04x} at offset {err.start}); a world file is YAML"
                          ) from err
    if "\x00" in text:
        line = text[: text.index("\x00")].count("\n") + 1
        raise ConfigError(f"world file '{path}', line {line}: holds a NUL byte; a world file "
                          "is YAML text")
    for number, line_text in enumerate(text.splitlines(), start=1):
        if line_text.lstrip().startswith("# @package") or line_text.lstrip().startswith(
                "#@package"):
            raise ConfigError(f"world file '{path}', line {number}: a world file is data and "
                              "must not carry Hydra directives ('# @package ...')")
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None) or getattr(err, "context_mark", None)
        where = f", line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(err, "problem", None) or str(err).splitlines()[0]
        raise ConfigError(f"world file '{path}'{where}: not valid YAML: {problem}") from err
    if not isinstance(data, Mapping):
        raise ConfigError(
            f"world file '{path}' must hold a YAML mapping, got {type(data).__name__}"
        )
    directives = sorted({"defaults", "hydra"} & set(map(str, data)))
    if directives:
        raise ConfigError(f"world file '{path}': key(s) {', '.join(map(repr, directives))} are "
                          "Hydra directives; a world file is data (landmarks, waypoints, ...)")
    return dict(data)


def _points(value, key: str, source: str, *, allow_empty: bool) -> np.ndarray:
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ConfigError(
            f"{source}: key '{key}' must be a list of [x, y] pairs [m]: {err}"
        ) from err
    if arr.size == 0 and allow_empty:
        return np.zeros((0, 2))
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] == 0:
        raise ConfigError(
            f"{source}: key '{key}' must be a non-empty list of [x, y] pairs [m], "
            f"got an array of shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        row = int(np.flatnonzero(~np.isfinite(arr).all(axis=1))[0])
        raise ConfigError(f"{source}: key '{key}' holds a non-finite value in row {row}")
    return arr


def load_world(spec, *, source: str | None = None, **overrides) -> WorldSpec:
    """Load a world from a mapping or a YAML file.

    Parameters
    ----------
    spec : Mapping, str or PathLike
        A plain mapping of the keys above (the app converts its config node first), or the
        path of a YAML world file. A world *name* such as ``webmap`` is not a path: the app
        resolves it (:func:`testbed.app.paths.world_path`).
    source : str, optional
        What error messages call the world (default: the file, or ``"<mapping>"``).
    overrides
        Replace keys of the file (e.g. ``seed=3, n_landmarks=1000`` for a random world);
        ``None`` values are ignored.

    Errors are :class:`ConfigError` naming the key and the file.
    """
    if isinstance(spec, WorldSpec):
        if overrides:
            raise ConfigError("load_world: overrides need a mapping or a file, not a WorldSpec")
        return spec
    if isinstance(spec, Mapping):
        data, src = dict(spec), source or "<mapping>"
    elif isinstance(spec, (str, os.PathLike)):
        path = Path(spec)
        data, src = _read_yaml(path), source or str(path)
    else:
        raise ConfigError(f"a world must be a mapping or a YAML path, got {spec!r}")
    data.update({k: v for k, v in overrides.items() if v is not None})
    return _from_dict(data, f"world file '{src}'" if src != "<mapping>" else "world", src)


def _from_dict(data: dict, where: str, src: str) -> WorldSpec:
    if data.get("kind") == "forest":
        return _forest(data, where, src)
    unknown = sorted(set(data) - _COMMON_KEYS - _GENERATOR_KEYS)
    if unknown:
        raise ConfigError(
            f"{where}: unknown key(s) {', '.join(map(repr, unknown))}; valid keys: "
            f"{', '.join(sorted(_COMMON_KEYS | _GENERATOR_KEYS))}"
        )
    name = str(data.get("name") or Path(src).stem or "world")
    radius = check_number(where, "landmark_radius", data.get("landmark_radius", 0.3),
                          lo=0.0, lo_open=True, unit="m")
    height = check_number(where, "landmark_height", data.get("landmark_height", 2.0),
                          lo=0.0, lo_open=True, unit="m")
    loops = check_int(where, "loops", data.get("loops", 1), lo=1)
    start = data.get("start_pose")
    try:
        start = np.zeros(3) if start is None else np.array(start, dtype=float)
    except (TypeError, ValueError):
        start = np.zeros(0)
    if start.shape != (3,) or not np.all(np.isfinite(start)):
        raise ConfigError(f"{where}: key 'start_pose' must be [x, y, theta] [m, m, rad], "
                          f"got {data.get('start_pose')!r}")

    generated = data.get("landmarks") is None
    given_gen = sorted(k for k in _GENERATOR_KEYS if data.get(k) is not None)
    generator = None
    if not generated and given_gen:
        raise ConfigError(f"{where}: give either 'landmarks' or generator keys "
                          f"({', '.join(given_gen)}), not both")
    if generated:
        if data.get("n_landmarks") is None:
            raise ConfigError(f"{where}: needs 'landmarks' (a list of [x, y]) or 'n_landmarks'")
        generator = _generator_params(data, where)

    if data.get("waypoints") is not None:
        waypoints = _points(data["waypoints"], "waypoints", where, allow_empty=False)
        if generated:  # the condition of the world's draws includes them (testbed.app.cache)
            generator["waypoints_given"] = True
    elif generated:
        wp_rng = np.random.default_rng(np.random.SeedSequence(generator["seed"]).spawn(2)[0])
        waypoints = loop_waypoints(generator["n_waypoints"], generator["area"], wp_rng)
    else:
        raise ConfigError(f"{where}: needs 'waypoints' (a list of [x, y] pairs [m])")

    if generated:
        lm_rng = np.random.default_rng(np.random.SeedSequence(generator["seed"]).spawn(2)[1])
        path = np.vstack([start[:2], waypoints, waypoints[:1]])
        with _placement_bar(generator["n_landmarks"]) as bar:
            landmarks = random_landmarks(
                generator["n_landmarks"], generator["area"], lm_rng, path=path,
                clearance=generator["clearance"], min_separation=generator["min_separation"],
                progress=lambda done, n: bar.update(done - bar.n),
            )
    else:
        landmarks = _points(data["landmarks"], "landmarks", where, allow_empty=True)

    ids = data.get("landmark_ids")
    if ids is None:
        ids = np.arange(landmarks.shape[0], dtype=np.int64)
    else:
        ids = np.asarray(ids)
        if (ids.shape != (landmarks.shape[0],) or not np.issubdtype(ids.dtype, np.integer)
                or np.any(ids < 0) or np.unique(ids).size != ids.size):
            raise ConfigError(f"{where}: key 'landmark_ids' must be {landmarks.shape[0]} "
                              f"distinct integers >= 0, got {data['landmark_ids']!r}")
        ids = ids.astype(np.int64)
    goals = None
    if data.get("goals") is not None:
        goals = _points(data["goals"], "goals", where, allow_empty=False)
    return WorldSpec(name, landmarks, ids, waypoints, loops, radius, height, start, src, generator,
                     goals)


def _forest(data: dict, where: str, src: str) -> WorldSpec:
    """A ``kind: forest`` world (:mod:`testbed.sim.forest`); its waypoints are its goals."""
    from .forest import forest_layout

    f = forest_layout(data, where)
    radius = check_number(where, "landmark_radius", data.get("landmark_radius", 0.3),
                          lo=0.0, lo_open=True, unit="m")
    height = check_number(where, "landmark_height", data.get("landmark_height", 2.0),
                          lo=0.0, lo_open=True, unit="m")
    n = f["landmarks"].shape[0]
    return WorldSpec(str(data.get("name") or "forest"), f["landmarks"], np.arange(n),
                     f["goals"].copy(), check_int(where, "loops", data.get("loops", 1), lo=1),
                     radius, height, f["start_pose"], src, f["generator"], f["goals"])


def _generator_params(data: dict, where: str) -> dict:
    g = {k: data.get(k) if data.get(k) is not None else v for k, v in _GENERATOR_DEFAULTS.items()}
    g["n_landmarks"] = check_int(where, "n_landmarks", data["n_landmarks"], lo=0)
    g["seed"] = check_int(where, "seed", g["seed"], lo=0)
    g["n_waypoints"] = check_int(where, "n_waypoints", g["n_waypoints"], lo=3)
    g["clearance"] = check_number(where, "clearance", g["clearance"], lo=0.0, unit="m")
    g["min_separation"] = check_number(where, "min_separation", g["min_separation"], lo=0.0,
                                       unit="m")
    area = list(g["area"]) if not isinstance(g["area"], (int, float)) else [g["area"]] * 2
    if len(area) != 2:
        raise ConfigError(f"{where}: key 'area' must be [width, height] [m], got {g['area']!r}")
    area = [check_number(where, "area", a, lo=0.0, lo_open=True, unit="m") for a in area]
    if g["density"] is not None:
        density = check_number(where, "density", g["density"], lo=0.0, lo_open=True,
                               unit="landmarks/m^2")
        # Keep the aspect ratio of ``area``, scale it so that n / (w h) == density.
        scale = np.sqrt(g["n_landmarks"] / density / (area[0] * area[1]))
        area = [float(area[0] * scale), float(area[1] * scale)]
        g["density"] = density
    g["area"] = area
    return g


def _placement_bar(n: int):
    """A tqdm bar on stderr that shows only once placement has taken a second (``delay``) and
    only on a terminal (``disable=None``)."""
    from tqdm import tqdm

    return tqdm(total=n, desc="placing landmarks", unit="landmark", delay=1.0, disable=None,
                leave=False)


def _segment_distance(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Distance from each of ``points`` (P, 2) to the polyline ``path`` (S+1, 2) [m]."""
    a, b = path[:-1], path[1:]
    ab = b - a
    denom = np.maximum(np.sum(ab * ab, axis=1), 1e-12)
    t = np.clip(np.einsum("psk,sk->ps", points[:, None, :] - a[None], ab) / denom, 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    return np.min(np.linalg.norm(points[:, None, :] - closest, axis=2), axis=1)


def random_landmarks(n, area, rng: np.random.Generator, *, path=None, clearance=3.0,
                     min_separation=2.0, progress=None) -> np.ndarray:
    """``n`` landmarks uniform in the rectangle ``area = [width, height]`` centred on the origin.

    Candidates closer than ``clearance`` [m] to the polyline ``path`` (P, 2) (so the robot's
    route stays clear) or than ``min_separation`` [m] to an accepted landmark are rejected.

    The placement is sequential (random sequential adsorption): each round draws
    ``max(2 (n - placed), 16)`` candidates and accepts them in order, each unless it lies
    closer than ``min_separation`` to one accepted before it. The conflicts are found with KD
    trees (:class:`scipy.spatial.cKDTree`) and the greedy pass only walks the candidate list,
    so that 100 000 landmarks take seconds; the accepted set is the same, bit for bit, as that
    of a pairwise loop over the candidates (``tests/golden/world_placements.json``).

    Parameters
    ----------
    progress : callable(placed, n), optional
        Called after each round.

    Returns
    -------
    (n, 2) [m]

    Raises
    ------
    ConfigError
        The disks of diameter ``min_separation`` cannot fit in the area at all, or 50 rounds
        did not place them.
    """
    from scipy.spatial import cKDTree

    half = np.asarray(area, dtype=float) / 2
    sep2 = min_separation**2
    # n disks of diameter min_separation never fit in the area grown by their radius
    if n and n * np.pi * sep2 / 4 > (area[0] + min_separation) * (area[1] + min_separation):
        raise ConfigError(
            f"cannot place {n} landmarks in an area of {area[0]:g} m x {area[1]:g} m with "
            f"min_separation {min_separation} m: their disks alone cover more than the area; "
            f"enlarge 'area' or set 'density' (landmarks/m^2)")
    radius = min_separation * (1 + 1e-9) + 1e-12  # a superset; the exact test is below
    accepted = np.zeros((0, 2))
    for _ in range(50):
        if accepted.shape[0] >= n:
            break
        cand = rng.uniform(-half, half, size=(max(2 * (n - accepted.shape[0]), 16), 2))
        if path is not None and clearance > 0:
            cand = cand[_segment_distance(cand, np.asarray(path, dtype=float)) >= clearance]
        blocked = np.zeros(cand.shape[0], dtype=bool)
        later = _close_pairs(cand, cand, radius, sep2, cKDTree, same=True)
        if accepted.shape[0] and cand.shape[0]:
            near = _close_pairs(cand, accepted, radius, sep2, cKDTree)
            blocked[near[:, 0]] = True
        # CSR of the conflicts (i, j), i < j: accepting i blocks every later j
        order = np.argsort(later[:, 0], kind="stable")
        first, second = later[order, 0], later[order, 1]
        starts = np.searchsorted(first, np.arange(cand.shape[0] + 1))
        need = n - accepted.shape[0]
        take = []
        for i in range(cand.shape[0]):
            if len(take) >= need:
                break
            if blocked[i]:
                continue
            take.append(i)
            blocked[second[starts[i]:starts[i + 1]]] = True
        accepted = np.vstack([accepted, cand[take]])
        if progress is not None:
            progress(min(accepted.shape[0], n), n)
    if accepted.shape[0] < n:
        raise ConfigError(
            f"cannot place {n} landmarks in an area of {area[0]:g} m x {area[1]:g} m with "
            f"min_separation {min_separation} m and clearance {clearance} m from the route "
            f"(placed {accepted.shape[0]}); enlarge 'area' or lower 'density'"
        )
    return accepted[:n]


def _close_pairs(a: np.ndarray, b: np.ndarray, radius: float, sep2: float, tree_cls, *,
                 same: bool = False) -> np.ndarray:
    """Index pairs (i into ``a``, j into ``b``) with ``|a_i - b_j|^2 < sep2``, (P, 2) int.

    With ``same`` (``a is b``) only pairs ``i < j``. The KD tree finds candidates within
    ``radius`` (slightly above the separation); the squared distance is then computed exactly
    as the pairwise loop did, ``(bx - ax)^2 + (by - ay)^2``, so rounding decides alike.
    """
    if a.shape[0] == 0 or b.shape[0] == 0 or sep2 == 0:
        return np.zeros((0, 2), dtype=np.intp)
    ta = tree_cls(a)
    if same:
        pairs = ta.query_pairs(radius, output_type="ndarray").astype(np.intp)
    else:
        sdm = ta.sparse_distance_matrix(tree_cls(b), radius, output_type="ndarray")
        pairs = np.column_stack([sdm["i"], sdm["j"]]).astype(np.intp)
    if pairs.shape[0] == 0:
        return pairs.reshape(0, 2)
    d = b[pairs[:, 1]] - a[pairs[:, 0]]
    d2 = np.sum(d**2, axis=1)
    return pairs[d2 < sep2]


def loop_waypoints(n, area, rng: np.random.Generator) -> np.ndarray:
    """``n`` waypoints on a jittered ellipse through ``area``, counter-clockwise from +x.

    The ellipse has semi-axes 0.4 width and 0.4 height; each radius is scaled by a factor
    uniform in [0.85, 1.15] so that loops differ between seeds.

    Returns
    -------
    (n, 2) [m]
    """
    angles = 2 * np.pi * np.arange(n) / n
    scale = rng.uniform(0.85, 1.15, size=n)
    semi = 0.4 * np.asarray(area, dtype=float)
    return np.column_stack([semi[0] * scale * np.cos(angles), semi[1] * scale * np.sin(angles)])


def world_to_yaml(world: WorldSpec) -> str:
    """An explicit world file for ``world`` (landmarks listed), loadable by :func:`load_world`."""
    lines = [f"# World '{world.name}' written by testbed.sim.worlds.world_to_yaml."]
    if world.generator:
        gen = ", ".join(f"{k}={v}" for k, v in world.generator.items())
        lines.append(f"# Generated from {world.source} with {gen}.")
    lines.append("# Edit freely: landmarks and waypoints are [x, y] in metres, world frame.")
    lines.append(f"name: {world.name}")
    lines.append(f"loops: {world.loops}")
    lines.append(f"landmark_radius: {world.landmark_radius!r}")
    lines.append(f"landmark_height: {world.landmark_height!r}")
    lines.append("start_pose: [" + ", ".join(f"{v:.6f}" for v in world.start_pose) + "]")
    if not np.array_equal(world.landmark_ids, np.arange(world.n_landmarks)):
        lines.append("landmark_ids: [" + ", ".join(str(int(i)) for i in world.landmark_ids) + "]")
    lines.append("landmarks:" + ("" if world.n_landmarks else " []"))
    lines += [f"  - [{x:.6f}, {y:.6f}]" for x, y in world.landmarks]
    lines.append("waypoints:")
    lines += [f"  - [{x:.6f}, {y:.6f}]" for x, y in world.waypoints]
    if world.goals is not None:  # task=navigate's, which a forest world makes
        lines.append("goals:")
        lines += [f"  - [{x:.6f}, {y:.6f}]" for x, y in world.goals]
    return "\n".join(lines) + "\n"
