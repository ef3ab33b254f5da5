"""The fixed-lag history a resample-move needs, and the block target it serves.

Epochs are observation times, ``x_k`` the particle's pose at epoch ``k``, ``L`` the lag. At epoch
``t`` particle ``i``'s *block* is ``b = x_{t-L+1..t}``; the move leaves invariant

    pi_i(b) = prod_{k in lag} p(x_k | x_{k-1}, u_k) p(z_k | x_{0:k}, z_{1:k-1})

conditional on ``x_{0:t-L}`` (the *anchor* ``x_{t-L}`` and everything before it) and the map the
particle held after epoch ``t-L``. Both factors come from what the filter already computes:

- motion: the Gaussian epoch prior ``N(x_{k-1} (+) T_k, R(th_{k-1}) C_k R(th_{k-1})^T)``.
  The unicycle's noise-free propagation and its linearised covariance
  (:func:`~hybridslam.models.motion.block_pose_cov`) are SE(2)-equivariant, so the epoch's
  odometry enters only through the relative motion ``T_k`` (3,) and the covariance ``C_k`` in the
  frame of ``x_{k-1}``, both read off the epoch's snapshot once (``(+)`` is pose composition,
  ``R`` rotates the x, y block). Like the corrected GA/PSO moves, the target uses this
  linearised prior where FastSLAM 1.0 sampled by per-step nonlinear propagation.
- likelihood: the predictive likelihoods of re-running the particle's landmark EKFs
  (:func:`~hybridslam.landmarks.ekf_update`) over the lag from the pre-lag map.

The pre-lag map of a landmark the lag observes is its state in the snapshot of the first lag
epoch that observes it, so the map history is the last ``L`` :class:`~hybridslam.fastslam.epoch.
Epoch` snapshots (the observed landmarks only, never whole maps), carried through resampling
with ``Epoch.take``. Blocks are parametrised by *innovations* ``d_k = x_k - x_{k-1} (+) T_k``
(global frame, heading wrapped): the map ``d -> b`` is triangular with identity diagonal, so
densities in ``d`` are densities in ``b``. An epoch without motion (``C_k = 0``, e.g. an epoch
split off at the same step) ties ``x_k = x_{k-1} (+) T_k``: its innovation is 0. An epoch of one
control step has a singular ``C_k = V Q V^T`` (rank 2: two odometry noises move three pose
coordinates), yet its sampled pose carries real noise: the target gives it ``C_k`` plus a jitter
of ``JITTER_SHARE`` times its largest variance in every direction (a standard deviation 1 % of
the largest), so that its innovation stays free and every move stays reversible.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from ..angles import wrap_angle
from ..collect import Collector
from ..errors import ConfigError
from ..fastslam.epoch import commit
from ..landmarks import ekf_update
from .posegauss import LOG_2PI

# an epoch prior with less total variance than this [m^2 + rad^2] ties the pose to its
# predecessor; one with a determinant below _SINGULAR_DET [m^2 rad^2 m^2] but more variance is
# singular (one control step) and gets JITTER_SHARE of its largest variance on the diagonal
_TIED_TRACE = 1e-18
_SINGULAR_DET = 1e-24
JITTER_SHARE = 1e-4


def compose(a, t):
    """``a (+) t`` (..., 3): the pose ``t`` given in the frame of ``a``, in the world frame."""
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    out = np.empty(np.broadcast_shapes(a.shape, np.shape(t)))
    out[..., 0] = a[..., 0] + c * t[..., 0] - s * t[..., 1]
    out[..., 1] = a[..., 1] + s * t[..., 0] + c * t[..., 1]
    out[..., 2] = wrap_angle(a[..., 2] + t[..., 2])
    return out


def between(a, b):
    """``t`` with ``a (+) t = b`` (..., 3)."""
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    dx, dy = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]
    return np.stack([c * dx + s * dy, -s * dx + c * dy, wrap_angle(b[..., 2] - a[..., 2])], -1)


def rotation3(theta):
    """(..., 3, 3) rotation of the x, y block by ``theta`` (heading row and column identity)."""
    c, s = np.cos(theta), np.sin(theta)
    R = np.zeros(np.shape(theta) + (3, 3))
    R[..., 0, 0], R[..., 0, 1], R[..., 1, 0], R[..., 1, 1] = c, -s, s, c
    R[..., 2, 2] = 1.0
    return R


class BlockTarget:
    """``log pi_i`` of blocks of innovations, for every particle at once.

    Parameters
    ----------
    anchor : (M, 3) ``x_{t-L}`` [m, m, rad]
    epochs : L :class:`~hybridslam.fastslam.epoch.Epoch` snapshots of the lag, oldest first,
        known association (every particle's slots equal)
    T : (L, 3) relative motion of each lag epoch; C : (L, 3, 3) its covariance in the frame of
        the pose before it
    observation_cov : (2, 2) [m^2, rad^2]
    """

    def __init__(self, anchor, epochs, T, C, observation_cov):
        self.anchor = np.asarray(anchor, dtype=float)
        self.epochs = list(epochs)
        self.T, self.C = np.asarray(T, float), np.asarray(C, float)
        self.R = np.asarray(observation_cov, float)
        self.lag = len(self.epochs)
        self.free = np.trace(self.C, axis1=1, axis2=2) > _TIED_TRACE  # (L,)
        singular = self.free & (np.linalg.det(self.C) <= _SINGULAR_DET)
        jitter = JITTER_SHARE * np.linalg.eigvalsh(self.C)[:, -1]
        C = np.where(singular[:, None, None], self.C + jitter[:, None, None] * np.eye(3), self.C)
        C = np.where(self.free[:, None, None], C, np.eye(3))
        self.C_inv = np.linalg.inv(C)
        self.C_chol = np.linalg.cholesky(C)
        self._const = np.where(self.free, -0.5 * (np.linalg.slogdet(C)[1] + 3 * LOG_2PI), 0.0)
        # the lag's landmarks: slots (U,), where each epoch's observations sit in them, and the
        # pre-lag state of each from the snapshot of its first lag epoch
        slots = [e.slots[0] for e in self.epochs]
        self.slots, first = np.unique(np.concatenate(slots), return_index=True)
        self.loc = [np.searchsorted(self.slots, s) for s in slots]
        ends = np.cumsum([len(s) for s in slots])
        k_of = np.searchsorted(ends, first, side="right")
        j_of = first - np.concatenate([[0], ends[:-1]])[k_of]
        M, U = self.anchor.shape[0], len(self.slots)
        self.mu0 = np.empty((M, U, 2))
        self.S0 = np.empty((M, U, 2, 2))
        self.known0 = np.empty((M, U), dtype=bool)
        for u in range(U):  # a loop over the lag's landmarks, every particle at once
            e = self.epochs[k_of[u]]
            self.mu0[:, u], self.S0[:, u] = e.mu[:, j_of[u]], e.S[:, j_of[u]]
            self.known0[:, u] = e.known[:, j_of[u]]

    # --- innovations and poses --------------------------------------------------------------
    def poses(self, d, pid):
        """Block poses (n, L, 3) of innovations ``d`` (n, L, 3) for particles ``pid`` (n,)."""
        out = np.empty_like(d)
        prev = self.anchor[pid]
        for k in range(self.lag):
            out[:, k] = compose(prev, self.T[k])
            out[:, k, :2] += d[:, k, :2]
            out[:, k, 2] = wrap_angle(out[:, k, 2] + d[:, k, 2])
            prev = out[:, k]
        return out

    def innovations(self, block, pid):
        """Innovations (n, L, 3) of block poses (n, L, 3) of particles ``pid``."""
        prev = np.concatenate([self.anchor[pid][:, None], block[:, :-1]], axis=1)
        d = block - compose(prev, self.T)
        d[..., 2] = wrap_angle(d[..., 2])
        return np.where(self.free[:, None], d, 0.0)

    def reference_chol(self, pid):
        """(n, L, 3, 3) square roots of the motion covariance along the noise-free chain from
        the anchor: they depend on the anchor only, never on a particle's block."""
        theta = self.anchor[pid][:, 2:3] + np.concatenate(
            [[0.0], np.cumsum(self.T[:-1, 2])])[None]
        return rotation3(theta) @ self.C_chol

    # --- the target -------------------------------------------------------------------------
    def log_motion(self, d, block, pid):
        """``sum_k log p(x_k | x_{k-1})`` (n,) of innovations ``d`` and their poses."""
        prev_theta = np.concatenate([self.anchor[pid][:, None, 2], block[:, :-1, 2]], axis=1)
        c, s = np.cos(prev_theta), np.sin(prev_theta)
        loc = np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1],
                        d[..., 2]], -1)  # (n, L, 3) in the frame of x_{k-1}
        maha = np.einsum("nki,kij,nkj->nk", loc, self.C_inv, loc)
        return np.sum(np.where(self.free, self._const - 0.5 * maha, 0.0), axis=1)

    def rerun(self, block, pid, keep=False):
        """Re-run the landmark EKFs of particles ``pid`` (n,) over the lag at poses ``block``
        (n, L, 3). Returns the log likelihood (n,) and, with ``keep``, the snapshots
        ``[(mu (n, J_k, 2), S, known)]`` of each lag epoch before its update."""
        mu, S, known = self.mu0[pid], self.S0[pid], self.known0[pid]
        ll = np.zeros(len(pid))
        snaps = []
        for k, e in enumerate(self.epochs):
            loc = self.loc[k]
            if keep:
                snaps.append((mu[:, loc].copy(), S[:, loc].copy(), known[:, loc].copy()))
            lk, mu[:, loc], S[:, loc] = ekf_update(block[:, k], e.z, mu[:, loc], S[:, loc],
                                                   known[:, loc], self.R)
            known[:, loc] = True
            ll += lk
        return ll, snaps

    def log_pi(self, d, pid, keep=False):
        """``log pi`` (n,) of innovations ``d`` (n, L, 3) of particles ``pid`` (n,); with
        ``keep`` also the re-run's snapshots (:meth:`rerun`)."""
        block = self.poses(d, pid)
        ll, snaps = self.rerun(block, pid, keep)
        lp = self.log_motion(d, block, pid) + ll
        return (lp, snaps) if keep else lp


class LagHistory:
    """The last ``lag`` epochs of a run (module docstring), kept by a stage placed after
    resampling: :meth:`advance` once per epoch, :meth:`target` for a move, :meth:`write` to
    commit moved blocks (poses, snapshots and the particles' maps)."""

    def __init__(self, lag: int):
        self.lag = int(lag)
        self.poses = deque(maxlen=lag + 1)  # (M, 3) after each epoch, oldest is the anchor
        self.epochs = deque(maxlen=lag)  # Epoch snapshots of the epochs after the anchor
        self.motion = deque(maxlen=lag)  # (T (3,), C (3, 3)) of those epochs
        self.parents = deque(maxlen=lag)  # (M,) resampling parents of those epochs

    @property
    def length(self) -> int:
        """The usable lag now: ``min(lag, epochs seen - 1)``."""
        return len(self.epochs)

    def advance(self, ctx) -> None:
        """Record epoch ``t`` from the context of a stage after resampling."""
        e = ctx.epoch
        if e.used is not None:
            raise ConfigError("a resample-move stage needs association=known")
        if not np.all(e.slots == e.slots[:1]):
            raise ConfigError("a resample-move stage needs every particle's slots equal")
        M = ctx.particles.size
        parents = ctx.record.parents if ctx.resampled else None
        if parents is not None:
            self.poses = deque([x[parents] for x in self.poses], maxlen=self.lag + 1)
            self.epochs = deque([s.take(parents) for s in self.epochs], maxlen=self.lag)
        if self.poses:
            prev = self.poses[-1]
            T = between(prev[0], e.prior_mean[0])
            Rt = rotation3(prev[0, 2])
            C = Rt.T @ e.prior_cov[0] @ Rt
            self.epochs.append(e.take(np.arange(M)))
            self.motion.append((T, 0.5 * (C + C.T)))
            self.parents.append(np.arange(M) if parents is None else np.asarray(parents))
        self.poses.append(ctx.particles.poses.copy())

    def lag_ancestors(self) -> np.ndarray:
        """(M,) index, among the particles after the anchor epoch, of each particle's ancestor."""
        anc = np.arange(self.poses[-1].shape[0])
        for par in reversed(self.parents):
            anc = par[anc]
        return anc

    def samplers(self) -> np.ndarray:
        """(L, M) per lag epoch, the index before that epoch's resampling of the particle
        each particle descends from: the one that sampled its pose there. Equal labels mark
        relatives, whose blocks a move may have set apart but not made independent."""
        anc, out = np.arange(self.poses[-1].shape[0]), []
        for par in reversed(self.parents):
            anc = par[anc]
            out.append(anc)
        return np.stack(out[::-1]) if out else np.zeros((0, anc.size), dtype=np.int64)

    def target(self, observation_cov) -> BlockTarget:
        T = np.array([m[0] for m in self.motion])
        C = np.array([m[1] for m in self.motion])
        return BlockTarget(self.poses[0], self.epochs, T, C, observation_cov)

    def block(self) -> np.ndarray:
        """(M, L, 3) every particle's current block."""
        return np.stack(list(self.poses)[1:], axis=1)

    def write(self, ctx, target: BlockTarget, moved, d, snaps=None) -> None:
        """Commit new innovations ``d`` (n, L, 3) of particles ``moved`` (n,): their lag poses,
        the snapshots of the lag epochs (``snaps`` of their re-run, else re-run here), their
        landmark maps (re-updated through :func:`~hybridslam.fastslam.epoch.commit` epoch by
        epoch) and current poses."""
        if len(moved) == 0:
            return
        block = target.poses(d, moved)
        if snaps is None:
            _, snaps = target.rerun(block, moved, keep=True)
        p = ctx.particles
        mask = np.zeros(p.size, dtype=bool)
        mask[moved] = True
        for k, (e, (mu, S, known)) in enumerate(zip(self.epochs, snaps, strict=True)):
            e.mu[moved], e.S[moved], e.known[moved] = mu, S, known
            self.poses[k + 1][moved] = block[:, k]
            p.poses[moved] = block[:, k]
            commit(p, e, ctx.observation_cov, mask, reweight=False)


class LagAncestors(Collector):
    """Distinct ancestors ``lag`` epochs back, for any particle filter (path coalescence).

    Follows the resampling parents of every epoch (``EpochRecord.parents``). ``result()``:
    (E,) the share of the particles after epoch ``t-lag`` that have a descendant after epoch
    ``t``; ``summary()``: ``lag{lag}_ancestors``, its mean over the epochs. Without moves this is
    also the share of distinct poses ``lag`` epochs back; a resample-move stage reports those
    after its moves (``{label}_lag_distinct``).
    """

    def __init__(self, lag: int = 4):
        self.lag = int(lag)
        self.name = f"lag{self.lag}_ancestors"
        self._parents = deque(maxlen=self.lag)
        self._share = []

    def on_epoch(self, event):
        m = event.particles.size
        par = event.record.parents
        self._parents.append(np.arange(m) if par is None else np.asarray(par))
        anc = np.arange(m)
        for p in reversed(self._parents):
            anc = p[anc]
        self._share.append(np.unique(anc).size / m)

    def result(self):
        return np.asarray(self._share)

    def summary(self):
        return {self.name: float(np.mean(self._share)) if self._share else 1.0}
