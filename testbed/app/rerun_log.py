"""A Rerun recording of a run (``run.rrd``): open it with ``rerun run.rrd`` and scrub through time.

Needs ``rerun-sdk`` (the ``[viz]`` extra); :func:`require_rerun` is the one-line error the app
raises before the run when it is missing. Every snapshot frame of the scene
(:class:`testbed.app.scene.RunScene`) is logged at its time on the ``sim_time`` timeline (a
duration in seconds from the episode's start); the entities, each toggled on its own in the
viewer:

=============================  ========  ==================================================
entity                         when      what
=============================  ========  ==================================================
``world/particles``            frame     every particle's position, coloured by normalised
                                         weight (``plasma``, as in the animation)
``world/estimate/pose``        frame     the weighted mean pose
``world/truth/pose``           frame     the true pose (when known)
``world/estimate/path``        static    the whole estimated path
``world/truth/path``           static    the whole true path (when known)
``world/landmarks/estimated``  frame     the map estimate, labelled by landmark id
``world/landmarks/ellipses``   frame     their 95 % ellipses
``world/landmarks/true``       static    the true landmarks (when known)
``world/observations``         frame     the epoch's observations as rays from the mean pose
``world/moves/before|after``   frame     the particles a GA/PSO stage moved, and
``world/moves/lines``                    where to
``world/plan``                 frame     the current navigation plan (when given)
``world/obstacles``            static    the planner's obstacles (when given)
``world/waypoints``            static    the route's waypoints (when known)
``plots/position_error``       step      [m]
``plots/nees``                 step      pose NEES (3 DoF)
``plots/ess``                  epoch     effective sample size
``events/resampled``           epoch     a text entry at each resampling
=============================  ========  ==================================================

The paths are logged static (not "so far") to keep the file small: logging a growing path at
each of F frames costs ``O(F K)``; the current poses show where the run is.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from hybridslam.errors import ConfigError
from hybridslam.snapshots import frame_slice

from .plots import ellipse_points
from .scene import RunScene

__all__ = ["ENTITY_PATHS", "require_rerun", "write_rrd"]

TIMELINE = "sim_time"
# the entities every recording has (others depend on what the scene holds)
ENTITY_PATHS = ("world/particles", "world/estimate/pose", "world/estimate/path",
                "world/landmarks/estimated", "world/landmarks/ellipses", "world/observations",
                "world/moves/before", "world/moves/after", "world/moves/lines", "plots/ess")


def require_rerun():
    """The ``rerun`` module, or a :class:`ConfigError` saying how to install it."""
    try:
        import rerun
    except ImportError as err:
        raise ConfigError("record.rerun=true needs the rerun-sdk package: "
                          "pip install \".[viz]\" (or pip install rerun-sdk)") from err
    return rerun


def _colors(log_weights: np.ndarray) -> np.ndarray:
    from matplotlib import colormaps

    w = np.exp(log_weights - np.max(log_weights))
    return (colormaps["plasma"](w)[:, :3] * 255).astype(np.uint8)


def _strips(points) -> list:
    return [np.asarray(p, float) for p in points]


def write_rrd(path, scene: RunScene, application_id: str = "hybridslam") -> Path:
    """Write ``scene`` as a Rerun recording to ``path``; see the module docstring."""
    rr = require_rerun()
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    rec = rr.RecordingStream(application_id)
    rec.save(os.fspath(tmp))
    snap = scene.snapshots
    rec.log("world/estimate/path", rr.LineStrips2D([scene.pose_mean[:, :2]],
                                                   colors=[31, 119, 180]), static=True)
    if scene.truth is not None:
        rec.log("world/truth/path", rr.LineStrips2D([scene.truth[:, :2]], colors=[0, 0, 0]),
                static=True)
    if scene.landmarks is not None:
        rec.log("world/landmarks/true", rr.Points2D(scene.landmarks, colors=[0, 0, 0],
                                                    radii=0.3), static=True)
    if scene.waypoints is not None:
        rec.log("world/waypoints", rr.Points2D(scene.waypoints, colors=[150, 150, 150],
                                               radii=0.3), static=True)
    if scene.obstacles is not None and len(scene.obstacles):
        o = scene.obstacles
        rec.log("world/obstacles", rr.Ellipses2D(centers=o[:, :2],
                                                 half_sizes=np.repeat(o[:, 2:3], 2, axis=1),
                                                 colors=[150, 150, 150]), static=True)
    for f in range(scene.n_frames):
        rec.set_time(TIMELINE, duration=float(scene.frame_t[f]))
        k = scene.frame_step(f)
        rec.log("world/particles", rr.Points2D(snap["poses"][f, :, :2],
                                               colors=_colors(snap["log_weights"][f]),
                                               radii=0.12))
        pose = snap["pose_mean"][f]
        rec.log("world/estimate/pose", rr.Points2D([pose[:2]], colors=[31, 119, 180],
                                                   radii=0.35))
        if scene.truth is not None and k >= 0:
            rec.log("world/truth/pose", rr.Points2D([scene.truth[k, :2]], colors=[0, 0, 0],
                                                    radii=0.35))
        lm = frame_slice(snap, "lm", f)
        mean, cov = snap["lm_mean"][lm], snap["lm_cov"][lm]
        rec.log("world/landmarks/estimated",
                rr.Points2D(mean.reshape(-1, 2), colors=[44, 160, 44], radii=0.25,
                            labels=[str(i) for i in snap["lm_ids"][lm]]))
        rec.log("world/landmarks/ellipses", rr.LineStrips2D(
            _strips(ellipse_points(mean, cov, n=32)) if len(mean) else [],
            colors=[44, 160, 44]))
        ob = frame_slice(snap, "obs", f)
        z = snap["obs_z"][ob]
        ends = pose[:2] + z[:, :1] * np.column_stack([np.cos(pose[2] + z[:, 1]),
                                                      np.sin(pose[2] + z[:, 1])])
        rec.log("world/observations", rr.LineStrips2D([[pose[:2], e] for e in ends],
                                                      colors=[255, 127, 14]))
        mv = frame_slice(snap, "move", f)
        b, a = snap["move_before"][mv], snap["move_after"][mv]
        rec.log("world/moves/before", rr.Points2D(b.reshape(-1, 2), colors=[100, 100, 100],
                                                  radii=0.15))
        rec.log("world/moves/after", rr.Points2D(a.reshape(-1, 2), colors=[214, 39, 40],
                                                 radii=0.12))
        rec.log("world/moves/lines", rr.LineStrips2D(list(np.stack([b, a], axis=1)),
                                                     colors=[100, 100, 100]))
        plan = [p for step, p in scene.plans if step <= max(k, 0)]
        if plan:
            rec.log("world/plan", rr.LineStrips2D([np.asarray(plan[-1], float)],
                                                  colors=[23, 190, 207]))
    if scene.pose_error is not None:
        times = rr.TimeColumn(TIMELINE, duration=scene.t)
        rec.send_columns("plots/position_error", indexes=[times],
                         columns=rr.Scalars.columns(scalars=scene.pose_error))
        rec.send_columns("plots/nees", indexes=[times],
                         columns=rr.Scalars.columns(scalars=scene.nees))
    if len(scene.epoch_t):
        rec.send_columns("plots/ess", indexes=[rr.TimeColumn(TIMELINE, duration=scene.epoch_t)],
                         columns=rr.Scalars.columns(scalars=scene.ess))
    for t in scene.epoch_t[scene.resampled]:
        rec.set_time(TIMELINE, duration=float(t))
        rec.log("events/resampled", rr.TextLog("resampled"))
    rec.flush()
    rec.disconnect()
    os.replace(tmp, path)
    return path
