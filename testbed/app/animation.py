"""Animate runs: the particle cloud, the map and the errors over time, as a GIF or an MP4.

Each frame is one snapshot epoch (:mod:`hybridslam.snapshots`), drawn in the world frame
(:class:`_MapPanel`): the true path so far (black) and the estimated one (blue); every
particle's position coloured by its normalised weight ``w / max w`` (``plasma``: dark = light
weight, yellow = the heaviest); the estimated landmarks (green) with their 95 % ellipses
(:func:`testbed.app.plots.ellipse_points`) and the true ones (black ``+``); the epoch's
observations as rays from the mean pose (orange); the particles a GA/PSO stage moved, before
(grey rings) and after (red dots) joined by a line; "resampled" when the epoch resampled; and,
when given, the planner's obstacles (grey discs) and its current plan (cyan). An inset (lower
right) shows the same around the particle cloud, whose size a world-scale view hides: a square
window centred on the particles' median, 0.5, 1, 2, 5, 10, 20 or 50 m wide (the smallest that
holds them; :func:`_zoom_half_width`). Below, a time panel
(:class:`_TimePanel`): position error, pose NEES (3 DoF, log scale) with its single-run 95 %
chi-square band, and the ESS with the particle count and the resampling threshold; a cursor
marks the frame's time.

Two or more scenes render side by side on one time axis (``hybridslam-compare``): frame ``i``
is the first scene's snapshot ``i``; every other scene shows its latest snapshot at that time.

Frames are drawn with matplotlib's Agg canvas and written by Pillow (GIF, every frame quantised
to an adaptive palette) or by matplotlib's ffmpeg writer (MP4; ffmpeg from ``PATH`` or the
binary of the ``imageio-ffmpeg`` package).
"""

from __future__ import annotations

import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hybridslam.checks import check_choice, check_int, check_number, set_fields
from hybridslam.errors import ConfigError
from hybridslam.metrics import nees_band
from hybridslam.snapshots import frame_slice

from .plots import ellipse_points
from .scene import RunScene

__all__ = ["AnimationOptions", "Rendered", "ffmpeg_path", "render_animation", "PARTICLE_CMAP"]

PARTICLE_CMAP = "plasma"


@dataclass(frozen=True)
class AnimationOptions:
    """``plots.*`` options of the animation.

    fps : frames per second of the file [1/s]
    duration_s : longest playing time [s]; the run is subsampled to at most
        ``fps * duration_s`` frames (fewer when it has fewer epochs)
    dpi : pixels per inch of the 7.5 x 9 in figure (a comparison is wider)
    format : ``auto`` (MP4 if ffmpeg is found, else GIF), ``gif`` or ``mp4``
    """

    fps: float = 10.0
    duration_s: float = 20.0
    dpi: int = 80
    format: str = "auto"

    def __post_init__(self):
        set_fields(self,
                   fps=check_number("plots", "fps", self.fps, lo=0.0, lo_open=True, hi=100.0,
                                    unit="1/s"),
                   duration_s=check_number("plots", "duration_s", self.duration_s, lo=0.0,
                                           lo_open=True, unit="s"),
                   dpi=check_int("plots", "dpi", self.dpi, lo=10, hi=600))
        check_choice("plots", "format", self.format, ("auto", "gif", "mp4"))

    @property
    def max_frames(self) -> int:
        """The most frames a file holds (>= 2)."""
        return max(2, int(round(self.fps * self.duration_s)))

    def resolved_format(self) -> str:
        if self.format != "auto":
            return self.format
        return "mp4" if ffmpeg_path() else "gif"


def ffmpeg_path() -> str | None:
    """An ffmpeg executable: on ``PATH``, else the one ``imageio-ffmpeg`` ships, else None."""
    found = shutil.which("ffmpeg")
    if found:
        return found
    try:
        import imageio_ffmpeg
    except ImportError:
        return None
    try:
        return imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError:
        return None


@dataclass(frozen=True)
class Rendered:
    """What :func:`render_animation` wrote: the file, its frame count and size in pixels, the
    render wall and CPU time of this process [s], and per map panel
    ``(xlim, ylim, (x0, y0, x1, y1) pixel box)``."""

    path: Path
    frames: int
    width: int
    height: int
    wall_s: float
    panels: tuple
    cpu_s: float = 0.0

    def to_pixel(self, xy, panel: int = 0) -> np.ndarray:
        """(n, 2) world points [m] of map panel ``panel`` -> (n, 2) ``(column, row)`` pixels
        of a frame (row 0 at the top)."""
        (xa, xb), (ya, yb), (x0, y0, x1, y1) = self.panels[panel]
        xy = np.asarray(xy, float).reshape(-1, 2)
        col = x0 + (xy[:, 0] - xa) / (xb - xa) * (x1 - x0)
        up = y0 + (xy[:, 1] - ya) / (yb - ya) * (y1 - y0)
        return np.column_stack([col, self.height - up])


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _limits(scene: RunScene, margin: float = 0.08):
    pts = [scene.pose_mean[:, :2], scene.snapshots["poses"][:, :, :2].reshape(-1, 2)]
    for extra in (scene.truth, scene.landmarks, scene.waypoints):
        if extra is not None:
            pts.append(np.asarray(extra)[:, :2])
    pts = np.concatenate(pts)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = margin * max(float(np.max(hi - lo)), 1.0)
    return (lo[0] - pad, hi[0] + pad), (lo[1] - pad, hi[1] + pad)


ZOOM_HALF_WIDTHS = (0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 25.0)  # [m] the zoom inset's choices


def _zoom_half_width(xy: np.ndarray) -> float:
    """Half-width of the zoom window [m]: the smallest of :data:`ZOOM_HALF_WIDTHS` holding
    every particle with room to spare (steps, not a continuous zoom, so it does not breathe)."""
    spread = float(np.max(np.abs(xy - np.median(xy, axis=0)))) if len(xy) else 0.0
    for h in ZOOM_HALF_WIDTHS:
        if 1.6 * spread <= h:
            return h
    return ZOOM_HALF_WIDTHS[-1]


class _Layers:
    """The per-frame artists of one map axes (the world view or its zoom inset)."""

    def __init__(self, ax, scene: RunScene, zoom: bool):
        from matplotlib.collections import LineCollection

        big = 1.0 if zoom else 0.0  # markers a little larger in the zoom
        if scene.obstacles is not None and len(scene.obstacles):
            from matplotlib.collections import EllipseCollection

            o = scene.obstacles
            ax.add_collection(EllipseCollection(
                2 * o[:, 2], 2 * o[:, 2], 0.0, units="xy", offsets=o[:, :2],
                offset_transform=ax.transData, facecolors="0.6", alpha=0.35, zorder=1))
        if scene.landmarks is not None:
            ax.plot(*scene.landmarks.T, "+", color="black", ms=6 + 2 * big,
                    label="true landmarks", zorder=2)
        if scene.waypoints is not None:
            ax.plot(*scene.waypoints.T, "s", mfc="none", color="0.6", ms=5, zorder=2)
        self.plan, = ax.plot([], [], "--", color="tab:cyan", lw=1.5, label="plan", zorder=3)
        self.truth, = ax.plot([], [], "-", color="black", lw=1.2, label="true path", zorder=3)
        self.est, = ax.plot([], [], "-", color="tab:blue", lw=1.2, label="estimate", zorder=3)
        self.rays = ax.add_collection(LineCollection([], colors="tab:orange", lw=0.8,
                                                     alpha=0.7, zorder=4))
        self.ellipses = ax.add_collection(LineCollection([], colors="tab:green", lw=0.9,
                                                         zorder=4))
        self.lms = ax.scatter([], [], marker="x", color="tab:green", s=20, zorder=5,
                              label="estimated landmarks")
        self.move_lines = ax.add_collection(LineCollection([], colors="0.4", lw=0.6, zorder=6))
        self.before = ax.scatter([], [], s=14 + 10 * big, facecolors="none", edgecolors="0.4",
                                 lw=0.7, zorder=6, label="moved: before")
        self.after = ax.scatter([], [], s=6 + 6 * big, color="tab:red", zorder=7,
                                label="moved: after")
        self.cloud = ax.scatter([], [], s=9 + 9 * big, c=[], cmap=PARTICLE_CMAP, vmin=0.0,
                                vmax=1.0, lw=0, zorder=8, label="particles (by weight)")


class _MapPanel:
    """The world-frame view of one run, with a zoom inset on the particle cloud (lower right;
    see the module docstring)."""

    def __init__(self, ax, scene: RunScene, show_legend: bool):
        self.ax, self.scene = ax, scene
        ax.set_aspect("equal", adjustable="box")
        xlim, ylim = _limits(scene)
        ax.set_xlim(*xlim)
        ax.set_ylim(*ylim)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title(scene.label, fontsize=10)
        self.zoom = ax.inset_axes([0.66, 0.01, 0.33, 0.33], zorder=10)
        self.zoom.set_aspect("equal", adjustable="box")
        self.zoom.set_xticks([])
        self.zoom.set_yticks([])
        self.layers = [_Layers(ax, scene, zoom=False), _Layers(self.zoom, scene, zoom=True)]
        self.text = ax.text(0.02, 0.98, "", transform=ax.transAxes, va="top", fontsize=8,
                            family="monospace", zorder=11,
                            bbox={"facecolor": "white", "alpha": 0.7, "lw": 0})
        self.zoom_text = self.zoom.text(0.03, 0.97, "", transform=self.zoom.transAxes,
                                        va="top", fontsize=6, zorder=11)
        if show_legend:
            ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.09), ncol=4, fontsize=6,
                      markerscale=1.5, frameon=False)

    def update(self, f: int) -> None:
        s, snap = self.scene, self.scene.snapshots
        k = s.frame_step(f)
        n = k + 1
        poses, lw = snap["poses"][f], snap["log_weights"][f]
        w = np.exp(lw - np.max(lw))
        order = np.argsort(w)  # the heaviest on top
        lm = frame_slice(snap, "lm", f)
        mean, cov = snap["lm_mean"][lm], snap["lm_cov"][lm]
        ellipses = list(ellipse_points(mean, cov, n=32)) if len(mean) else []
        ob = frame_slice(snap, "obs", f)
        z, pose = snap["obs_z"][ob], snap["pose_mean"][f]
        ends = pose[:2] + z[:, :1] * np.column_stack([np.cos(pose[2] + z[:, 1]),
                                                      np.sin(pose[2] + z[:, 1])])
        rays = [np.array([pose[:2], e]) for e in ends]
        mv = frame_slice(snap, "move", f)
        b, a = snap["move_before"][mv], snap["move_after"][mv]
        plan = [p for step, p in s.plans if step <= max(k, 0)]
        plan_xy = np.asarray(plan[-1], float).reshape(-1, 2) if plan else np.zeros((0, 2))
        for layer in self.layers:
            if s.truth is not None:
                layer.truth.set_data(s.truth[:n, 0], s.truth[:n, 1])
            layer.est.set_data(s.pose_mean[:n, 0], s.pose_mean[:n, 1])
            layer.cloud.set_offsets(poses[order, :2])
            layer.cloud.set_array(w[order])
            layer.lms.set_offsets(mean if len(mean) else np.zeros((0, 2)))
            layer.ellipses.set_segments(ellipses)
            layer.rays.set_segments(rays)
            layer.before.set_offsets(b if len(b) else np.zeros((0, 2)))
            layer.after.set_offsets(a if len(a) else np.zeros((0, 2)))
            layer.move_lines.set_segments(list(np.stack([b, a], axis=1)))
            layer.plan.set_data(plan_xy[:, 0], plan_xy[:, 1])
        h = _zoom_half_width(poses[:, :2])
        c = np.median(poses[:, :2], axis=0)
        self.zoom.set_xlim(c[0] - h, c[0] + h)
        self.zoom.set_ylim(c[1] - h, c[1] + h)
        self.zoom_text.set_text(f"zoom: {2 * h:g} m wide")
        t = s.frame_t[f]
        ess = 1.0 / np.sum((w / np.sum(w)) ** 2)
        lines = [f"t {t:7.1f} s  epoch {int(snap['epoch'][f]):5d}", f"ESS {ess:6.1f} / {len(w)}"]
        if len(b):
            labels = snap["stage_labels"]
            stages = sorted({str(labels[i]) for i in snap["move_stage"][mv]})
            lines.append(f"moved {len(b):4d} ({', '.join(stages)})")
        if snap["resampled"][f]:
            lines.append("resampled")
        self.text.set_text("\n".join(lines))
        self.text.set_color("tab:red" if snap["resampled"][f] else "black")


class _TimePanel:
    """Position error, NEES and ESS of every scene over time, drawn up to the cursor."""

    COLORS = ("tab:blue", "tab:purple", "tab:brown", "tab:olive")

    def __init__(self, axes, scenes: list[RunScene]):
        ax_err, ax_nees, ax_ess = axes
        self.axes, self.scenes = axes, scenes
        t_end = max(float(s.t[-1]) for s in scenes)
        for ax in axes:
            ax.set_xlim(0.0, t_end)
            ax.tick_params(labelsize=7)
        lo, hi = nees_band(3, 1)
        ax_nees.axhspan(lo, hi, color="tab:green", alpha=0.15, lw=0)
        ax_nees.axhline(3.0, color="tab:green", lw=0.6)
        ax_nees.set_yscale("log")
        m = max(s.particles for s in scenes)
        ax_ess.axhline(m, color="0.5", lw=0.6, ls=":")
        thr = scenes[0].resample_threshold
        if thr is not None:
            ax_ess.axhline(thr * scenes[0].particles, color="tab:red", lw=0.6, ls="--")
        ax_ess.set_ylim(0, 1.05 * m)
        ax_err.set_ylabel("error [m]", fontsize=7)
        ax_nees.set_ylabel("NEES", fontsize=7)
        ax_ess.set_ylabel("ESS", fontsize=7)
        ax_ess.set_xlabel("time [s]", fontsize=8)
        self.lines = []
        err_max, nees_lo, nees_hi = 1e-3, lo, hi
        for i, s in enumerate(scenes):
            c = self.COLORS[i % len(self.COLORS)]
            label = s.label if len(scenes) > 1 else None
            self.lines.append((ax_err.plot([], [], color=c, lw=1, label=label)[0],
                               ax_nees.plot([], [], color=c, lw=1)[0],
                               ax_ess.plot([], [], color=c, lw=1)[0],
                               ax_ess.plot([], [], "|", color="tab:red", ms=5)[0]))
            if s.pose_error is not None:
                err_max = max(err_max, float(np.nanmax(s.pose_error)))
            if s.nees is not None and np.isfinite(s.nees).any():
                nees_lo = min(nees_lo, float(np.nanmin(s.nees[s.nees > 0], initial=lo)))
                nees_hi = max(nees_hi, float(np.nanmax(s.nees)))
        ax_err.set_ylim(0, 1.05 * err_max)
        ax_nees.set_ylim(max(nees_lo * 0.5, 1e-3), nees_hi * 2.0)
        if len(scenes) > 1:
            ax_err.legend(fontsize=6, loc="upper left")
        self.cursors = [ax.axvline(0.0, color="0.3", lw=0.8) for ax in axes]

    def update(self, t: float) -> None:
        for s, (err, nees, ess, res) in zip(self.scenes, self.lines, strict=True):
            n = int(np.searchsorted(s.t, t, side="right"))
            if s.pose_error is not None:
                err.set_data(s.t[:n], s.pose_error[:n])
                nees.set_data(s.t[:n], s.nees[:n])
            e = int(np.searchsorted(s.epoch_t, t, side="right"))
            ess.set_data(s.epoch_t[:e], s.ess[:e])
            r = s.resampled[:e]
            res.set_data(s.epoch_t[:e][r], np.zeros(int(r.sum())) + 0.03 * s.particles)
        for c in self.cursors:
            c.set_xdata([t, t])


class _GifSink:
    """Pillow GIF: every frame quantised to an adaptive palette, written at the end."""

    def __init__(self, path: Path, fps: float):
        self.path, self.frames = path, []
        self.duration_ms = int(round(1000.0 / fps))

    def add(self, rgba: np.ndarray) -> None:
        from PIL import Image

        img = Image.fromarray(np.ascontiguousarray(rgba[..., :3]))
        self.frames.append(img.quantize(colors=255, method=Image.Quantize.FASTOCTREE))

    def close(self) -> None:
        first, *rest = self.frames
        first.save(self.path, save_all=True, append_images=rest, duration=self.duration_ms,
                   loop=0, optimize=False)


class _Mp4Sink:
    """An ffmpeg pipe of raw RGB frames -> H.264 MP4 (yuv420p, so that browsers play it)."""

    def __init__(self, path: Path, fps: float, size: tuple[int, int]):
        import subprocess

        exe = ffmpeg_path()
        if exe is None:
            raise ConfigError("plots.format=mp4 needs ffmpeg (on PATH, or pip install "
                              "imageio-ffmpeg, part of the [viz] extra); use plots.format=gif")
        w, h = size
        self.proc = subprocess.Popen(
            [exe, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24",
             "-s", f"{w}x{h}", "-r", f"{fps}", "-i", "-", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2",
             "-pix_fmt", "yuv420p", "-c:v", "libx264", str(path)],
            stdin=subprocess.PIPE)

    def add(self, rgba: np.ndarray) -> None:
        self.proc.stdin.write(np.ascontiguousarray(rgba[..., :3]).tobytes())

    def close(self) -> None:
        self.proc.stdin.close()
        if self.proc.wait() != 0:
            raise ConfigError(f"ffmpeg failed writing the animation (exit {self.proc.returncode})")


def _frame_plan(scenes: list[RunScene], max_frames: int) -> list[list[int]]:
    """Per output frame, the snapshot index of every scene (see the module docstring)."""
    lead = scenes[0]
    idx = np.unique(np.round(np.linspace(0, lead.n_frames - 1,
                                         min(lead.n_frames, max_frames))).astype(int))
    plan = []
    for i in idx:
        t = lead.frame_t[i]
        row = [int(i)]
        for s in scenes[1:]:
            row.append(max(0, int(np.searchsorted(s.frame_t, t, side="right")) - 1))
        plan.append(row)
    return plan


def render_animation(path, scenes: RunScene | list[RunScene], options: AnimationOptions,
                     progress: bool = False) -> Rendered:
    """Draw ``scenes`` (one run, or several side by side) into ``path`` (.gif or .mp4, as
    ``options.resolved_format()`` says; the suffix is replaced to match).

    ``progress``: a tqdm bar over the frames on stderr.
    """
    t0, c0 = time.perf_counter(), time.process_time()
    scenes = [scenes] if isinstance(scenes, RunScene) else list(scenes)
    if not scenes:
        raise ConfigError("render_animation needs at least one scene")
    fmt = options.resolved_format()
    path = Path(path).with_suffix("." + fmt)
    plt = _pyplot()
    n = len(scenes)
    fig = plt.figure(figsize=(7.5 * n if n > 1 else 7.5, 9.0), dpi=options.dpi)
    grid = fig.add_gridspec(4, n, height_ratios=(6.0, 1.0, 1.0, 1.0), hspace=0.45,
                            left=0.1 / n ** 0.5, right=0.97, top=0.96, bottom=0.06)
    panels = [_MapPanel(fig.add_subplot(grid[0, i]), s, show_legend=(i == 0))
              for i, s in enumerate(scenes)]
    time_axes = [fig.add_subplot(grid[r, :]) for r in (1, 2, 3)]
    for ax in time_axes[1:]:
        ax.sharex(time_axes[0])
    panel_t = _TimePanel(time_axes, scenes)
    fig.canvas.draw()
    width, height = fig.canvas.get_width_height()
    boxes = tuple((p.ax.get_xlim(), p.ax.get_ylim(), tuple(p.ax.bbox.extents)) for p in panels)
    sink = _GifSink(path, options.fps) if fmt == "gif" else _Mp4Sink(path, options.fps,
                                                                       (width, height))
    frames = _frame_plan(scenes, options.max_frames)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(frames), desc=f"rendering {path.name}", unit="frame",
                   file=sys.stderr, dynamic_ncols=True, leave=False)
    try:
        for row in frames:
            for panel, f in zip(panels, row, strict=True):
                panel.update(f)
            panel_t.update(float(scenes[0].frame_t[row[0]]))
            fig.canvas.draw()
            sink.add(np.asarray(fig.canvas.buffer_rgba()))
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
        plt.close(fig)
    sink.close()
    return Rendered(path, len(frames), width, height, time.perf_counter() - t0, boxes,
                    time.process_time() - c0)
