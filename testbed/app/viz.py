"""The run's animation and Rerun recording: which snapshots to keep, and what to write.

``hybridslam-run`` asks :func:`snapshot_collector` for a
:class:`~hybridslam.snapshots.SnapshotCollector` when ``plots.animation`` or ``record.rerun`` is
on, passes it to the filter, and hands it to :func:`write` afterwards, which writes
``snapshots.npz`` (:func:`testbed.app.scene.save_scene`), ``animation.gif`` or ``.mp4``
(:func:`testbed.app.animation.render_animation`) and ``run.rrd``
(:func:`testbed.app.rerun_log.write_rrd`).

Subsampling: the animation holds at most ``F = plots.fps * plots.duration_s`` frames, the first
the initial state. Where the episode is known before filtering, the collector keeps every
``k``-th epoch, ``k = ceil(E / (F - 1))`` for the ``E`` epochs the filter will process, so the
file has ``1 + ceil(E / k)`` frames. A closed loop does not know ``E`` in advance: it keeps
every epoch up to ``F - 1`` and then halves what it keeps (see the collector). A Rerun recording
keeps every epoch (the animation then picks ``F`` of them, evenly spaced).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from hybridslam.snapshots import SnapshotCollector

from .scene import SNAPSHOTS_FILE, count_epochs, save_scene, scene_from_run

__all__ = ["snapshot_collector", "snapshot_stride", "write"]


def snapshot_stride(n_epochs: int, max_frames: int) -> int:
    """``k``: keep epochs 0, k, 2k, ... so that ``1 + ceil(n_epochs / k) <= max_frames``."""
    return max(1, math.ceil(n_epochs / max(1, max_frames - 1)))


def snapshot_collector(s, episode=None) -> SnapshotCollector | None:
    """The collector the settings ``s`` ask for (None: neither animation nor recording);
    ``episode``: the episode to be filtered, when known in advance."""
    if s.animation is None and not s.record_rerun:
        return None
    if s.record_rerun:
        return SnapshotCollector(every=1)
    frames = s.animation.max_frames
    if episode is None:
        return SnapshotCollector(every=1, max_frames=frames - 1)
    n = count_epochs(episode, s.filter_config.association)
    return SnapshotCollector(every=snapshot_stride(n, frames), max_frames=frames - 1)


def navigation_layers(nav, episode):
    """``(obstacles (O, 3) [x, y, radius] [m], plans [(step, (P, 2) polyline)])`` of a
    navigator (task=navigate) for the scene: the inflated discs the planner used last and every
    plan at the control step it was made."""
    obs = nav.obstacles()
    obstacles = np.column_stack([obs.centres, obs.radii]) if len(obs) else np.zeros((0, 3))
    t = np.asarray(episode.control_t)
    plans = [(int(min(np.searchsorted(t, p.t), len(t) - 1)), np.asarray(p.path, float))
             for p in nav.plans]
    return obstacles, plans


def write(out: Path, s, result, episode, snap: SnapshotCollector, progress: bool = False,
          navigator=None):
    """Write ``snapshots.npz`` and what ``s`` asks for; returns the paths written.
    ``navigator``: the run's (task=navigate), whose plans and obstacles the frames draw."""
    waypoints = s.world.waypoints if s.world is not None else None
    threshold = s.filter_config.resample_threshold if s.filter_config is not None else None
    label = f"{result.variant} (seed {result.seed}, M = {result.particles})"
    obstacles, plans = (None, None) if navigator is None else navigation_layers(navigator,
                                                                               episode)
    scene = scene_from_run(result, episode, snap.result(), label=label,
                           resample_threshold=threshold, waypoints=waypoints,
                           obstacles=obstacles, plans=plans)
    paths = [save_scene(Path(out) / SNAPSHOTS_FILE, scene)]
    if s.animation is not None:
        from .animation import render_animation

        paths.append(render_animation(Path(out) / "animation", scene, s.animation,
                                      progress=progress).path)
    if s.record_rerun:
        from .rerun_log import write_rrd

        paths.append(write_rrd(Path(out) / "run.rrd", scene))
    return paths
