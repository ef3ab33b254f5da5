"""World specs: landmarks, waypoints and loops, from YAML files, mappings, or a random generator.

A world file is a plain YAML mapping (it doubles as a Hydra config-group file in
``conf/world/``)::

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
    "WORLD_CONF_DIR",
    "WorldSpec",
    "load_world",
    "world_names",
    "random_landmarks",
    "loop_waypoints",
    "world_to_yaml",
]


def _world_conf_dir() -> Path:
    # An installed wheel carries the config tree as testbed/conf; a checkout has it in conf/.
    here = Path(__file__).resolve().parents[1]
    for path in (here / "conf" / "world", here.parent / "conf" / "world"):
        if path.is_dir():
            return path
    return here.parent / "conf" / "world"


WORLD_CONF_DIR = _world_conf_dir()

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


def world_names() -> list[str]:
    """Names of the world files in ``conf/world/``."""
    return sorted(p.stem for p in WORLD_CONF_DIR.glob("*.yaml"))


def _read_yaml(path: Path) -> dict:
    import yaml

    try:
        text = path.read_text()
    except FileNotFoundError as err:
        raise ConfigError(f"world file '{path}' does not exist") from err
    except OSError as err:
        raise ConfigError(f"world file '{path}' cannot be read: {err}") from err
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise ConfigError(f"world file '{path}' is not valid YAML: {err}") from err
    if not isinstance(data, Mapping):
        raise ConfigError(
            f"world file '{path}' must hold a YAML mapping, got {type(data).__name__}"
        )
    return dict(data)


def _resolve(name_or_path: str | os.PathLike) -> Path:
    text = os.fspath(name_or_path)
    path = Path(text)
    if path.suffix in (".yaml", ".yml") or os.sep in text or path.exists():
        return path
    candidate = WORLD_CONF_DIR / f"{text}.yaml"
    if not candidate.exists():
        raise ConfigError(
            f"unknown world '{text}': not a file and not in {WORLD_CONF_DIR}; "
            f"known worlds: {', '.join(world_names()) or '(none)'}"
        )
    return candidate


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
    """Load a world from a mapping (what Hydra passes), a YAML path, or a name in ``conf/world``.

    ``overrides`` replace keys of the file (e.g. ``seed=3, n_landmarks=1000`` for a random
    world). Errors are :class:`ConfigError` naming the key and the file.
    """
    if isinstance(spec, WorldSpec):
        if overrides:
            raise ConfigError("load_world: overrides need a mapping or a file, not a WorldSpec")
        return spec
    if type(spec).__module__.startswith("omegaconf"):
        from omegaconf import OmegaConf

        spec = OmegaConf.to_container(spec, resolve=True)
    if isinstance(spec, Mapping):
        data, src = dict(spec), source or "<mapping>"
    elif isinstance(spec, (str, os.PathLike)):
        path = _resolve(spec)
        data, src = _read_yaml(path), source or str(path)
    else:
        raise ConfigError(f"a world must be a mapping, a YAML path or a name, got {spec!r}")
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
    elif generated:
        wp_rng = np.random.default_rng(np.random.SeedSequence(generator["seed"]).spawn(2)[0])
        waypoints = loop_waypoints(generator["n_waypoints"], generator["area"], wp_rng)
    else:
        raise ConfigError(f"{where}: needs 'waypoints' (a list of [x, y] pairs [m])")

    if generated:
        lm_rng = np.random.default_rng(np.random.SeedSequence(generator["seed"]).spawn(2)[1])
        path = np.vstack([start[:2], waypoints, waypoints[:1]])
        landmarks = random_landmarks(
            generator["n_landmarks"], generator["area"], lm_rng, path=path,
            clearance=generator["clearance"], min_separation=generator["min_separation"],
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


def _segment_distance(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Distance from each of ``points`` (P, 2) to the polyline ``path`` (S+1, 2) [m]."""
    a, b = path[:-1], path[1:]
    ab = b - a
    denom = np.maximum(np.sum(ab * ab, axis=1), 1e-12)
    t = np.clip(np.einsum("psk,sk->ps", points[:, None, :] - a[None], ab) / denom, 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    return np.min(np.linalg.norm(points[:, None, :] - closest, axis=2), axis=1)


def random_landmarks(n, area, rng: np.random.Generator, *, path=None, clearance=3.0,
                     min_separation=2.0) -> np.ndarray:
    """``n`` landmarks uniform in the rectangle ``area = [width, height]`` centred on the origin.

    Candidates closer than ``clearance`` [m] to the polyline ``path`` (P, 2) (so the robot's
    route stays clear) or than ``min_separation`` [m] to an accepted landmark are rejected.

    Returns
    -------
    (n, 2) [m]
    """
    half = np.asarray(area, dtype=float) / 2
    accepted = np.zeros((0, 2))
    for _ in range(50):
        if accepted.shape[0] >= n:
            break
        cand = rng.uniform(-half, half, size=(max(2 * (n - accepted.shape[0]), 16), 2))
        if path is not None and clearance > 0:
            cand = cand[_segment_distance(cand, np.asarray(path, dtype=float)) >= clearance]
        keep = list(accepted)
        for c in cand:
            if len(keep) >= n:
                break
            if not keep or np.min(np.sum((np.asarray(keep) - c) ** 2, axis=1)) >= min_separation**2:
                keep.append(c)
        accepted = np.asarray(keep, dtype=float).reshape(-1, 2)
    if accepted.shape[0] < n:
        raise ConfigError(
            f"cannot place {n} landmarks in an area of {area[0]:g} m x {area[1]:g} m with "
            f"min_separation {min_separation} m and clearance {clearance} m from the route "
            f"(placed {accepted.shape[0]}); enlarge 'area' or lower 'density'"
        )
    return accepted[:n]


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
    return "\n".join(lines) + "\n"
