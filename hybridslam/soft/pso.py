"""PSO-FastSLAM's swarm stage: move pose samples towards high measurement likelihood.

Each agent has a position ``x`` (a pose), a velocity ``v``, its personal best ``b`` and a social
best ``g``; per iteration (Kennedy and Eberhart 1995, with inertia)::

    v <- inertia v + c1 r1 (b - x) + c2 r2 (g - x)     r1, r2 ~ U(0, 1) per coordinate
    v <- clip(v, -v_max, v_max)                         v_max = velocity_clamp * prior std
    x <- x + v                                          heading wrapped; differences wrapped

Fitness of an agent of particle m: ``log p(z | x, map_m)`` under the particle's own map
(``fitness: likelihood``), or the log target with the motion prior added (``posterior``).

``topology: swarm`` (Lee et al. 2009): the agents are the particles' own samples (``agents``
per particle, the first at the particle's pose, more drawn from its motion prior) and the social
best is the best pose of the whole swarm. ``topology: particle``: each particle runs its own
swarm of ``agents`` poses drawn from its motion prior, with that swarm's best as social best;
particles never pull each other together, and the result does not depend on the particle's
current pose (required by ``correction: metropolis``).

``placement: proposal`` moves the samples before the landmark update and weighting (PSO-FastSLAM);
``after_resampling`` optimises the resampled pose estimates (the hybrid's last step).
The particle's new pose (or proposal centre) is its agents' best.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..angles import wrap_angle
from ..checks import check_choice, check_int, check_number, set_fields
from ..errors import ConfigError
from .options import check_common
from .posegauss import pose_difference, sample_pose_gaussian
from .stage import Stage
from .target import log_likelihood, log_prior, movable

TOPOLOGIES = ("swarm", "particle")
FITNESS = ("likelihood", "posterior")


@dataclass
class SwarmResult:
    """best (M, 3), best_fitness (M,): the best pose found per particle over its agents;
    personal_best (A, M, 3); velocity (A, M, 3) after the last iteration."""

    best: np.ndarray
    best_fitness: np.ndarray
    personal_best: np.ndarray
    velocity: np.ndarray


def _social_best(pbest, pfit, topology):
    if topology == "particle":
        a = np.argmax(pfit, axis=0)  # (M,)
        return pbest[a, np.arange(pbest.shape[1])][None]  # (1, M, 3)
    flat = int(np.argmax(pfit))
    a, m = np.unravel_index(flat, pfit.shape)
    return pbest[a, m][None, None]  # (1, 1, 3)


def pso_optimise(positions, fitness, v_max, rng: np.random.Generator, iterations=5,
                 inertia=0.7298, c1=1.49618, c2=1.49618, topology="particle", active=None):
    """Maximise ``fitness`` with a particle swarm.

    Parameters
    ----------
    positions : (A, M, 3) initial agent poses [m, m, rad], A agents for each of M particles
    fitness : callable (A, M, 3) -> (A, M), evaluated on the whole swarm at once
    v_max : (M, 3) or (3,) velocity clamp per coordinate [m, m, rad] per iteration
    topology : ``particle`` (social best per particle) or ``swarm`` (one best over all)
    active : (M,) bool or None; inactive particles' agents can never become a best

    Returns
    -------
    SwarmResult
    """
    x = np.array(positions, dtype=float)
    v = np.zeros_like(x)
    v_max = np.asarray(v_max, dtype=float)

    def score(poses):
        f = fitness(poses)
        return f if active is None else np.where(active, f, -np.inf)

    pbest, pfit = x.copy(), score(x)
    gbest = _social_best(pbest, pfit, topology)
    for _ in range(iterations):
        r1 = rng.random(x.shape)
        r2 = rng.random(x.shape)
        v = inertia * v + c1 * r1 * pose_difference(pbest, x) + c2 * r2 * pose_difference(gbest, x)
        v = np.clip(v, -v_max, v_max)
        x = x + v
        x[..., 2] = wrap_angle(x[..., 2])
        f = score(x)
        better = f > pfit
        pbest = np.where(better[..., None], x, pbest)
        pfit = np.where(better, f, pfit)
        gbest = _social_best(pbest, pfit, topology)
    a = np.argmax(pfit, axis=0)
    cols = np.arange(x.shape[1])
    return SwarmResult(pbest[a, cols], pfit[a, cols], pbest, v)


@dataclass(frozen=True)
class PSOOptions:
    """Options of the PSO stage (see the module docstring; defaults in docs/algorithms.md)."""

    label: str = "pso"
    placement: str = "proposal"
    topology: str = "swarm"
    agents: int | None = None  # 1 with topology swarm, 6 with topology particle
    iterations: int = 5
    inertia: float = 0.7298
    c1: float = 1.49618
    c2: float = 1.49618
    velocity_clamp: float = 1.0
    correction: str = "none"
    fitness: str | None = None  # likelihood faithful, posterior corrected
    proposal_scale: float = 1.0
    record_weights: bool = False

    def __post_init__(self):
        move = check_common(self, ("proposal", "after_resampling"))
        check_choice("", "topology", self.topology, TOPOLOGIES)
        if self.fitness is None:
            set_fields(self, fitness="posterior" if move.corrected else "likelihood")
        check_choice("", "fitness", self.fitness, FITNESS)
        if self.agents is None:
            set_fields(self, agents=1 if self.topology == "swarm" else 6)
        set_fields(
            self,
            agents=check_int("", "agents", self.agents, lo=1, hi=1000),
            iterations=check_int("", "iterations", self.iterations, lo=1, hi=1000),
            inertia=check_number("", "inertia", self.inertia, lo=0.0, hi=2.0),
            c1=check_number("", "c1", self.c1, lo=0.0, hi=10.0),
            c2=check_number("", "c2", self.c2, lo=0.0, hi=10.0),
            velocity_clamp=check_number("", "velocity_clamp", self.velocity_clamp, lo=0.0,
                                        hi=100.0, lo_open=True),
        )
        if move.needs_independent_centres and self.topology == "swarm":
            raise ConfigError(
                f"correction={self.correction!r} needs topology=particle: a swarm's best "
                "depends on the particle's own pose, so the independence Metropolis ratio "
                "would be wrong"
            )


class PSOStage(Stage):
    """The PSO as a stage: :meth:`centres` are the agents' bests (module docstring)."""

    Options = PSOOptions
    needs_prior = True  # the velocity clamp is scaled by the motion prior

    def centres(self, ctx):
        o = self.options
        p, epoch = ctx.particles, ctx.epoch
        active = movable(epoch)
        if not active.any():
            return None

        def fitness(poses):
            f = log_likelihood(poses, ctx)
            if o.fitness == "posterior":
                f = f + log_prior(poses, ctx)
            return f

        if o.topology == "swarm":
            starts = p.poses[None]
            if o.agents > 1:
                extra = sample_pose_gaussian(epoch.prior_mean, epoch.prior_cov, ctx.rng,
                                             n=o.agents - 1)
                starts = np.concatenate([starts, extra], axis=0)
        else:
            starts = sample_pose_gaussian(epoch.prior_mean, epoch.prior_cov, ctx.rng,
                                          n=o.agents)
        prior_std = np.sqrt(np.diagonal(epoch.prior_cov, axis1=-2, axis2=-1))
        res = pso_optimise(starts, fitness, o.velocity_clamp * prior_std, ctx.rng,
                           o.iterations, o.inertia, o.c1, o.c2, o.topology, active)
        mask = active
        if not self.move.corrected:
            # a pose moves only to a fitter one
            mask = active & (res.best_fitness > fitness(p.poses[None])[0])
        return res.best, mask
