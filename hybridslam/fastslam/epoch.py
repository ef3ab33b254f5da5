"""One observation epoch: the :class:`Epoch` snapshot, the :class:`EpochContext` a stage sees,
the :class:`EpochRecord` of what the stages did, and :func:`commit` (the landmark update).

A stage (GA, PSO, a user's) gets an :class:`EpochContext` and never the filter: the particles
(their arrays, changed in place), the epoch's snapshot, the generator, the observation
covariance, :meth:`EpochContext.commit` and the record to report moves to.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..landmarks import ekf_update
from ..soft.posegauss import PoseGaussian


@dataclass
class Epoch:
    """One epoch's observations and the observed landmarks' state *before* the update.

    Stages that move poses (GA, PSO) rescore and recommit from this snapshot, so a particle's
    path and map never disagree.
    """

    z: np.ndarray  # (J, 2)
    slots: np.ndarray  # (M, J)
    mu: np.ndarray  # (M, J, 2)
    S: np.ndarray  # (M, J, 2, 2)
    known: np.ndarray  # (M, J)
    prior_mean: np.ndarray  # (M, 3) motion-prior mean of x_t given x_t-1, u_t
    prior_cov: np.ndarray  # (M, 3, 3)
    log_weights_before: np.ndarray  # (M,) weights entering the epoch
    # unknown association: (M, J) which observations update (or start) a landmark, None = all;
    # ``known`` is already False where not used
    used: np.ndarray | None = None
    # unknown association: (M,) log weight of the new and ignored observations
    association_log_weight: np.ndarray | None = None

    def take(self, idx) -> Epoch:
        """The snapshot of the particles ``idx`` (after resampling)."""
        return Epoch(
            self.z,
            self.slots[idx],
            self.mu[idx],
            self.S[idx],
            self.known[idx],
            self.prior_mean[idx],
            self.prior_cov[idx],
            self.log_weights_before[idx],
            used=None if self.used is None else self.used[idx],
            association_log_weight=(
                None if self.association_log_weight is None else self.association_log_weight[idx]
            ),
        )


def commit(particles, epoch: Epoch, observation_cov, mask=None, extra_log_weight=None,
           reweight=True) -> None:
    """Update the observed landmarks of the particles in ``mask`` (M,) from the epoch's
    snapshot at their current poses and, with ``reweight``, add the measurement log likelihood
    (and ``extra_log_weight``, and the epoch's ``association_log_weight``) to their log weights.

    The filter calls it once per epoch; a move calls it again for the particles it moved, after
    it set their weights to what they should be before this epoch's likelihood (typically
    ``epoch.log_weights_before``). ``reweight=False`` serves moves that keep the weight
    (a Metropolis-Hastings move).
    """
    p = particles
    sel = slice(None) if mask is None else np.flatnonzero(mask)
    loglik, mu, S = ekf_update(
        p.poses[sel], epoch.z, epoch.mu[sel], epoch.S[sel], epoch.known[sel], observation_cov,
    )
    rows = np.arange(p.size)[sel][:, None]
    slots = epoch.slots[sel]
    if epoch.used is None:
        p.scatter(np.repeat(rows[:, 0], slots.shape[1]), slots, mu, S)  # pairs row-major
    else:
        # ignored observations share arbitrary slots: write only the used ones
        r, c = np.nonzero(epoch.used[sel])
        p.scatter(rows[r, 0], slots[r, c], mu[r, c], S[r, c])
    if not reweight:
        return
    p.log_weights[sel] = p.log_weights[sel] + loglik
    if epoch.association_log_weight is not None:
        p.log_weights[sel] = p.log_weights[sel] + epoch.association_log_weight[sel]
    if extra_log_weight is not None:
        p.log_weights[sel] = p.log_weights[sel] + extra_log_weight


def _shifted(log_weights):
    lw = np.array(log_weights, dtype=float)
    return lw - np.max(lw)


@dataclass
class StageCall:
    """One stage's call in an epoch: its label and the log weights (M,) before and after
    (shifted so that their maximum is 0)."""

    label: str
    before: np.ndarray
    after: np.ndarray | None = None


@dataclass
class MoveEvent:
    """Particles a stage's move changed: ``indices`` (n,), their poses (n, 3) ``before`` and
    ``after`` [m, m, rad]. ``proposed`` is the number of particles a corrected move proposed a
    new pose for (``len(indices)`` of them were accepted); None for a faithful move."""

    label: str
    indices: np.ndarray
    before: np.ndarray
    after: np.ndarray
    proposed: int | None = None


@dataclass
class EpochRecord:
    """What the stages of one epoch did, in order; collectors read it
    (:mod:`hybridslam.collect`)."""

    stages: list[StageCall] = field(default_factory=list)
    moves: list[MoveEvent] = field(default_factory=list)
    # (M,) the resampling parents of this epoch's particles, None if it did not resample
    # (a fixed-lag move and a genealogy collector follow the particles through it)
    parents: np.ndarray | None = None

    def stage_started(self, label: str, log_weights) -> None:
        self.stages.append(StageCall(label, _shifted(log_weights)))

    def stage_finished(self, log_weights) -> None:
        self.stages[-1].after = _shifted(log_weights)

    def moved(self, label, indices, before, after, proposed=None) -> None:
        self.moves.append(MoveEvent(label, np.asarray(indices), before, after, proposed))


class EpochContext:
    """What a stage sees of one epoch (see the module docstring).

    Attributes
    ----------
    particles : the :class:`~hybridslam.particles.ParticleSet`, resampled copy after resampling
    epoch : the :class:`Epoch` snapshot (of the resampled particles after resampling)
    rng : numpy.random.Generator
    observation_cov : (2, 2) [m^2, rad^2]
    record : :class:`EpochRecord`
    resampled : whether this epoch resampled (seen by the stages after resampling)
    """

    def __init__(self, particles, epoch: Epoch, rng: np.random.Generator, observation_cov,
                 record: EpochRecord | None = None):
        self.particles = particles
        self.epoch = epoch
        self.rng = rng
        self.observation_cov = observation_cov
        self.record = EpochRecord() if record is None else record
        self.resampled = False
        self._motion_prior = None

    @property
    def motion_prior(self) -> PoseGaussian:
        """``p(x_t | x_t-1, u_t)`` of every particle, factored once per epoch (and again for
        the resampled particles)."""
        if self._motion_prior is None:
            self._motion_prior = PoseGaussian(self.epoch.prior_mean, self.epoch.prior_cov)
        return self._motion_prior

    def commit(self, mask=None, extra_log_weight=None, reweight=True) -> None:
        """:func:`commit` of the particles in ``mask`` (all by default) at their poses."""
        commit(self.particles, self.epoch, self.observation_cov, mask, extra_log_weight,
               reweight)

    def resample(self, idx) -> None:
        """Continue with the particles ``idx`` (M,): copies of their arrays and snapshot."""
        self.particles = self.particles.take(idx)
        self.epoch = self.epoch.take(idx)
        self.record.parents = np.asarray(idx)
        self.resampled = True
        self._motion_prior = None
