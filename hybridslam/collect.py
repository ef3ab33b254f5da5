"""Per-run records of a particle filter as small collector objects.

A collector has a ``name``, four hooks the run calls (each optional), ``result()`` (kept in
``RunResult.records[name]``) and ``summary()`` (scalars merged into ``RunResult.summary``,
which :func:`hybridslam.evaluation.evaluate` puts into the metrics)::

    on_start(particles)       once, with the initial particle set, before step 0
    on_block(block: Block)    after each predicted block of control steps
    on_epoch(event: EpochEvent)   after each observation epoch
    on_scan(scan: ScanEnd)    after all epochs of one observed step

The default set is always present: :class:`PoseTrack` (``pose_track``), :class:`EpochStats`
(``epochs``), :class:`MoveRates` (``moves``) and :class:`StageWeights` (``stage_weights``).
More are passed as ``run_filter(..., collect=[...])`` (or ``OnlineRun``, ``run_variant``);
names must be unique. A collector never changes the filter: the arrays it is shown are the
filter's own, so it copies what it keeps.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ConfigError
from .estimates import pose_estimate


@dataclass(frozen=True)
class Block:
    """A predicted block: ``path`` (B, M, 3) [m, m, rad] the particles' poses after each step,
    ``weights`` (M,) normalised, ``pose_covs`` (B, M, 3, 3) per step or None (FastSLAM 1.0)."""

    path: np.ndarray
    weights: np.ndarray
    pose_covs: np.ndarray | None


@dataclass(frozen=True)
class EpochEvent:
    """One observation epoch.

    Attributes
    ----------
    index : the epoch's number in the run (0, 1, ...)
    step : the control step after which its observations were taken
    z : (J, 2) [m, rad] its observations; ids : (J,) their ids (-1 unknown)
    neff : ESS after the weight update; resampled : bool; ancestors : distinct ancestors
    particles : the :class:`~hybridslam.particles.ParticleSet` after the epoch (after
        resampling and the stages after it; log weights shifted to max 0)
    record : :class:`~hybridslam.fastslam.epoch.EpochRecord`, the stages' weights and moves
        (each move's particle indices, poses before and after)
    map_estimate : ``() -> (ids (L,), mean (L, 2), cov (L, 2, 2))``, the run's map estimate
        now (computed only when a collector asks: it costs a pass over the map)
    """

    index: int
    step: int
    z: np.ndarray
    ids: np.ndarray
    neff: float
    resampled: bool
    ancestors: int
    particles: object
    record: object
    map_estimate: object = None


@dataclass(frozen=True)
class ScanEnd:
    """After the epochs of one step: the particles, normalised ``weights`` (M,) and the
    carried ``pose_covs`` (M, 3, 3) or None."""

    step: int
    particles: object
    weights: np.ndarray
    pose_covs: np.ndarray | None


class Collector:
    """Base: every hook does nothing; :meth:`summary` is empty."""

    name = ""

    def on_start(self, particles) -> None:
        pass

    def on_block(self, block: Block) -> None:
        pass

    def on_epoch(self, event: EpochEvent) -> None:
        pass

    def on_scan(self, scan: ScanEnd) -> None:
        pass

    def result(self):
        raise NotImplementedError

    def summary(self) -> dict:
        return {}


class PoseTrack(Collector):
    """The pose estimate after every control step (:func:`~hybridslam.estimates.pose_estimate`:
    weighted mean, circular heading, mixture covariance) and the best particle's pose; the last
    step of an observed block is replaced by the estimate after its epochs.

    ``result()``: dict of ``pose_mean`` (K, 3), ``pose_cov`` (K, 3, 3), ``best_pose`` (K, 3).
    """

    name = "pose_track"

    def __init__(self):
        self._means, self._covs, self._best = [], [], []

    def on_block(self, block):
        mean, cov = pose_estimate(block.path, block.weights, block.pose_covs)
        self._means.append(mean)
        self._covs.append(cov)
        # a copy: a view would keep the block's whole (B, M, 3) path alive for the run (at
        # M = 10 000 on the webmap, 2.1 GB of paths)
        self._best.append(block.path[:, int(np.argmax(block.weights))].copy())

    def on_scan(self, scan):
        poses = scan.particles.poses
        mean, cov = pose_estimate(poses, scan.weights, scan.pose_covs)
        self._means[-1][-1] = mean
        self._covs[-1][-1] = cov
        self._best[-1][-1] = poses[int(np.argmax(scan.weights))]

    def latest(self) -> np.ndarray:
        """The latest weighted mean pose (3,)."""
        return self._means[-1][-1].copy()

    def result(self):
        def cat(xs, shape):
            return np.concatenate(xs) if xs else np.zeros(shape)

        return {"pose_mean": cat(self._means, (0, 3)), "pose_cov": cat(self._covs, (0, 3, 3)),
                "best_pose": cat(self._best, (0, 3))}


class EpochStats(Collector):
    """Per epoch: ``epoch_step`` (E,) int, ``neff`` (E,), ``ancestors`` (E,) int,
    ``resampled`` (E,) bool."""

    name = "epochs"

    def __init__(self):
        self._step, self._neff, self._anc, self._res = [], [], [], []

    def on_epoch(self, event):
        self._step.append(event.step)
        self._neff.append(event.neff)
        self._anc.append(event.ancestors)
        self._res.append(event.resampled)

    def result(self):
        return {"epoch_step": np.asarray(self._step, dtype=np.int64),
                "neff": np.asarray(self._neff, dtype=float),
                "ancestors": np.asarray(self._anc, dtype=np.int64),
                "resampled": np.asarray(self._res, dtype=bool)}


@dataclass
class StageMoves:
    """One stage's counts over a run: ``epochs`` called, ``moved`` by a faithful move,
    ``proposed`` and ``accepted`` by a corrected one (None where its move never counted)."""

    epochs: int = 0
    moved: int | None = None
    proposed: int | None = None
    accepted: int | None = None

    @property
    def acceptance(self) -> float | None:
        return None if self.proposed is None else self.accepted / max(self.proposed, 1)


class MoveRates(Collector):
    """How often each stage ran and moved. ``result()``: ``{label: StageMoves}``;
    ``summary()``: ``{label}_epochs``, ``{label}_moved`` (faithful), ``{label}_proposed``,
    ``{label}_accepted``, ``{label}_acceptance`` (corrected), as the metrics report them."""

    name = "moves"

    def __init__(self):
        self._stages: dict[str, StageMoves] = {}

    def on_epoch(self, event):
        for call in event.record.stages:
            self._stages.setdefault(call.label, StageMoves()).epochs += 1
        for mv in event.record.moves:
            s = self._stages[mv.label]
            if mv.proposed is None:
                s.moved = (s.moved or 0) + len(mv.indices)
            else:
                s.proposed = (s.proposed or 0) + int(mv.proposed)
                s.accepted = (s.accepted or 0) + len(mv.indices)

    def result(self):
        return dict(self._stages)

    def summary(self):
        out = {}
        for label, s in self._stages.items():
            out[f"{label}_epochs"] = s.epochs
            for key in ("moved", "proposed", "accepted", "acceptance"):
                value = getattr(s, key)
                if value is not None:
                    out[f"{label}_{key}"] = value
        return out


class StageWeights(Collector):
    """Every epoch's log weights before and after each recorded stage: ``result()`` is a list
    of ``{epoch, stage, before (M,), after (M,)}`` (see
    :func:`hybridslam.soft.weights_record_arrays`).

    ``labels`` : the stages to record (None: all).
    """

    name = "stage_weights"

    def __init__(self, labels=None):
        self.labels = None if labels is None else set(labels)
        self._records = []

    @classmethod
    def for_config(cls, config) -> StageWeights:
        """The stages ``config`` asks to record (all with ``record_weights``)."""
        if config.record_weights:
            return cls(None)
        return cls([s.label for s in config.stages if s.record_weights])

    def on_epoch(self, event):
        for call in event.record.stages:
            if self.labels is None or call.label in self.labels:
                self._records.append({"epoch": event.index, "stage": call.label,
                                      "before": call.before, "after": call.after})

    def result(self):
        return list(self._records)


def default_collectors(config) -> list:
    """The collectors every particle-filter run has, in this order, then those its stages
    add (a stage's ``collectors()``, e.g. a resample-move's statistics)."""
    extra = [c for s in config.stages for c in (getattr(s, "collectors", list)())]
    return [PoseTrack(), EpochStats(), MoveRates(), StageWeights.for_config(config)] + extra


def check_names(collectors) -> None:
    names = [c.name for c in collectors]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup or not all(isinstance(n, str) and n for n in names):
        raise ConfigError(f"collector names must be unique non-empty strings; got {names}")
