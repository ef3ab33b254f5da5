"""Cost of the animation and the Rerun recording of a run: snapshots, rendering, the .rrd.

    python benchmarks/bench_animation.py                  # the default run: webmap, two loops,
                                                          # ga_pso_fastslam, 100 particles
    python benchmarks/bench_animation.py world=simple variant=fastslam1

Simulates the run's episode once (the app, ``plots=false``), then on that episode measures:
the filter without and with the snapshot collector (every epoch kept, and the animation's
stride), the render of the animation (``plots.*`` defaults: 200 frames at 10 fps, 80 dpi, GIF,
and the same as MP4 when ffmpeg is found) per frame and in total, and the ``.rrd`` writer.
Target: the default run's animation renders in under a minute on one core.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from hydra import compose, initialize_config_dir

from hybridslam.episode import load_episode
from hybridslam.snapshots import SnapshotCollector
from hybridslam.variants import run_variant
from testbed.app.animation import AnimationOptions, ffmpeg_path, render_animation
from testbed.app.config import build_settings, conf_dir
from testbed.app.run import run
from testbed.app.scene import count_epochs, scene_from_run
from testbed.app.viz import snapshot_stride

TARGET_RENDER_S = 60.0


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def main(argv: list[str]) -> int:
    overrides = ["progress=false", "plots=false", *argv]
    with initialize_config_dir(version_base="1.3", config_dir=str(conf_dir()), job_name="bench"):
        cfg = compose(config_name="config", overrides=overrides)
    s = build_settings(cfg, overrides)
    with tempfile.TemporaryDirectory(prefix="bench-animation-") as tmp:
        tmp = Path(tmp)
        run(cfg, tmp / "run", overrides)
        episode = load_episode(tmp / "run" / "episode.npz")
        spec = dict(s.variant)
        n_epochs = count_epochs(episode, s.filter_config.association)
        opts = AnimationOptions(format="gif")
        stride = snapshot_stride(n_epochs, opts.max_frames)
        rows = []
        base, t_plain = _timed(lambda: run_variant(episode, spec, s.seed))
        rows.append(("filter, no collector", t_plain, ""))
        for every, label in ((1, "every epoch"), (stride, f"every {stride}th epoch")):
            snap = SnapshotCollector(every=every, max_frames=None if every == 1
                                     else opts.max_frames - 1)
            result, t = _timed(lambda snap=snap: run_variant(episode, spec, s.seed,
                                                             collect=[snap]))
            frames = snap.result()
            rows.append((f"filter + snapshots, {label}", t,
                         f"{len(frames['epoch'])} frames, +{t - t_plain:.2f} s"))
        label = f"{result.variant} (seed {s.seed}, M = {result.particles})"
        scene = scene_from_run(result, episode, frames, label=label,
                               resample_threshold=s.filter_config.resample_threshold,
                               waypoints=s.world.waypoints)
        rendered = render_animation(tmp / "animation", scene, opts)
        size_mb = rendered.path.stat().st_size / 1e6
        rows.append(("render GIF", rendered.wall_s,
                     f"{rendered.frames} frames {rendered.width}x{rendered.height}, "
                     f"{1e3 * rendered.wall_s / rendered.frames:.0f} ms/frame "
                     f"(CPU {1e3 * rendered.cpu_s / rendered.frames:.0f}), {size_mb:.1f} MB"))
        if ffmpeg_path():
            mp4 = render_animation(tmp / "animation", scene,
                                   AnimationOptions(format="mp4"))
            rows.append(("render MP4", mp4.wall_s,
                         f"{1e3 * mp4.wall_s / mp4.frames:.0f} ms/frame "
                         f"(CPU {1e3 * mp4.cpu_s / mp4.frames:.0f}), "
                         f"{mp4.path.stat().st_size / 1e6:.1f} MB"))
        try:
            from testbed.app.rerun_log import write_rrd

            snap = SnapshotCollector(every=1)
            result = run_variant(episode, spec, s.seed, collect=[snap])
            full = scene_from_run(result, episode, snap.result(), label=label)
            path, t = _timed(lambda: write_rrd(tmp / "run.rrd", full))
            rows.append(("write run.rrd, every epoch", t,
                         f"{full.n_frames} frames, {path.stat().st_size / 1e6:.1f} MB"))
        except ImportError:
            rows.append(("write run.rrd", float("nan"), "rerun-sdk not installed"))
    print(f"\n{episode.n_steps} steps, {n_epochs} epochs, "
          f"{' '.join(argv) or 'default run'}\n")
    print(f"{'phase':<36}{'wall [s]':>10}  notes")
    for name, t, note in rows:
        print(f"{name:<36}{t:>10.2f}  {note}")
    verdict = "meets" if rendered.cpu_s < TARGET_RENDER_S else "MISSES"
    print(f"\nrender {rendered.wall_s:.1f} s wall, {rendered.cpu_s:.1f} s CPU: {verdict} the "
          f"{TARGET_RENDER_S:.0f} s target")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
