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
from dataclasses import dataclass, field

import numpy as np

from .config import FilterConfig
from .episode import Episode
from .errors import ConfigError
from .estimates import map_estimate, pose_estimate


@dataclass
class RunResult:
    """Estimates over time and the run's bookkeeping.

    Attributes
    ----------
    variant : name of the configuration
    seed : the filter's seed
    pose_mean : (K, 3) weighted mean pose after each control step [m, m, rad]
    pose_cov : (K, 3, 3) its covariance
    best_pose : (K, 3) the highest-weight particle's pose
    epoch_step : (E,) control step of each observation epoch
    neff : (E,) effective sample size after each epoch's weight update
    ancestors : (E,) distinct initial ancestors alive after each epoch
    resampled : (E,) bool
    landmark_ids : (L,) ids of the estimated landmarks (slot numbers where ids are unknown)
    landmark_mean : (L, 2) [m]; landmark_cov : (L, 2, 2) [m^2]
    filter_wall_s : wall time spent in the filter (prediction, update, estimates) [s]
    total_wall_s : wall time of the whole call [s]
    extras : variant-specific records (per-stage weights, association statistics)
    """

    variant: str
    seed: int
    pose_mean: np.ndarray
    pose_cov: np.ndarray
    best_pose: np.ndarray
    epoch_step: np.ndarray
    neff: np.ndarray
    ancestors: np.ndarray
    resampled: np.ndarray
    landmark_ids: np.ndarray
    landmark_mean: np.ndarray
    landmark_cov: np.ndarray
    particles: int
    filter_wall_s: float = 0.0
    total_wall_s: float = 0.0
    extras: dict = field(default_factory=dict)

    @property
    def resamples(self) -> int:
        return int(np.sum(self.resampled))


def resolve_noise(config: FilterConfig, episode: Episode) -> tuple[np.ndarray, np.ndarray]:
    """The odometry and observation covariances the filter assumes: the config's where set,
    else the episode's nominal ones; either scaled by the config's inflation factors."""
    odo = config.odometry_cov if config.odometry_cov is not None else episode.odometry_cov
    obs = config.observation_cov if config.observation_cov is not None else episode.observation_cov
    if odo is None:
        raise ConfigError("odometry_cov is set neither in the filter config nor in the episode")
    if obs is None:
        raise ConfigError("observation_cov is set neither in the filter config nor in the episode")
    return odo * config.odometry_cov_scale, obs * config.observation_cov_scale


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


def make_filter(config: FilterConfig, initial_pose, odometry_cov, observation_cov, rng):
    """Build the filter a configuration names, with its soft-computing stages attached."""
    from .fastslam import FastSLAM

    needs_prior = any(getattr(s, "needs_prior", False) for s in config.stages)
    filt = FastSLAM(config, initial_pose, odometry_cov, observation_cov, rng, needs_prior)
    for stage in config.stages:
        stage.attach(filt)
    return filt


class OnlineRun:
    """Drive a filter step by step and record its estimates (see the module docstring).

    ``step`` takes one control step and the observations taken after it.

    ``collect`` : collectors (e.g. :class:`hybridslam.snapshots.SnapshotCollector`), each
    started with the filter (``start(filt)``, if it has one) and called after every observation
    epoch (``on_epoch(filt, step, z, ids, report)``); their time is not filter time.
    """

    def __init__(self, config: FilterConfig, initial_pose, odometry_cov, observation_cov,
                 seed: int, n_steps_hint: int = 0, collect=()):
        self.config = config
        self.seed = int(seed)
        self.filter = make_filter(
            config, initial_pose, odometry_cov, observation_cov, np.random.default_rng(seed)
        )
        self._means, self._covs, self._best = [], [], []
        self._epoch_step, self._neff, self._anc, self._res = [], [], [], []
        # unknown association: the episode rows of each scan, to score the association
        self._scan_rows: list[np.ndarray] = []
        self._n_obs = 0
        self.filter_wall_s = 0.0
        self.collect = list(collect)
        for c in self.collect:
            if hasattr(c, "start"):
                c.start(self.filter)

    def _record_block(self, path):
        f = self.filter
        w = f.particles.weights()
        covs = f.path_pose_covs if self.config.proposal == "fastslam2" else None
        mean, cov = pose_estimate(path, w, covs)
        self._means.append(mean)
        self._covs.append(cov)
        self._best.append(path[:, int(np.argmax(w))])

    def _replace_last_estimate(self):
        f = self.filter
        w = f.particles.weights()
        covs = f.particles.pose_covs if self.config.proposal == "fastslam2" else None
        mean, cov = pose_estimate(f.particles.poses, w, covs)
        self._means[-1][-1] = mean
        self._covs[-1][-1] = cov
        self._best[-1][-1] = f.particles.poses[int(np.argmax(w))]

    def advance(self, odometry, dt):
        """Predict through ``B`` steps (B, 2), (B,) without observations."""
        t0 = time.perf_counter()
        path = self.filter.predict(odometry, dt)
        self._record_block(path)
        self.filter_wall_s += time.perf_counter() - t0

    def observe(self, step, z, ids):
        """Process the observations (J, 2), (J,) taken after control step ``step``."""
        t0 = time.perf_counter()
        f = self.filter
        ids = np.asarray(ids)
        if self.config.association == "known":
            epochs = split_epochs(np.full(len(ids), step), ids)
        else:
            # the ids are not used at all: one scan, whatever they say
            epochs = [(step, np.arange(len(ids)))]
            self._scan_rows.append(self._n_obs + np.arange(len(ids)))
        self._n_obs += len(ids)
        collect_s = 0.0
        for _, rows in epochs:
            if self.config.association == "known":
                rep = f.update(z[rows], ids[rows])
            else:
                rep = f.update_unknown(z[rows])
            self._epoch_step.append(step)
            self._neff.append(rep.neff)
            self._anc.append(rep.ancestors)
            self._res.append(rep.resampled)
            if self.collect:
                tc = time.perf_counter()
                for c in self.collect:
                    c.on_epoch(f, step, z[rows], ids[rows], rep)
                collect_s += time.perf_counter() - tc
        self._replace_last_estimate()
        self.filter_wall_s += time.perf_counter() - t0 - collect_s

    def step(self, odometry_row, dt, z=None, ids=None, step_index=None):
        self.advance(np.asarray(odometry_row, float)[None], np.asarray([dt], float))
        if z is not None and len(z):
            self.observe(step_index, np.asarray(z, float), np.asarray(ids))

    def pose_estimate(self):
        """The latest weighted mean pose (3,)."""
        return self._means[-1][-1].copy()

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
        known = f.particles.known
        if unknown and f.associator is not None:
            known = f.associator.reported(f.particles)  # tentative landmarks are not reported
        slots, lm_mean, lm_cov = map_estimate(
            f.particles.means, f.particles.covs, known, w,
            "best" if unknown else self.config.map_estimate,
        )
        ids = slots if unknown else f.slot_ids[slots]
        self.filter_wall_s += time.perf_counter() - t0
        extras = getattr(f, "extras", {})
        if unknown:
            extras["ids_are_slots"] = True
            if obs_true_id is not None and f.associator is not None:
                best = int(np.argmax(w))
                extras.update(f.associator.statistics(
                    best, self._scan_rows, np.asarray(obs_true_id), known[best]
                ))

        def cat(xs, shape):
            return np.concatenate(xs) if xs else np.zeros(shape)

        return RunResult(
            variant=self.config.name,
            seed=self.seed,
            pose_mean=cat(self._means, (0, 3)),
            pose_cov=cat(self._covs, (0, 3, 3)),
            best_pose=cat(self._best, (0, 3)),
            epoch_step=np.asarray(self._epoch_step, dtype=np.int64),
            neff=np.asarray(self._neff, dtype=float),
            ancestors=np.asarray(self._anc, dtype=np.int64),
            resampled=np.asarray(self._res, dtype=bool),
            landmark_ids=np.asarray(ids, dtype=np.int64),
            landmark_mean=lm_mean,
            landmark_cov=lm_cov,
            particles=self.config.particles,
            filter_wall_s=self.filter_wall_s,
            total_wall_s=total_wall_s,
            extras=extras,
        )


def run_filter(episode: Episode, config: FilterConfig, seed: int = 0,
               progress=None, collect=()) -> RunResult:
    """Run ``config`` over ``episode`` with ``seed``; see :class:`RunResult`.

    ``collect``: collectors called after every epoch (see :class:`OnlineRun`).

    ``progress`` is an optional ``callable(steps_done, total_steps)``, called after every
    observation epoch and at the end (for a progress bar; its time counts as the runner's).
    """
    t_start = time.perf_counter()
    odo_cov, obs_cov = resolve_noise(config, episode)
    run = OnlineRun(config, episode.initial_pose, odo_cov, obs_cov, seed, collect=collect)
    if config.association == "known" and np.any(episode.obs_id < 0):
        raise ConfigError(
            "the episode has observations with unknown association (obs_id -1); "
            "use association=unknown"
        )
    z = np.stack([episode.obs_range, episode.obs_bearing], axis=1)
    ids = episode.obs_id
    next_step = 0
    steps = np.unique(episode.obs_step)
    bounds = np.searchsorted(episode.obs_step, steps, side="left")
    ends = np.append(bounds[1:], len(ids))[: len(steps)]
    for k, lo, hi in zip(steps.tolist(), bounds.tolist(), ends.tolist(), strict=True):
        run.advance(episode.odometry[next_step : k + 1], episode.control_dt[next_step : k + 1])
        next_step = k + 1
        run.observe(k, z[lo:hi], ids[lo:hi])
        if progress is not None:
            progress(next_step, episode.n_steps)
    if next_step < episode.n_steps:
        run.advance(episode.odometry[next_step:], episode.control_dt[next_step:])
    if progress is not None:
        progress(episode.n_steps, episode.n_steps)
    return run.finish(total_wall_s=time.perf_counter() - t_start, obs_true_id=episode.obs_true_id)
