"""``hybridslam-compare RUN_A RUN_B``: two runs of the same episode in one animation, side by side.

    hybridslam-run world=simple variant=fastslam1 plots.animation=true hydra.run.dir=runs/a
    hybridslam-run episode=runs/a/episode.npz variant=ga_pso_fastslam plots.animation=true \\
        hydra.run.dir=runs/b
    hybridslam-compare runs/a runs/b --out compare.gif

Each run directory needs its ``snapshots.npz`` (written by ``plots.animation=true`` or
``record.rerun=true``) and its ``episode.npz``. Runs whose episodes differ are refused: the
episodes' digests (:func:`hybridslam.identity.episode_sha256`, computed from the arrays, so the
files' compression does not matter) must agree. Errors are one line on stderr and exit 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hybridslam.errors import ConfigError, HybridSlamError

from .animation import AnimationOptions, render_animation
from .scene import RunScene, load_scene

__all__ = ["require_same_episode", "compare", "main"]


def require_same_episode(scenes: list[RunScene], names: list[str]) -> None:
    """Raise :class:`ConfigError` unless every scene replays the same episode."""
    first = scenes[0].episode_sha256
    for scene, name in zip(scenes[1:], names[1:], strict=True):
        if scene.episode_sha256 != first:
            raise ConfigError(
                f"runs '{names[0]}' and '{name}' are of different episodes (episode_sha256 "
                f"{first[:12]}... and {scene.episode_sha256[:12]}...); replay one run's "
                f"episode.npz with the other variant (episode=PATH) to compare them")


def compare(run_dirs, out, options: AnimationOptions | None = None,
            progress: bool = False):
    """Render the runs in ``run_dirs`` side by side into ``out``; returns the
    :class:`~testbed.app.animation.Rendered`."""
    names = [str(d) for d in run_dirs]
    if len(names) < 2:
        raise ConfigError("hybridslam-compare needs at least two run directories")
    scenes = [load_scene(d) for d in run_dirs]
    require_same_episode(scenes, names)
    return render_animation(out, scenes, options or AnimationOptions(), progress=progress)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="hybridslam-compare",
        description="Animate two (or more) runs of the same episode side by side.")
    parser.add_argument("runs", nargs="+", metavar="RUN_DIR",
                        help="run output directories holding snapshots.npz and episode.npz")
    parser.add_argument("--out", default="compare.gif",
                        help="output file; its suffix follows --format (default compare.gif)")
    defaults = AnimationOptions()
    parser.add_argument("--fps", type=float, default=defaults.fps)
    parser.add_argument("--duration-s", type=float, default=defaults.duration_s)
    parser.add_argument("--dpi", type=int, default=defaults.dpi)
    parser.add_argument("--format", default="gif", choices=("auto", "gif", "mp4"))
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    try:
        options = AnimationOptions(fps=args.fps, duration_s=args.duration_s, dpi=args.dpi,
                                   format=args.format)
        rendered = compare([Path(r) for r in args.runs], Path(args.out), options,
                           progress=not args.no_progress and sys.stderr.isatty())
    except HybridSlamError as err:
        print(f"hybridslam-compare: error: {' '.join(str(err).split())}", file=sys.stderr)
        return 2
    print(f"{rendered.path} ({rendered.frames} frames, {rendered.width}x{rendered.height})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
