"""Run a filter over an episode: one call, estimates over time, metrics, filter time apart.

The runner walks the episode's control steps in blocks that end at observation epochs, so the
motion model of a whole block is a few array operations (:func:`models.motion.propagate_block`).
Observations of one step that name a landmark twice are split into consecutive epochs.

:class:`OnlineRun` is the same loop driven one control step at a time, for a simulator that
steers by the estimate (closed loop). Both draw random numbers in the same order, so a replay of
a closed-loop recording through :func:`run_filter` reproduces its numbers.
"""

from __future__ import annotations

import time

import numpy as np

from .checks import check_finite_array
from .collect import Block, EpochEvent, ScanEnd, check_names, default_collectors
from .config import FilterConfig
from .episode import Episode
from .errors import ConfigError, InputError
from .estimates import particle_map_estimate
from .fastslam import FastSLAM
from .noise import resolve_estimator_noise
from .readings import episode_cov_scale
from .result import RunResult

__all__ = ["OnlineRun", "RunResult", "run_filter", "split_epochs"]


def split_epochs(obs_step, obs_id):
    """Group observations into epochs: ``[(step, rows), ...]`` in time order, each epoch naming
    a known landmark at most once (repeats go to a following epoch at the same step)."""
    epochs = []
    if len(obs_step) == 0:
        return epochs
    if obs_step[0] == obs_step[-1]:
        known = obs_id[obs_id >= 0].tolist()
        if len(set(known)) == len(known):
            return [(int(obs_step[0]), np.arange(len(obs_step)))]
    bounds = np.flatnonzero(np.diff(obs_step)) + 1
    for rows in np.split(np.arange(len(obs_step)), bounds):
        ids = obs_id[rows]
        pending = rows
        while len(pending):
            ids = obs_id[pending]
            # first occurrence of each known id, and every unknown (-1) observation
            _, first = np.unique(ids, return_index=True)
            take = np.zeros(len(pending), dtype=bool)
            take[first] = True
            take |= ids < 0
            epochs.append((int(obs_step[pending[0]]), pending[take]))
            pending = pending[~take]
    return epochs


def _epochs_of_step(step, ids):
    """:func:`split_epochs` of one step's observations: the usual case, each known id at most
    once, is one epoch of all rows, found without numpy's set routines."""
    id_list = ids.tolist()
    known = [i for i in id_list if i >= 0]
    if id_list and len(set(known)) == len(known):
        return [(step, np.arange(len(id_list)))]
    return split_epochs(np.full(len(ids), step), ids)


class OnlineRun:
    """Drive a filter step by step and record what the collectors collect (module docstring).

    ``step`` takes one control step and the observations taken after it. ``collect``: more
    :class:`~hybridslam.collect.Collector` objects besides the default set.
    """

    def __init__(self, config: FilterConfig, initial_pose, odometry_cov, observation_cov,
                 seed: int, n_steps_hint: int = 0, collect=()):
        self.config = config
        self.seed = int(seed)
        self.filter = FastSLAM(
            config, initial_pose, odometry_cov, observation_cov, np.random.default_rng(seed)
        )
        defaults = default_collectors(config)
        self.track, self.epoch_stats = defaults[0], defaults[1]
        # the default records are the filter's output (filter time); extra collectors
        # (animation snapshots, ...) are not filter time
        self._defaults, self._extras = defaults, list(collect)
        self.collectors = defaults + self._extras
        check_names(self.collectors)
        # unknown association: the episode rows of each scan, to score the association
        self._scan_rows: list[np.ndarray] = []
        self._n_obs = 0
        self._n_epochs = 0
        self.filter_wall_s = 0.0
        for c in self.collectors:
            c.on_start(self.filter.particles)

    def _notify(self, hook: str, arg) -> float:
        """Call ``hook(arg)`` on every collector; returns the extra collectors' time [s]."""
        for c in self._defaults:
            getattr(c, hook)(arg)
        if not self._extras:
            return 0.0
        t0 = time.perf_counter()
        for c in self._extras:
            getattr(c, hook)(arg)
        return time.perf_counter() - t0

    def advance(self, odometry, dt, cov_scale=None):
        """Predict through ``B`` steps (B, 2), (B,) without observations; ``cov_scale`` (B,) or
        None: a factor on each step's odometry covariance (:meth:`FastSLAM.predict`)."""
        t0 = time.perf_counter()
        f = self.filter
        path = f.predict(odometry, dt, cov_scale)
        block = Block(path, f.particles.weights(), f.path_pose_covs)
        extra_s = self._notify("on_block", block)
        self.filter_wall_s += time.perf_counter() - t0 - extra_s

    def observe(self, step, z, ids):
        """Process the observations (J, 2), (J,) taken after control step ``step``."""
        t0 = time.perf_counter()
        f = self.filter
        ids = np.asarray(ids)
        if self.config.association == "known":
            epochs = _epochs_of_step(step, ids)
        else:
            # the ids are not used at all: one scan, whatever they say
            epochs = [(step, np.arange(len(ids)))]
            self._scan_rows.append(self._n_obs + np.arange(len(ids)))
        self._n_obs += len(ids)
        extra_s = 0.0
        for _, rows in epochs:
            if self.config.association == "known":
                rep = f.update(z[rows], ids[rows])
            else:
                rep = f.update_unknown(z[rows])
            event = EpochEvent(self._n_epochs, step, z[rows], ids[rows], rep.neff,
                               rep.resampled, rep.ancestors, f.particles, rep.record,
                               self.map_estimate)
            self._n_epochs += 1
            extra_s += self._notify("on_epoch", event)
        scan = ScanEnd(step, f.particles, f.particles.weights(), f.pose_covs())
        extra_s += self._notify("on_scan", scan)
        self.filter_wall_s += time.perf_counter() - t0 - extra_s

    def step(self, odometry_row, dt, z=None, ids=None, step_index=None, cov_scale=None):
        """One control step: ``odometry_row`` (2,) [m/s, rad/s] over ``dt`` [s], then the
        observations ``z`` (J, 2) with ``ids`` (J,) taken after it (step ``step_index``).
        Non-finite input is an :class:`~hybridslam.errors.InputError` naming it."""
        odo = check_finite_array("OnlineRun.step", "odometry_row", odometry_row, (2,))
        if odo.shape[0] != 1:
            raise InputError(f"OnlineRun.step: odometry_row must be one [v, omega], got "
                             f"{odo.shape[0]} rows")
        step_dt = check_finite_array("OnlineRun.step", "dt", dt)
        if z is not None and len(z):
            z = check_finite_array("OnlineRun.step", "z", z, (2,))
            ids = np.asarray(ids).reshape(-1)
            if ids.shape[0] != z.shape[0]:
                raise InputError(f"OnlineRun.step: {z.shape[0]} observations but "
                                 f"{ids.shape[0]} ids")
        self.advance(odo, step_dt, None if cov_scale is None else np.asarray([cov_scale], float))
        if z is not None and len(z):
            self.observe(step_index, z, ids)

    def _map(self, w):
        f = self.filter
        unknown = self.config.association == "unknown"
        known = None
        if unknown and f.associator is not None:
            known = f.associator.reported(f.particles)  # tentative landmarks are not reported
        slots, lm_mean, lm_cov = particle_map_estimate(
            f.particles, w, "best" if unknown else self.config.map_estimate, known)
        ids = slots if unknown else f.slot_ids[slots]
        return np.asarray(ids, dtype=np.int64), lm_mean, lm_cov, known

    def map_estimate(self):
        """The map estimate now: ``ids (L,), mean (L, 2) [m], cov (L, 2, 2) [m^2]`` (with
        unknown association the best particle's confirmed landmarks, slot numbers as ids)."""
        return self._map(self.filter.particles.weights())[:3]

    def pose_estimate(self):
        """The latest weighted mean pose (3,)."""
        return self.track.latest()

    def finish(self, total_wall_s: float = 0.0, obs_true_id=None) -> RunResult:
        """The run's :class:`RunResult`. With unknown association the map is the best
        particle's confirmed landmarks (slot numbers as ids, ``extras['ids_are_slots']``) and,
        given the true id of every observation passed to :meth:`observe` (J_total,),
        ``extras`` also scores the association (``association_error_rate`` etc., see
        ``docs/baselines.md``)."""
        f = self.filter
        t0 = time.perf_counter()
        w = f.particles.weights()
        unknown = self.config.association == "unknown"
        ids, lm_mean, lm_cov, known = self._map(w)
        self.filter_wall_s += time.perf_counter() - t0
        extras = {}
        if unknown:
            extras["ids_are_slots"] = True
            if obs_true_id is not None and f.associator is not None:
                best = int(np.argmax(w))
                extras.update(f.associator.statistics(
                    best, self._scan_rows, np.asarray(obs_true_id), known[best]
                ))
        records = {c.name: c.result() for c in self.collectors}
        summary = {}
        for c in self.collectors:
            summary.update(c.summary())
        track, stats = records[self.track.name], records[self.epoch_stats.name]
        return RunResult(
            variant=self.config.name,
            seed=self.seed,
            pose_mean=track["pose_mean"],
            pose_cov=track["pose_cov"],
            best_pose=track["best_pose"],
            epoch_step=stats["epoch_step"],
            neff=stats["neff"],
            ancestors=stats["ancestors"],
            resampled=stats["resampled"],
            landmark_ids=np.asarray(ids, dtype=np.int64),
            landmark_mean=lm_mean,
            landmark_cov=lm_cov,
            particles=self.config.particles,
            filter_wall_s=self.filter_wall_s,
            # the caller's total so far, plus this call's own time
            total_wall_s=total_wall_s + (time.perf_counter() - t0),
            extras=extras,
            records=records,
            summary=summary,
        )


def run_filter(episode: Episode, config: FilterConfig, seed: int = 0,
               progress=None, collect=()) -> RunResult:
    """Run ``config`` over ``episode`` with ``seed``; see :class:`RunResult`.

    ``progress`` is an optional ``callable(steps_done, total_steps)``, called after every
    observation epoch and at the end (for a progress bar; its time counts as the runner's).
    ``collect``: collectors besides the default set (:mod:`hybridslam.collect`).
    The odometry covariance of bridged steps is scaled by the episode's
    ``meta["odometry_cov_scale"]`` (:func:`hybridslam.readings.episode_cov_scale`).
    """
    t_start = time.perf_counter()
    odo_cov, obs_cov = resolve_estimator_noise(config, episode.odometry_cov,
                                               episode.observation_cov)
    run = OnlineRun(config, episode.initial_pose, odo_cov, obs_cov, seed, collect=collect)
    if config.association == "known" and np.any(episode.obs_id < 0):
        raise ConfigError(
            "the episode has observations with unknown association (obs_id -1); "
            "use association=unknown"
        )
    z = np.stack([episode.obs_range, episode.obs_bearing], axis=1)
    ids = episode.obs_id
    scale = episode_cov_scale(episode)

    def part(lo, hi=None):
        return None if scale is None else scale[lo:hi]

    next_step = 0
    steps = np.unique(episode.obs_step)
    bounds = np.searchsorted(episode.obs_step, steps, side="left")
    ends = np.append(bounds[1:], len(ids))[: len(steps)]
    for k, lo, hi in zip(steps.tolist(), bounds.tolist(), ends.tolist(), strict=True):
        run.advance(episode.odometry[next_step : k + 1], episode.control_dt[next_step : k + 1],
                    part(next_step, k + 1))
        next_step = k + 1
        run.observe(k, z[lo:hi], ids[lo:hi])
        if progress is not None:
            progress(next_step, episode.n_steps)
    if next_step < episode.n_steps:
        run.advance(episode.odometry[next_step:], episode.control_dt[next_step:],
                    part(next_step))
    if progress is not None:
        progress(episode.n_steps, episode.n_steps)
    return run.finish(total_wall_s=time.perf_counter() - t_start, obs_true_id=episode.obs_true_id)
