"""GA-FastSLAM's genetic stage: evolve the weak particles' current poses to raise their weights.

After the importance weights (``weights`` placement), per epoch:

1. fitness of particle m's pose hypothesis ``x``: its log importance weight
   ``log w_before[m] + log p(z | x, map_m)`` (``fitness: likelihood``), or the log target,
   which adds the motion prior ``log p(x | x_t-1, u_t)`` (``fitness: posterior``);
2. the movers: faithful (``correction: none``) the weakest ``population_share`` of the
   particles, never the ``elite_share`` fittest (elitism); corrected, a random
   ``population_share`` chosen independently of the weights (a choice by weight would bias the
   corrected estimate); every other particle is a possible parent;
3. ``generations`` times, for every mover at once: a partner from the parents by tournament
   (``tournament_size``), blend crossover with probability ``crossover_rate``
   (``child = weak + lam (strong - weak)``, ``lam ~ U(blend_min, blend_max)``, the heading
   blended along the shorter arc), Gaussian mutation with probability ``mutation_rate`` of
   ``mutation_scale`` times the motion-prior spread, and the child replaces the mover's gene
   only where fitter;
4. the final genes are the centres the stage's move applies (:mod:`hybridslam.soft.moves`).

A child replaces the weak particle *in place*: the particle keeps its own map and path, and
only its current pose moves (its observed landmarks are re-updated from the epoch's snapshot at
the new pose), so a path never meets another particle's map and no map is copied. Corrected
genes start at the mover's motion-prior mean rather than at its current pose, so the centre of
the proposal does not depend on the pose it may replace (needed by the Metropolis ratio).

Operators are pure functions on arrays, tested on their own.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..angles import wrap_angle
from ..checks import check_choice, check_int, check_number, set_fields
from ..errors import ConfigError
from ..normals import standard_normal
from .options import check_common
from .stage import Stage
from .target import log_likelihood, log_prior, movable

FITNESS = ("likelihood", "posterior")


# --- operators ------------------------------------------------------------------------------
def blend_crossover(weak, strong, lam):
    """``weak + lam (strong - weak)`` for poses (n, 3), lam (n,); heading along the short arc."""
    lam = np.asarray(lam, dtype=float)[:, None]
    d = strong - weak
    d[:, 2] = wrap_angle(d[:, 2])
    child = weak + lam * d
    child[:, 2] = wrap_angle(child[:, 2])
    return child


def gaussian_mutation(poses, chol, scale, rate, rng: np.random.Generator):
    """Add ``scale * chol @ n`` (n ~ N(0, I)) to each pose (n, 3) with probability ``rate``.

    ``chol`` : (n, 3, 3) Cholesky factors of the motion-prior covariance.
    """
    hit = rng.random(poses.shape[0]) < rate
    step = (chol @ standard_normal(rng, poses.shape)[..., None])[..., 0]
    out = poses.copy()
    out[hit] += scale * step[hit]
    out[hit, 2] = wrap_angle(out[hit, 2])
    return out


def tournament(fitness, pool, n, size, rng: np.random.Generator):
    """``n`` winners (n,) of tournaments of ``size`` entrants drawn from the indices ``pool``."""
    entrants = pool[rng.integers(0, len(pool), size=(n, size))]
    return entrants[np.arange(n), np.argmax(fitness[entrants], axis=1)]


def elite_mask(fitness, share):
    """(M,) the ``ceil(share M)`` fittest (at least one when ``share > 0``)."""
    m = len(fitness)
    out = np.zeros(m, dtype=bool)
    n = int(np.ceil(share * m)) if share > 0 else 0
    if n:
        out[np.argsort(-fitness, kind="stable")[:n]] = True
    return out


def weakest_mask(fitness, n, exclude):
    """(M,) the ``n`` least fit among the particles not in ``exclude``."""
    order = np.argsort(np.where(exclude, np.inf, fitness), kind="stable")
    out = np.zeros(len(fitness), dtype=bool)
    n = min(int(n), int(np.sum(~exclude)))
    out[order[:n]] = True
    return out


def replace_where_fitter(genes, gene_fitness, children, child_fitness):
    """Genes (n, 3) and fitness (n,) after each child replaced its gene where strictly fitter;
    returns ``(genes, fitness, replaced (n,) bool)`` (new arrays)."""
    better = child_fitness > gene_fitness
    return (
        np.where(better[:, None], children, genes),
        np.where(better, child_fitness, gene_fitness),
        better,
    )


# --- the stage ------------------------------------------------------------------------------
@dataclass(frozen=True)
class GAOptions:
    """Options of the GA stage (see the module docstring; defaults in docs/algorithms.md)."""

    label: str = "ga"
    placement: str = "weights"
    generations: int = 3
    population_share: float = 0.5
    elite_share: float | None = None  # 0.1 faithful, 0 corrected
    tournament_size: int = 2
    crossover_rate: float = 0.9
    blend_min: float = 0.0
    blend_max: float = 1.0
    mutation_rate: float = 0.5
    mutation_scale: float = 0.5
    correction: str = "none"
    fitness: str | None = None  # likelihood faithful, posterior corrected
    proposal_scale: float = 1.0
    record_weights: bool = False

    def __post_init__(self):
        corrected = check_common(self, ("weights",)).corrected
        if self.fitness is None:
            set_fields(self, fitness="posterior" if corrected else "likelihood")
        check_choice("", "fitness", self.fitness, FITNESS)
        if self.elite_share is None:
            set_fields(self, elite_share=0.0 if corrected else 0.1)
        set_fields(
            self,
            generations=check_int("", "generations", self.generations, lo=1, hi=1000),
            population_share=check_number("", "population_share", self.population_share,
                                          lo=0.0, hi=1.0, lo_open=True),
            elite_share=check_number("", "elite_share", self.elite_share, lo=0.0, hi=1.0),
        )
        if corrected and self.elite_share > 0:
            raise ConfigError(
                f"elite_share={self.elite_share!r} must be 0 with correction={self.correction}: "
                "keeping particles by weight biases a corrected move"
            )
        if self.population_share + self.elite_share > 1.0:
            raise ConfigError(
                f"population_share={self.population_share!r} plus elite_share="
                f"{self.elite_share!r} exceeds 1"
            )
        set_fields(self, tournament_size=check_int("", "tournament_size", self.tournament_size,
                                                   lo=1, hi=64))
        for name in ("crossover_rate", "mutation_rate", "blend_min", "blend_max"):
            set_fields(self, **{name: check_number("", name, getattr(self, name), lo=0.0,
                                                   hi=1.0)})
        if self.blend_min > self.blend_max:
            raise ConfigError(f"blend_min={self.blend_min!r} exceeds blend_max={self.blend_max!r}")
        set_fields(self, mutation_scale=check_number("", "mutation_scale", self.mutation_scale,
                                                     lo=0.0, hi=100.0))


class GAStage(Stage):
    """The GA as a stage: :meth:`centres` evolves the movers' genes (module docstring)."""

    Options = GAOptions
    needs_prior = True  # mutation is scaled by the motion prior; corrections need its density

    def _fitness(self, ctx, poses, idx):
        f = ctx.epoch.log_weights_before[idx] + log_likelihood(poses, ctx, idx)
        if self.options.fitness == "posterior":
            f = f + log_prior(poses, ctx, idx)
        return f

    def centres(self, ctx):
        o = self.options
        p, epoch, rng = ctx.particles, ctx.epoch, ctx.rng
        m = p.size
        can_move = movable(epoch)
        fit_now = p.log_weights.copy()
        if o.fitness == "posterior":
            fit_now = fit_now + log_prior(p.poses, ctx)
        n_move = min(int(round(o.population_share * m)), m - 1)
        if not self.move.corrected:
            elites = elite_mask(fit_now, o.elite_share)
            movers = weakest_mask(fit_now, n_move, exclude=elites | ~can_move)
            genes = p.poses.copy()
        else:
            movers = np.zeros(m, dtype=bool)
            movers[rng.permutation(m)[:n_move]] = True
            movers &= can_move
            genes = epoch.prior_mean.copy()
        idx = np.flatnonzero(movers)
        parents = np.flatnonzero(~movers)
        if idx.size == 0 or parents.size == 0:
            return None
        chol = np.linalg.cholesky(epoch.prior_cov[idx] + 1e-12 * np.eye(3))
        g = genes[idx]
        gf = self._fitness(ctx, g, idx)
        changed = np.zeros(idx.size, dtype=bool)
        for _ in range(o.generations):  # generations, every mover at once
            partner = tournament(fit_now, parents, idx.size, o.tournament_size, rng)
            lam = rng.uniform(o.blend_min, o.blend_max, size=idx.size)
            cross = rng.random(idx.size) < o.crossover_rate
            child = np.where(cross[:, None], blend_crossover(g, p.poses[partner], lam), g)
            child = gaussian_mutation(child, chol, o.mutation_scale, o.mutation_rate, rng)
            child_fit = self._fitness(ctx, child, idx)
            g, gf, better = replace_where_fitter(g, gf, child, child_fit)
            changed |= better
        centres = p.poses.copy()
        centres[idx] = g
        mask = np.zeros(m, dtype=bool)
        # faithful: only weak particles whose pose a fitter child replaced move
        mask[idx if self.move.corrected else idx[changed]] = True
        return centres, mask
