"""Fixed-lag resample-move: each particle's last ``L`` poses moved by an exact kernel.

Gilks and Berzuini (2001) resample-move; in SLAM, Beevers and Huang's fixed-lag roughening
(ICRA 2007). After resampling the copies of one ancestor share their path and map; at the
epochs a *trigger* selects, every particle proposes a new block of its last ``L`` poses and,
with ``correction: metropolis``, accepts it with the exact Metropolis-Hastings ratio

    alpha = min(1, pi(b') q(b | .) / (pi(b) q(b' | .)))

(``pi`` = motion terms x predictive likelihoods of the landmark EKFs re-run over the lag from
the map the particle held ``L`` epochs ago, :mod:`hybridslam.soft.lag`), keeping its weight.
With ``correction: importance`` (Doucet, Briers and Senecal 2006) the draw is not accepted or
rejected: it carries the incremental weight ``pi(b') q(b | .) / (pi(b) q(b' | .))`` (an SMC
sampler with the proposal as backward kernel) and the particle keeps the old or the new block
unbiasedly (:func:`~hybridslam.soft.moves.choose_between`). An accepted block changes the
particle's lag poses, its snapshots, its map (the lag's landmarks) and its current pose, so
copies of one ancestor diverge in path *and* map.

Proposals (``proposals``, applied in order, ``sweeps`` times):

``walk``   random walk on the innovations, ``d' = d + walk_scale Sigma_ref^1/2 eps``
           (symmetric: the q ratio is 1);
``prior``, ``ga``, ``pso``, ``ga_pso``  independence proposals ``d' ~ N(c, s^2 Sigma_ref)``,
           ``s = proposal_scale``, around centres of :mod:`hybridslam.soft.block_centres`.

``Sigma_ref`` is the motion covariance along the noise-free chain from the anchor: it depends
on no block, so the walk stays symmetric. Triggers (``trigger``, any of): ``resampled`` (the
epoch resampled), ``ancestors`` (fewer than ``ancestors_share`` M distinct poses ``L`` epochs
back), ``reobserved`` (a landmark seen again after ``reobserved_gap`` epochs), ``always``.
The stage must be the last one after resampling; it needs ``association: known``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..angles import wrap_angle
from ..checks import check_choice, check_int, check_number, set_fields
from ..collect import Collector
from ..errors import ConfigError
from .block_centres import CENTRE_KINDS, block_centres, prior_draws
from .lag import LagHistory
from .moves import choose_between, metropolis_accept
from .stage import Stage

PROPOSAL_KINDS = ("walk",) + CENTRE_KINDS
TRIGGERS = ("resampled", "ancestors", "reobserved", "always")
BLOCK_CORRECTIONS = ("metropolis", "importance")


@dataclass(frozen=True)
class ResampleMoveOptions:
    """Options of the fixed-lag resample-move stage (see the module docstring)."""

    label: str = "rm"
    placement: str = "after_resampling"
    correction: str = "metropolis"
    proposal_scale: float = 1.0  # s of the independence proposals
    record_weights: bool = False
    lag: int = 4  # L [epochs]
    proposals: tuple = ("walk",)
    sweeps: int = 1
    walk_scale: float = 0.5
    trigger: tuple = ("resampled",)
    ancestors_share: float = 0.5
    reobserved_gap: int = 25  # [epochs]
    # GA centres
    children: int = 4
    mutation_rate: float = 0.5
    mutation_scale: float = 0.5
    # PSO centres
    agents: int = 4
    iterations: int = 2
    inertia: float = 0.7298
    c1: float = 1.49618
    c2: float = 1.49618
    velocity_clamp: float = 1.0

    def __post_init__(self):
        if not isinstance(self.label, str) or not self.label:
            raise ConfigError(f"label={self.label!r} must be a non-empty string")
        check_choice("", "placement", self.placement, ("after_resampling",))
        check_choice("", "correction", self.correction, BLOCK_CORRECTIONS)
        for key, kinds in (("proposals", PROPOSAL_KINDS), ("trigger", TRIGGERS)):
            value = getattr(self, key)
            value = (value,) if isinstance(value, str) else tuple(value)
            if not value:
                raise ConfigError(f"{key} must name at least one of {', '.join(kinds)}")
            for v in value:
                check_choice("", key, v, kinds)
            set_fields(self, **{key: value})
        set_fields(
            self,
            lag=check_int("", "lag", self.lag, lo=1, hi=50),
            sweeps=check_int("", "sweeps", self.sweeps, lo=1, hi=100),
            reobserved_gap=check_int("", "reobserved_gap", self.reobserved_gap, lo=1),
            children=check_int("", "children", self.children, lo=1),
            agents=check_int("", "agents", self.agents, lo=2),
            iterations=check_int("", "iterations", self.iterations, lo=0),
        )
        for key, lo, hi in (("proposal_scale", 0.0, 100.0), ("walk_scale", 0.0, 100.0),
                            ("mutation_scale", 0.0, 100.0), ("velocity_clamp", 0.0, 100.0)):
            set_fields(self, **{key: check_number("", key, getattr(self, key), lo=lo, hi=hi,
                                                  lo_open=True)})
        for key in ("ancestors_share", "mutation_rate", "inertia", "c1", "c2"):
            set_fields(self, **{key: check_number("", key, getattr(self, key), lo=0.0,
                                                  hi=1.0 if key.endswith(("share", "rate"))
                                                  else 10.0)})


def log_q(target, d, centre, pid, scale):
    """``log N(d; centre, scale^2 Sigma_ref)`` (n,) up to a constant, free epochs only."""
    chol = scale * target.reference_chol(pid)  # (n, L, 3, 3)
    white = np.linalg.solve(chol, (d - centre)[..., None])[..., 0]
    return -0.5 * np.sum(np.where(target.free[:, None], white * white, 0.0), axis=(1, 2))


def propose(kind, target, d, pid, rng, opts, d_frozen, lineage):
    """``(d' (n, L, 3), log q(d | .) - log q(d' | .) (n,))`` of one proposal ``kind``."""
    if kind == "walk":
        step = opts.walk_scale * prior_draws(target, pid, rng, 1)[0]
        d_new = d + step
        d_new[..., 2] = wrap_angle(d_new[..., 2])
        return d_new, np.zeros(len(pid))
    centre = block_centres(kind, target, d_frozen, lineage, pid, rng, opts)
    d_new = centre + opts.proposal_scale * prior_draws(target, pid, rng, 1)[0]
    d_new[..., 2] = wrap_angle(d_new[..., 2])
    s = opts.proposal_scale
    return d_new, log_q(target, d, centre, pid, s) - log_q(target, d_new, centre, pid, s)


def move_step(kind, target, d, lp, log_w, pid, rng, opts, d_frozen, lineage, snaps=None):
    """One proposal for every particle ``pid``: returns ``(d, lp, log_w, changed (n,))``
    (``log_w`` changes only with ``correction: importance``). ``snaps``, the re-run snapshots
    of the current blocks (:meth:`~hybridslam.soft.lag.BlockTarget.rerun`), are updated in
    place where a particle changes."""
    d_new, dlq = propose(kind, target, d, pid, rng, opts, d_frozen, lineage)
    if snaps is None:
        lp_new = target.log_pi(d_new, pid)
    else:
        lp_new, snaps_new = target.log_pi(d_new, pid, keep=True)
    if opts.correction == "metropolis":
        take = metropolis_accept(lp_new - lp, dlq, rng)
    else:
        log_w_new = log_w + np.nan_to_num(lp_new - lp + dlq, nan=-np.inf)
        take, log_w = choose_between(log_w, log_w_new, rng)
    d = np.where(take[:, None, None], d_new, d)
    lp = np.where(take, lp_new, lp)
    if snaps is not None:
        for old, new in zip(snaps, snaps_new, strict=True):
            for a, b in zip(old, new, strict=True):
                a[take] = b[take]
    return d, lp, log_w, take


class _RunState:
    def __init__(self, rng, lag):
        self.rng = rng
        self.history = LagHistory(lag)
        self.last_seen = {}
        self.epoch = 0


class ResampleMoveStage(Stage):
    """The fixed-lag resample-move stage (module docstring)."""

    Options = ResampleMoveOptions
    needs_prior = True
    must_be_last = True  # it records the epoch's final poses (FastSLAM refuses a stage after)

    def __init__(self, options):
        self.options = options
        self._state = None
        self.last = {}  # this epoch's statistics (read by ResampleMoveStats)

    def collectors(self):
        """Collectors this stage adds to every run (its acceptance and lag statistics)."""
        return [ResampleMoveStats(self)]

    def start_run(self) -> None:
        """A new filter run: its history starts empty (even on the last run's generator)."""
        self._state = None

    def _run_state(self, ctx):
        # a new run (start_run), or a new generator without one, starts a new history
        if self._state is None or self._state.rng is not ctx.rng:
            self._state = _RunState(ctx.rng, self.options.lag)
        return self._state

    def _triggered(self, ctx, state) -> bool:
        o, hist = self.options, state.history
        fired = "always" in o.trigger or ("resampled" in o.trigger and ctx.resampled)
        if "ancestors" in o.trigger and hist.length:
            distinct = np.unique(hist.poses[0], axis=0).shape[0]
            fired |= distinct < o.ancestors_share * ctx.particles.size
        if "reobserved" in o.trigger:
            for s in ctx.epoch.slots[0].tolist():
                seen = state.last_seen.get(s)
                fired |= seen is not None and state.epoch - seen >= o.reobserved_gap
        for s in ctx.epoch.slots[0].tolist():
            state.last_seen[s] = state.epoch
        return bool(fired)

    def __call__(self, ctx) -> None:
        o = self.options
        ctx.record.stage_started(o.label, ctx.particles.log_weights)
        state = self._run_state(ctx)
        hist = state.history
        hist.advance(ctx)
        fired = self._triggered(ctx, state)
        self.last = {"fired": fired and hist.length > 0, "proposed": {}, "accepted": {}}
        if self.last["fired"]:
            self._move(ctx, hist)
        state.epoch += 1
        M = ctx.particles.size
        self.last["lag_ancestors"] = np.unique(hist.lag_ancestors()).size / M
        self.last["lag_distinct"] = np.unique(hist.poses[0], axis=0).shape[0] / M
        ctx.record.stage_finished(ctx.particles.log_weights)

    def _move(self, ctx, hist) -> None:
        o, p = self.options, ctx.particles
        target = hist.target(ctx.observation_cov)
        pid = np.arange(p.size)
        block = hist.block()
        d = target.innovations(block, pid)
        lp, snaps = target.log_pi(d, pid, keep=True)
        # donors are the blocks of particles of no common sampler at any lag epoch: relatives
        # that a walk set apart still hold the particle's own block plus a small step
        d_frozen, lineage = d.copy(), hist.samplers()
        log_w = p.log_weights.copy()
        for _ in range(o.sweeps):
            for kind in o.proposals:
                before = target.poses(d, pid)[:, -1]
                d, lp, log_w, take = move_step(kind, target, d, lp, log_w, pid, ctx.rng, o,
                                               d_frozen, lineage, snaps)
                acc = np.flatnonzero(take)
                ctx.record.moved(o.label, acc, before[acc],
                                 target.poses(d[acc], acc)[:, -1], proposed=p.size)
                self.last["proposed"][kind] = self.last["proposed"].get(kind, 0) + p.size
                self.last["accepted"][kind] = self.last["accepted"].get(kind, 0) + acc.size
        if o.correction == "importance":
            p.log_weights = log_w
        changed = np.flatnonzero(np.any(d != d_frozen, axis=(1, 2)))
        hist.write(ctx, target, changed, d[changed],
                   [tuple(a[changed] for a in snap) for snap in snaps])


class ResampleMoveStats(Collector):
    """A resample-move stage's statistics over a run. ``summary()``: ``{label}_fired_share``
    (epochs it moved / epochs), ``{label}_acceptance_{proposal}``, ``{label}_lag_ancestors``
    (mean share of distinct ancestors L epochs back) and ``{label}_lag_distinct`` (mean share
    of distinct poses L epochs back, after the moves)."""

    def __init__(self, stage):
        self.stage = stage
        self.name = f"{stage.label}_stats"
        self._epochs, self._fired = 0, 0
        self._prop, self._acc = {}, {}
        self._anc, self._dist = [], []

    def on_epoch(self, event):
        last = self.stage.last
        self._epochs += 1
        self._fired += int(last.get("fired", False))
        for k, v in last.get("proposed", {}).items():
            self._prop[k] = self._prop.get(k, 0) + v
            self._acc[k] = self._acc.get(k, 0) + last["accepted"][k]
        self._anc.append(last.get("lag_ancestors", 1.0))
        self._dist.append(last.get("lag_distinct", 1.0))

    def result(self):
        return {"lag_ancestors": np.asarray(self._anc), "lag_distinct": np.asarray(self._dist),
                "proposed": dict(self._prop), "accepted": dict(self._acc)}

    def summary(self):
        label = self.stage.label
        out = {f"{label}_fired_share": self._fired / max(self._epochs, 1),
               f"{label}_lag_ancestors": float(np.mean(self._anc)) if self._anc else 1.0,
               f"{label}_lag_distinct": float(np.mean(self._dist)) if self._dist else 1.0}
        for k, n in self._prop.items():
            out[f"{label}_acceptance_{k}"] = self._acc[k] / max(n, 1)
        return out
