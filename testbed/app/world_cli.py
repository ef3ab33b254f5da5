"""``hybridslam-world NAME``: draw a world, photograph its pybullet scene, write it as YAML.

NAME is a world in ``conf/world`` (``webmap``, ``simple``, ``random``) or a YAML path. Writes
``OUT/NAME_map.png`` (matplotlib: landmarks, their ids, the waypoint loop, the start pose) and
``OUT/NAME_camera.png`` (pybullet's tiny renderer in a DIRECT client, an oblique view), and
with ``--write-yaml PATH`` an explicit world file (landmarks listed) that loads as a new world::

    hybridslam-world random --n-landmarks 300 --seed 7 --write-yaml worlds/forest.yaml
    hybridslam-world worlds/forest.yaml --out pictures

Known errors print one line and exit with status 2.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

from hybridslam.errors import HybridSlamError

from ..sim.worlds import WorldSpec, load_world, world_to_yaml
from .paths import world_names, world_path

__all__ = ["main", "plot_world", "camera_view"]


def plot_world(world: WorldSpec, path: Path) -> Path:
    """Draw landmarks, waypoints and the start pose to ``path`` (PNG)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 7), dpi=120)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    lm, wp = world.landmarks, world.waypoints
    ax.scatter(lm[:, 0], lm[:, 1], s=12 if world.n_landmarks > 200 else 25, c="tab:red",
               marker="o", label=f"{world.n_landmarks} landmarks (r = {world.landmark_radius} m)")
    if world.n_landmarks <= 100:
        for (x, y), i in zip(lm, world.landmark_ids, strict=True):
            ax.annotate(str(int(i)), (x, y), textcoords="offset points", xytext=(3, 3),
                        fontsize=6, color="tab:red")
    loop = np.vstack([wp, wp[:1]])
    ax.plot(loop[:, 0], loop[:, 1], "-", color="tab:green", lw=1, label="waypoint loop")
    ax.plot(wp[:, 0], wp[:, 1], "s", color="tab:green", ms=4)
    for i, (x, y) in enumerate(wp):
        ax.annotate(f"w{i}", (x, y), textcoords="offset points", xytext=(3, -9), fontsize=6,
                    color="tab:green")
    x, y, th = world.start_pose
    ax.plot([x, wp[0, 0]], [y, wp[0, 1]], ":", color="tab:green", lw=1)
    span = max(np.ptp(np.vstack([lm, wp]), axis=0).max() if world.n_landmarks else 10.0, 10.0)
    ax.arrow(x, y, 0.04 * span * np.cos(th), 0.04 * span * np.sin(th), width=0.006 * span,
             color="tab:blue", label="start")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"world '{world.name}': {world.waypoints.shape[0]} waypoints x {world.loops} "
                 f"loop(s)")
    ax.grid(True, lw=0.3)
    ax.legend(loc="best", fontsize=7, framealpha=0.8)
    fig.savefig(path)
    return path


def camera_view(world: WorldSpec, path: Path, width: int = 1024, height: int = 768) -> Path:
    """Build ``world`` in a DIRECT pybullet client and save an oblique camera image to ``path``."""
    import matplotlib.image

    from ..sim.robot import RobotConfig
    from ..sim.world import World

    pts = np.vstack([world.landmarks, world.waypoints, world.start_pose[None, :2]])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre, extent = (lo + hi) / 2, max(float(np.max(hi - lo)), 10.0)
    with World() as w, tempfile.TemporaryDirectory(prefix="hybridslam-urdf-") as tmp:
        w.build(world, RobotConfig(), tmp)
        w.add_markers(world.waypoints, radius=max(extent / 250, 0.3))
        eye = [centre[0], centre[1] - 0.65 * extent, 0.75 * extent]
        rgb = w.camera_image(width, height, eye, [centre[0], centre[1] + 0.08 * extent, 0.0])
    matplotlib.image.imsave(path, rgb)
    return path


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="hybridslam-world",
        description="Render a world to PNG (map and pybullet camera) and optionally write it "
                    "as an editable YAML world file.",
    )
    p.add_argument("name", help=f"world name ({', '.join(world_names())}) or a YAML path")
    p.add_argument("--out", default=".", help="directory for the PNGs (default: .)")
    p.add_argument("--seed", type=int, default=None, help="seed of a generated world")
    p.add_argument("--n-landmarks", type=int, default=None,
                   help="number of landmarks of a generated world")
    p.add_argument("--write-yaml", default=None, metavar="PATH",
                   help="write the world (landmarks listed) to this YAML file")
    p.add_argument("--no-camera", action="store_true", help="skip the pybullet camera image")
    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        world = load_world(world_path(args.name), seed=args.seed, n_landmarks=args.n_landmarks)
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        written = [plot_world(world, out / f"{world.name}_map.png")]
        if not args.no_camera:
            written.append(camera_view(world, out / f"{world.name}_camera.png"))
        if args.write_yaml:
            target = Path(args.write_yaml)
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_text(world_to_yaml(world))
            written.append(target)
    except HybridSlamError as err:
        print(f"hybridslam-world: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:
        print(f"hybridslam-world: error: {err}", file=sys.stderr)
        return 2
    for path in written:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
