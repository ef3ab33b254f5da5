"""Where GA and PSO earn their place in a resample-move: the centres of block proposals.

A block is a particle's last ``L`` innovations ``d`` (L, 3) (:mod:`hybridslam.soft.lag`); an
independence proposal draws ``d' ~ N(c_i, s^2 Sigma_ref)`` around a centre ``c_i`` and the
Metropolis-Hastings ratio (or the importance weight) keeps the move exact, *provided* ``c_i``
depends neither on the draw nor on particle ``i``'s current block. The centres here use only

- the particle's target ``pi_i`` (its anchor and pre-lag map: conditioning variables),
- fresh draws from the motion prior chain from the anchor,
- *donors*: the blocks of other particles as they were before this move, never of a
  *relative*, a particle that descends from the sampler of any of ``i``'s lag poses
  (:meth:`~hybridslam.soft.lag.LagHistory.samplers`): a relative may hold a copy of ``i``'s
  block or of part of it, or, once a walk has set the copies apart, the same block plus a
  small step, correlated with ``i``'s own.

Kinds (``proposals`` of :class:`~hybridslam.soft.resample_move.ResampleMoveOptions`):

``prior``  ``c = 0``: the motion prior chain itself (fixed-lag roughening's proposal).
``ga``     ``children`` children per particle, each a uniform per-epoch crossover of two donors'
           innovation sequences (rebased on the particle's own anchor: innovations are relative),
           mutated with probability ``mutation_rate`` by ``mutation_scale`` prior noise; the
           centre is the fittest child under ``pi_i``. Crossover between particles that saw the
           same landmarks: with known association all particles in the lag saw the same ones.
``pso``    a swarm of ``agents`` innovation blocks per particle (half donors, half prior draws)
           moved ``iterations`` times towards high ``pi_i`` (inertia, cognitive, social terms,
           velocity clamped to ``velocity_clamp`` prior standard deviations per coordinate); the
           centre is the swarm's best.
``ga_pso`` the GA's children are the swarm's initial agents.
"""

from __future__ import annotations

import numpy as np

from ..angles import wrap_angle
from ..normals import standard_normal

CENTRE_KINDS = ("prior", "ga", "pso", "ga_pso")


def prior_draws(target, pid, rng, n_draws):
    """(n_draws, n, L, 3) innovations from the motion prior along the reference chain."""
    chol = target.reference_chol(pid)  # (n, L, 3, 3)
    eps = standard_normal(rng, (n_draws,) + chol.shape[:-1])
    d = np.einsum("nkij,ankj->anki", chol, eps)
    return np.where(target.free[:, None], d, 0.0)


def donor_blocks(d_frozen, lineage, pid, rng, n_draws, fallback):
    """(n_draws, n, L, 3) donors' innovations for particles ``pid``: uniform among the particles
    of no common sampler at any lag epoch (``lineage`` (L, M): per lag epoch, the label of the
    particle each descends from there, :meth:`~hybridslam.soft.lag.LagHistory.samplers`; a
    (M,) row is one label per particle), ``fallback`` draws where a draw and three redraws
    found none (every particle a relative, or nearly)."""
    lineage = np.atleast_2d(lineage)
    M = d_frozen.shape[0]

    def shares(j):
        return np.any(lineage[:, j] == lineage[:, pid][:, None], axis=0)

    j = rng.integers(M, size=(n_draws, len(pid)))
    for _ in range(3):  # a few redraws of donors that share a pose
        bad = shares(j)
        if not bad.any():
            break
        j = np.where(bad, rng.integers(M, size=j.shape), j)
    bad = shares(j)
    return np.where(bad[..., None, None], fallback, d_frozen[j])


def _fitness(target, agents, pid):
    a, n = agents.shape[:2]
    flat = agents.reshape((a * n,) + agents.shape[2:])
    return target.log_pi(flat, np.tile(pid, a)).reshape(a, n)


def ga_children(target, d_frozen, lineage, pid, rng, opts):
    """(children, n, L, 3) GA children and their fitness (children, n)."""
    c = opts.children
    prior = prior_draws(target, pid, rng, 2 * c)
    a = donor_blocks(d_frozen, lineage, pid, rng, c, prior[:c])
    b = donor_blocks(d_frozen, lineage, pid, rng, c, prior[c:])
    take_a = rng.random(a.shape[:3]) < 0.5  # (c, n, L): uniform crossover per epoch
    child = np.where(take_a[..., None], a, b)
    mutate = rng.random(child.shape[:2]) < opts.mutation_rate
    noise = opts.mutation_scale * prior_draws(target, pid, rng, c)
    child = np.where(mutate[..., None, None], child + noise, child)
    child[..., 2] = wrap_angle(child[..., 2])
    return child, _fitness(target, child, pid)


def pso_best(target, agents, fit, pid, rng, opts):
    """The best (n, L, 3) innovations of a swarm ``agents`` (A, n, L, 3) with fitness (A, n)
    after ``opts.iterations`` PSO iterations on ``pi_i``."""
    chol = target.reference_chol(pid)
    v_max = opts.velocity_clamp * np.sqrt(np.einsum("nkij,nkij->nki", chol, chol))  # (n, L, 3)
    x = agents.copy()
    v = np.zeros_like(x)
    pbest, pfit = x.copy(), fit.copy()
    rows = np.arange(len(pid))
    for _ in range(opts.iterations):
        g = pbest[np.argmax(pfit, axis=0), rows][None]
        r1, r2 = rng.random(x.shape), rng.random(x.shape)
        v = opts.inertia * v + opts.c1 * r1 * (pbest - x) + opts.c2 * r2 * (g - x)
        v = np.clip(v, -v_max, v_max)
        x = x + v
        x[..., 2] = wrap_angle(x[..., 2])
        x = np.where(target.free[:, None], x, 0.0)
        f = _fitness(target, x, pid)
        better = f > pfit
        pbest = np.where(better[..., None, None], x, pbest)
        pfit = np.where(better, f, pfit)
    best = np.argmax(pfit, axis=0)
    return pbest[best, rows]


def block_centres(kind, target, d_frozen, lineage, pid, rng, opts):
    """Centres (n, L, 3) of the independence proposals of particles ``pid`` (module docstring)."""
    if kind == "prior":
        return np.zeros((len(pid), target.lag, 3))
    if kind == "ga":
        child, fit = ga_children(target, d_frozen, lineage, pid, rng, opts)
        return child[np.argmax(fit, axis=0), np.arange(len(pid))]
    if kind == "ga_pso":
        agents, fit = ga_children(target, d_frozen, lineage, pid, rng, opts)
    else:  # pso
        half = opts.agents // 2
        prior = prior_draws(target, pid, rng, opts.agents)
        donors = donor_blocks(d_frozen, lineage, pid, rng, half, prior[:half])
        agents = np.concatenate([donors, prior[half:]], axis=0)
        fit = _fitness(target, agents, pid)
    return pso_best(target, agents, fit, pid, rng, opts)
