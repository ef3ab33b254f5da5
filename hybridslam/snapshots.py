"""Per-epoch snapshots of a particle filter, for animations and recordings.

:class:`SnapshotCollector` is a :class:`~hybridslam.collect.Collector`: passed to
:func:`hybridslam.runner.run_filter` (or :class:`~hybridslam.runner.OnlineRun`) as
``collect=[SnapshotCollector(every=k)]``, it keeps the initial particle set as frame 0
(``on_start``) and, after every observation epoch's update, resampling and stages
(``on_epoch``), every ``every``-th epoch (epochs 0, k, 2k, ...); when more than ``max_frames``
would be kept it doubles ``k`` and drops every other frame, so that a run of unknown length
holds at most ``max_frames`` frames (besides frame 0).

A kept frame holds, for F frames of M particles:

=================  ============  ===========================================================
``epoch``          (F,)          epoch index (-1: the initial state before step 0)
``step``           (F,)          control step after which the epoch's scan was taken (-1)
``poses``          (F, M, 3)     every particle's pose [m, m, rad]
``log_weights``    (F, M)        their log weights after the epoch (max shifted to 0)
``pose_mean``      (F, 3)        the weighted mean pose
``resampled``      (F,)          whether this epoch resampled
``resamples``      (F,)          resamplings since the previous kept frame (this one included)
``lm_*``           ragged        the map estimate: ``lm_ids`` (L,), ``lm_mean`` (L, 2) [m],
                                 ``lm_cov`` (L, 2, 2) [m^2]; frame f's rows are
                                 ``lm_offsets[f]:lm_offsets[f + 1]``
``obs_*``          ragged        the epoch's observations ``obs_z`` (J, 2) [m, rad] and
                                 ``obs_id`` (J,) (-1 unknown), offsets ``obs_offsets``
``move_*``         ragged        the particles a GA/PSO stage moved at this epoch: positions
                                 ``move_before`` and ``move_after`` (P, 2) [m] and the stage
                                 index ``move_stage`` (P,) into ``stage_labels``, offsets
                                 ``move_offsets``
``stage_labels``   (S,) str      labels of the stages that moved particles, in order of
                                 their first move
``every``          ()            the final epoch stride k
=================  ============  ===========================================================

Moved particles come from the epoch's record (:class:`~hybridslam.fastslam.epoch.MoveEvent`:
indices, poses before and after). The collector reads arrays only, so it changes no number of
the run, and its time is not filter time.
"""

from __future__ import annotations

import numpy as np

from .collect import Collector
from .errors import ConfigError
from .estimates import pose_estimate

__all__ = ["SnapshotCollector", "frame_slice"]

class SnapshotCollector(Collector):
    """Keep every ``every``-th epoch's particle set, map and observations (module docstring).

    Parameters
    ----------
    every : keep epochs 0, every, 2 every, ... (>= 1)
    max_frames : at most this many epochs kept (>= 2; None: no limit); ``every`` doubles when
        exceeded
    """

    name = "snapshots"

    def __init__(self, every: int = 1, max_frames: int | None = None):
        if isinstance(every, bool) or not isinstance(every, int | np.integer) or every < 1:
            raise ConfigError(f"snapshots: every={every!r} must be an integer >= 1")
        if max_frames is not None and (not isinstance(max_frames, int | np.integer)
                                       or max_frames < 2):
            raise ConfigError(f"snapshots: max_frames={max_frames!r} must be an integer >= 2")
        self.every = int(every)
        self.max_frames = None if max_frames is None else int(max_frames)
        self._frames: list[dict] = []
        self._initial: dict | None = None
        self._pending: list = []  # moves since the last kept frame
        self._labels: list[str] = []
        self._resamples = 0

    # --- collector hooks ---------------------------------------------------------------------
    def on_start(self, particles) -> None:
        """Keep the initial particle set as frame 0."""
        self._initial = self._snapshot(particles, -1, -1, np.zeros((0, 2)),
                                       np.zeros(0, np.int64), False, [], None)

    def on_epoch(self, event) -> None:
        """After one epoch (:class:`~hybridslam.collect.EpochEvent`)."""
        e = event.index
        self._resamples += int(event.resampled)
        self._pending += [self._move(mv) for mv in event.record.moves if len(mv.indices)]
        if e % self.every:
            return
        self._frames.append(self._snapshot(event.particles, e, event.step, event.z, event.ids,
                                           event.resampled, self._pending,
                                           event.map_estimate))
        self._pending, self._resamples = [], 0
        if self.max_frames is not None and len(self._frames) > self.max_frames:
            self.every *= 2
            self._frames = [f for f in self._frames if f["epoch"] % self.every == 0]

    def _move(self, mv):
        if mv.label not in self._labels:
            self._labels.append(mv.label)
        return (self._labels.index(mv.label), mv.before[:, :2].copy(), mv.after[:, :2].copy())

    def _snapshot(self, p, epoch, step, z, ids, resampled, moves, map_estimate) -> dict:
        w = p.weights()
        if map_estimate is None:  # before step 0 the map is empty
            lm_ids, lm_mean, lm_cov = np.zeros(0, np.int64), np.zeros((0, 2)), np.zeros((0, 2, 2))
        else:
            lm_ids, lm_mean, lm_cov = map_estimate()
        mean, _ = pose_estimate(p.poses[None], w)
        return {
            "epoch": epoch, "step": int(step), "poses": p.poses.copy(),
            "log_weights": p.log_weights - np.max(p.log_weights), "pose_mean": mean[0],
            "resampled": bool(resampled), "resamples": self._resamples,
            "lm_ids": np.asarray(lm_ids, np.int64), "lm_mean": lm_mean, "lm_cov": lm_cov,
            "obs_z": np.asarray(z, float).reshape(-1, 2),
            "obs_id": np.asarray(ids, np.int64).reshape(-1),
            "moves": moves,
        }

    # --- result -----------------------------------------------------------------------------
    def result(self) -> dict:
        """The kept frames as arrays (see the module docstring), ready for ``numpy.savez``."""
        if self._initial is None:
            raise ConfigError("snapshots: the collector was never started (on_start) by a run")
        frames = [self._initial, *self._frames]

        def ragged(key, shape, dtype=float):
            parts = [np.asarray(f[key], dtype).reshape((-1, *shape)) for f in frames]
            offsets = np.concatenate([[0], np.cumsum([len(x) for x in parts])])
            return np.concatenate(parts), offsets.astype(np.int64)

        out = {
            "epoch": np.array([f["epoch"] for f in frames], np.int64),
            "step": np.array([f["step"] for f in frames], np.int64),
            "poses": np.stack([f["poses"] for f in frames]),
            "log_weights": np.stack([f["log_weights"] for f in frames]),
            "pose_mean": np.stack([f["pose_mean"] for f in frames]),
            "resampled": np.array([f["resampled"] for f in frames], bool),
            "resamples": np.array([f["resamples"] for f in frames], np.int64),
            "stage_labels": np.array(self._labels, dtype=str),
            "every": np.array(self.every, np.int64),
        }
        out["lm_ids"], out["lm_offsets"] = ragged("lm_ids", (), np.int64)
        out["lm_mean"], _ = ragged("lm_mean", (2,))
        out["lm_cov"], _ = ragged("lm_cov", (2, 2))
        out["obs_z"], out["obs_offsets"] = ragged("obs_z", (2,))
        out["obs_id"], _ = ragged("obs_id", (), np.int64)
        before, after, stage, counts = [], [], [], []
        for f in frames:
            n = 0
            for index, b, a in f["moves"]:
                before.append(b)
                after.append(a)
                stage.append(np.full(len(b), index, np.int64))
                n += len(b)
            counts.append(n)
        out["move_before"] = np.concatenate(before) if before else np.zeros((0, 2))
        out["move_after"] = np.concatenate(after) if after else np.zeros((0, 2))
        out["move_stage"] = np.concatenate(stage) if stage else np.zeros(0, np.int64)
        out["move_offsets"] = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        return out


def frame_slice(snapshots: dict, kind: str, f: int) -> slice:
    """Rows of frame ``f`` in the ragged arrays of ``kind`` (``lm``, ``obs`` or ``move``)."""
    off = snapshots[f"{kind}_offsets"]
    return slice(int(off[f]), int(off[f + 1]))
