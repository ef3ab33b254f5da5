"""fastslam1_rm in the filter on one app episode: is the move's target the filter's own?

Prints, over every move of a run (filter seed 0): the largest change of pose and of the lag's
landmark means a move with walk scale ``WALK`` made (round-off for ``WALK`` ~ 0), the largest
difference between the particle's map and the re-run of its lag EKFs from the snapshots at the
unmoved block (0 = the target's likelihood is the filter's), and the mean Mahalanobis of the
filter's own lag innovations under the target's linearised motion covariance (3 = chi2(3)).

    python benchmarks/rm_identity_check.py EPISODE.npz WALK
    # e.g. EPISODE.npz = the episode.npz of a run dir of
    # hybridslam-run sim.engine=kinematic world.loops=1 seed=0 variant=fastslam1 plots=false
"""
import sys

import numpy as np

from hybridslam.config import FilterConfig
from hybridslam.episode import load_episode
from hybridslam.landmarks import ekf_update
from hybridslam.runner import run_filter
from hybridslam.soft import resample_move as rm
from testbed.app.config import variant_spec

path, ws = sys.argv[1], float(sys.argv[2])
orig = rm.ResampleMoveStage._move
st = {"pose": 0.0, "map": 0.0, "rerun_map": 0.0, "maha": [], "free": [], "n": 0}



def patched(self, ctx, hist):
    p = ctx.particles
    target = hist.target(ctx.observation_cov)
    slots = target.slots[None].repeat(p.size, 0)
    mu0, _, _ = p.gather(slots)
    pose0 = p.poses.copy()
    block = hist.block()
    mu, S, known = target.mu0.copy(), target.S0.copy(), target.known0.copy()
    for k, e in enumerate(target.epochs):
        loc = target.loc[k]
        _, mu[:, loc], S[:, loc] = ekf_update(block[:, k], e.z, mu[:, loc], S[:, loc],
                                              known[:, loc], target.R)
        known[:, loc] = True
    st["rerun_map"] = max(st["rerun_map"], np.abs(mu - mu0).max())
    pid = np.arange(p.size)
    d = target.innovations(block, pid)
    prev_theta = np.concatenate([target.anchor[:, None, 2], block[:, :-1, 2]], axis=1)
    c, s = np.cos(prev_theta), np.sin(prev_theta)
    loc = np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1], d[..., 2]], -1)
    st["maha"].append(np.einsum("nki,kij,nkj->nk", loc, target.C_inv, loc).mean(0))
    st["free"].append(target.free.copy())
    orig(self, ctx, hist)
    mu1, _, _ = p.gather(slots)
    st["pose"] = max(st["pose"], np.abs(p.poses - pose0).max())
    st["map"] = max(st["map"], np.abs(mu1 - mu0).max())
    st["n"] += 1

rm.ResampleMoveStage._move = patched
ep = load_episode(path)
spec = variant_spec("fastslam1_rm")
spec["stages"][0]["walk_scale"] = ws
run_filter(ep, FilterConfig.from_mapping(spec), seed=0)
maha = np.array(st["maha"])
print(f"walk {ws}: moves {st['n']}, max |pose change| {st['pose']:.3g}, max |map change| "
      f"{st['map']:.3g}, max |rerun map - map| {st['rerun_map']:.3g}, mean Mahalanobis of "
      f"lag innovations per epoch {maha.mean(0).round(2)} (chi2(3) mean 3), all free "
      f"{np.all(st['free'])}")
