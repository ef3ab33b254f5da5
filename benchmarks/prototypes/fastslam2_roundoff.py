"""Round-off evidence for FastSLAM 2.0's compiled kernels: every epoch's refined proposal and
every block's covariance growth recomputed by the former numpy code (the products through
``gaussian.sandwich``, numpy's Cholesky) on the same inputs, while the run follows the kernels.

    python benchmarks/prototypes/fastslam2_roundoff.py EPISODE.npz PARTICLES SEED

Prints the largest differences and the condition number of the refined covariances where the
log weights differ most (a difference of about cond(P) x 1e-16 relative is round-off).
"""

from __future__ import annotations

import copy
import sys

import numpy as np

from hybridslam.angles import wrap_angle
from hybridslam.episode import load_episode
from hybridslam.estimators import run_variant
from hybridslam.fastslam import proposal as prop
from hybridslam.gaussian import inv2, log_gaussian, sandwich
from hybridslam.models.motion import motion_jacobians
from hybridslam.models.observation import innovation, observation_jacobians, predict_observation
from testbed.app.config import variant_spec

JITTER = 1e-12 * np.eye(3)


def numpy_sample(poses, covs, epoch, R, normals):
    """The refined proposal as numpy computed it before the kernel (proposal.py at 2d07f21)."""
    mean, P = poses.copy(), covs.copy()
    for j in range(epoch.z.shape[0]):
        k = epoch.known[:, j]
        if not k.any():
            continue
        mu, S = epoch.mu[:, j], epoch.S[:, j]
        z_pred = predict_observation(mean, mu)
        Hx, Hm = observation_jacobians(mean, mu)
        noise = sandwich(Hm, S) + R
        S_z = sandwich(Hx, P) + noise
        K = P @ np.swapaxes(Hx, -1, -2) @ inv2(S_z)
        nu = innovation(epoch.z[j], z_pred)
        new_mean = mean + (K @ nu[:, :, None])[..., 0]
        new_mean[:, 2] = wrap_angle(new_mean[:, 2])
        I_KH = np.eye(3) - K @ Hx
        new_P = sandwich(I_KH, P) + sandwich(K, noise)
        mean = np.where(k[:, None], new_mean, mean)
        P = np.where(k[:, None, None], new_P, P)
    x = mean + (np.linalg.cholesky(P + JITTER) @ normals[:, :, None])[..., 0]
    x[:, 2] = wrap_angle(x[:, 2])
    d_prior, d_prop = x - epoch.prior_mean, x - mean
    d_prior[:, 2], d_prop[:, 2] = wrap_angle(d_prior[:, 2]), wrap_angle(d_prop[:, 2])
    log_w = (log_gaussian(d_prior, 0.0, epoch.prior_cov + JITTER)
             - log_gaussian(d_prop, 0.0, P + JITTER))
    return x, log_w, P


def numpy_grow(P, start, path, odometry, dt, Q0, cov_scale):
    """The covariance growth as numpy computed it before the kernel."""
    before = np.concatenate([start[None], path[:-1]], axis=0)
    stack = np.empty((odometry.shape[0],) + P.shape)
    for b in range(odometry.shape[0]):
        G, V = motion_jacobians(before[b], odometry[b, 0], odometry[b, 1], dt[b])
        Q = Q0 if cov_scale is None else cov_scale[b] * Q0
        P = sandwich(G, P) + sandwich(V, Q)
        stack[b] = P
    return stack


def main(path, particles, seed):
    samples, grows = [], []
    kernel_sample, kernel_grow = prop.RefinedProposal._sample, prop.grow_pose_covs

    def sample(self, ctx):
        p, epoch = ctx.particles, ctx.epoch
        state = copy.deepcopy(ctx.rng.bit_generator.state)
        normals = ctx.rng.standard_normal((p.size, 3, 1))[..., 0]
        ctx.rng.bit_generator.state = state  # the kernel's call draws the same normals
        x_np, lw_np, P_np = numpy_sample(p.poses, p.pose_covs, epoch, ctx.observation_cov,
                                         normals)
        lw = kernel_sample(self, ctx)
        ev = np.linalg.eigvalsh(0.5 * (P_np + np.swapaxes(P_np, -1, -2)) + JITTER)
        samples.append((np.max(np.abs(p.poses - x_np)), np.max(np.abs(lw - lw_np)),
                        np.max(ev[:, -1] / ev[:, 0])))
        return lw

    def grow(start, path, odometry, dt, Q, P0, cov_scale=None):
        new = kernel_grow(start, path, odometry, dt, Q, P0, cov_scale)
        old = numpy_grow(P0, start, path, odometry, dt, Q, cov_scale)
        nz = old != 0
        grows.append(np.max(np.abs(new - old)[nz] / np.abs(old[nz])) if nz.any() else 0.0)
        return new

    prop.RefinedProposal._sample, prop.grow_pose_covs = sample, grow
    run_variant(load_episode(path), {**variant_spec("fastslam2"), "particles": particles}, seed)
    dx, dlw, cond = (np.array(c) for c in zip(*samples, strict=True))
    big = dlw > 1e-10
    print(f"{len(samples)} epochs: sampled poses max |dx| {dx.max():.1e} m; log-weight "
          f"increment max |d| {dlw.max():.1e}; {len(grows)} blocks: covariance growth max "
          f"relative difference {max(grows):.1e}")
    print(f"condition of the refined covariances: median {np.median(cond):.1e}, at the "
          f"largest log-weight difference {cond[np.argmax(dlw)]:.1e}; {big.sum()} epochs with "
          f"|d log w| > 1e-10" + (f", their median condition {np.median(cond[big]):.1e}"
                                 if big.any() else ""))


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]))
