"""What a GA or PSO move does to a particle's pose, map and weight: faithful or corrected.

A stage proposes, per particle ``m`` it may move, a *centre* ``c_m`` (a GA child, a PSO best);
a move object applies them. The target is ``pi_m`` of :mod:`hybridslam.soft.target`.

:class:`FaithfulMove` (``correction: none``, GA-/PSO-FastSLAM)
    the pose jumps to ``c_m`` and is weighted by the likelihood there. The search already used
    the likelihood, so each observation is counted twice and the cloud becomes overconfident.
:class:`ImportanceMove` (``importance``)
    a new pose is drawn from ``q_m = N(c_m, s^2 P_m)`` (:class:`LaplaceProposal`, ``P_m`` the
    Laplace covariance) and weighted by ``p(z | x) p(x | x_t-1, u_t) / q_m(x)``: a proper
    importance sample whatever found ``c_m``, provided ``c_m`` does not depend on the new draw.
:class:`MetropolisMove` (``metropolis``, resample-move, Gilks and Berzuini 2001)
    the draw ``x' ~ q_m`` is an independence Metropolis-Hastings proposal; the proposal returns
    its log-density difference ``log q(x) - log q(x')`` and the move accepts with
    ``alpha = min(1, pi(x') / pi(x) * q(x) / q(x'))`` (the shape of ``particles``'
    ``ArrayMetropolis``). The weight is kept (a pi-invariant move of a properly weighted sample
    stays properly weighted, before or after resampling). The ratio is exact only if ``c_m``
    does not depend on the particle's current pose ``x`` (``needs_independent_centres``).

A move is ``Move(placement, proposal_scale)`` with ``apply(ctx, label, centres (M, 3),
mask (M,))``; it reports what it moved to ``ctx.record``. ``correction`` names a move in
:data:`MOVES` or, as ``module:Class``, a move class of one's own (:func:`move_class`).
"""

from __future__ import annotations

import numpy as np

from .named import named_class
from .posegauss import PoseGaussian, sample_pose_gaussian, sym3_inverse
from .target import laplace_information, log_likelihood, log_prior


def choose_between(log_w_old, log_w_new, rng: np.random.Generator):
    """Keep one of two properly weighted samples of the same target, unbiasedly.

    The new one is taken with probability ``w_new / (w_old + w_new)`` and the survivor carries
    the mean weight ``(w_old + w_new) / 2``. Returns ``(take_new (n,) bool, log_w (n,))``.
    """
    total = np.logaddexp(log_w_old, log_w_new)
    p_new = np.exp(log_w_new - total)
    return rng.random(np.shape(total)) < p_new, total - np.log(2.0)


def metropolis_accept(delta_log_pi, delta_log_q, rng: np.random.Generator):
    """Metropolis-Hastings: ``log u < (log pi(x') - log pi(x)) + (log q(x) - log q(x'))``,
    (n,) bool, for the target's and the proposal's log-density differences (n,)."""
    log_alpha = delta_log_pi + delta_log_q
    with np.errstate(invalid="ignore"):
        return np.log(rng.random(np.shape(log_alpha))) < log_alpha


class LaplaceProposal:
    """``q_m = N(c_m, s^2 P_m)``, the Laplace approximation of ``pi_m`` at the centre."""

    def __init__(self, scale: float = 1.0):
        self.scale = scale

    def draw(self, ctx, centres, idx):
        """New poses (n, 3) of the particles ``idx`` (n,) around ``centres`` (n, 3), and ``q``
        (a :class:`~hybridslam.soft.posegauss.PoseGaussian`)."""
        info = laplace_information(centres, ctx, idx) / self.scale**2
        x_new = sample_pose_gaussian(centres, sym3_inverse(info)[0], ctx.rng)
        return x_new, PoseGaussian(centres, precision=info)

    def propose(self, ctx, x_old, centres, idx):
        """``(x_new (n, 3), log q(x_old) - log q(x_new) (n,))``."""
        x_new, q = self.draw(ctx, centres, idx)
        return x_new, q.logpdf(x_old) - q.logpdf(x_new)


class Move:
    """Base of the moves: where it may sit and what it needs of the centres."""

    corrected = True  # an unbiased move: its stage defaults to the posterior fitness
    placements = ("proposal", "weights", "after_resampling")
    needs_independent_centres = False  # the centre may not depend on the particle's pose

    def __init__(self, placement: str, proposal_scale: float = 1.0):
        self.placement = placement
        self.proposal = LaplaceProposal(proposal_scale)

    def apply(self, ctx, label: str, centres, mask) -> None:
        raise NotImplementedError


class FaithfulMove(Move):
    """The pose jumps to the centre (see the module docstring)."""

    corrected = False

    def apply(self, ctx, label, centres, mask):
        p = ctx.particles
        idx = np.flatnonzero(mask)
        if idx.size == 0:
            return
        old = p.poses[idx]
        p.poses[idx] = centres[idx]
        ctx.record.moved(label, idx, old, centres[idx])
        if self.placement == "proposal":
            return  # the filter's commit weights the new pose
        if self.placement == "after_resampling" and ctx.resampled:
            # resampled weights are uniform: the move changes the map, not the weight
            ctx.commit(mask, reweight=False)
            return
        p.log_weights[idx] = ctx.epoch.log_weights_before[idx]
        ctx.commit(mask, reweight=True)


class ImportanceMove(Move):
    """A new pose from ``q`` with its importance weight (see the module docstring)."""

    placements = ("proposal", "weights")

    def apply(self, ctx, label, centres, mask):
        p, epoch = ctx.particles, ctx.epoch
        idx = np.flatnonzero(mask)
        if idx.size == 0:
            return
        x_new, q = self.proposal.draw(ctx, centres[idx], idx)
        log_q_new = q.logpdf(x_new)
        lp_new = log_prior(x_new, ctx, idx)
        before = epoch.log_weights_before
        if self.placement == "proposal":
            ctx.record.moved(label, idx, p.poses[idx], x_new, proposed=idx.size)
            p.poses[idx] = x_new
            # from the entering weight: a FastSLAM 2.0 sample's own correction is replaced
            p.log_weights[idx] = before[idx] + lp_new - log_q_new
            return
        # after the weights: choose between the old sample and the new one
        ll_new = log_likelihood(x_new, ctx, idx)
        log_w_new = before[idx] + ll_new + lp_new - log_q_new
        if epoch.association_log_weight is not None:
            # unknown association: the new and ignored observations' term is pose-independent
            log_w_new = log_w_new + epoch.association_log_weight[idx]
        take, log_w = choose_between(p.log_weights[idx], log_w_new, ctx.rng)
        moved = np.zeros(p.size, dtype=bool)
        moved[idx[take]] = True
        ctx.record.moved(label, idx[take], p.poses[idx[take]], x_new[take], proposed=idx.size)
        p.poses[idx[take]] = x_new[take]
        ctx.commit(moved, reweight=False)
        p.log_weights[idx] = log_w


class MetropolisMove(Move):
    """An independence Metropolis-Hastings move that keeps the weight (module docstring)."""

    needs_independent_centres = True

    def apply(self, ctx, label, centres, mask):
        p = ctx.particles
        idx = np.flatnonzero(mask)
        if idx.size == 0:
            return
        x_old = p.poses[idx]
        x_new, delta_log_q = self.proposal.propose(ctx, x_old, centres[idx], idx)
        ll_new, ll_old = log_likelihood(x_new, ctx, idx), log_likelihood(x_old, ctx, idx)
        delta_log_pi = (ll_new + log_prior(x_new, ctx, idx)) - (ll_old + log_prior(x_old, ctx,
                                                                                   idx))
        acc = metropolis_accept(delta_log_pi, delta_log_q, ctx.rng)
        ctx.record.moved(label, idx[acc], x_old[acc], x_new[acc], proposed=idx.size)
        if not acc.any():
            return
        if self.placement == "proposal":
            # the filter's commit will add the likelihood at the new pose; the weight must stay
            # the one of the old pose
            p.log_weights[idx[acc]] += ll_old[acc] - ll_new[acc]
            p.poses[idx[acc]] = x_new[acc]
            return
        moved = np.zeros(p.size, dtype=bool)
        moved[idx[acc]] = True
        p.poses[idx[acc]] = x_new[acc]
        ctx.commit(moved, reweight=False)


MOVES = {"none": FaithfulMove, "importance": ImportanceMove, "metropolis": MetropolisMove}
CORRECTIONS = tuple(MOVES)


def move_class(correction: str) -> type:
    """The move class a ``correction`` names: a key of :data:`MOVES` or ``module:Class``."""
    return named_class(correction, MOVES, Move, "correction")
