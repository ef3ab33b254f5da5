"""fastslam1 vs fastslam1_rm (walk 0.5) vs a placebo fastslam1_rm (walk 1e-6, the same filter
in distribution as FastSLAM 1.0): per-episode means over filter seeds, paired differences with
95 % t margins, Wilcoxon p and the pooled filter-seed SD. Reads metrics.json of the sweeps:

    C="sim.engine=kinematic world.loops=1 seed=range(0,12) plots=false progress=false \
       reference=true reference_particles=1000 cache=true"
    hybridslam-run -m $C variant=fastslam1,fastslam1_rm hydra.sweep.dir=runs/ref_a
    hybridslam-run -m $C variant=fastslam1_rm ++variant.stages.0.walk_scale=1e-6 \
        hydra.sweep.dir=runs/ref_b
    hybridslam-run -m $C filter_seed=1000,1001 variant=fastslam1,fastslam1_rm \
        hydra.sweep.dir=runs/fs_a
    hybridslam-run -m $C filter_seed=1000,1001 variant=fastslam1_rm \
        ++variant.stages.0.walk_scale=1e-6 hydra.sweep.dir=runs/fs_b
    hybridslam-run -m $C filter_seed=1002,1003,1004 variant=fastslam1,fastslam1_rm \
        hydra.sweep.dir=runs/fs_c
    python benchmarks/rm_placebo_table.py   # from the directory holding runs/

Each variant's per-episode value is the mean over the filter seeds it ran (6 for fastslam1
and fastslam1_rm, 3 for the placebo, which was not run at filter seeds 1002-1004).
"""
import glob
import json

import numpy as np
from scipy.stats import wilcoxon

g = {}
SWEEPS = [("runs/ref_a", None), ("runs/fs_a", None), ("runs/fs_c", None),
          ("runs/ref_b", "rm_w1e-6"), ("runs/fs_b", "rm_w1e-6")]
for d, lab in SWEEPS:
    for f in glob.glob(d + "/*/metrics.json"):
        m = json.load(open(f))
        v = lab or {"fastslam1": "fs1", "fastslam1_rm": "rm_w0.5"}[m["variant"]]
        g.setdefault(v, {}).setdefault(m["seed"], []).append(m)
names = ["fs1", "rm_w0.5", "rm_w1e-6"]
seeds = sorted(set.intersection(*[set(g[n]) for n in names]))
print("episodes", len(seeds), "filter seeds per episode", {n: len(g[n][seeds[0]]) for n in names})
for key in ["rmse_pose_ref_m", "rmse_pose_m", "rmse_landmarks_ref_m"]:
    print(f"## {key}")
    per = {n: np.array([[m[key] for m in g[n][s]] for s in seeds]) for n in names}
    for n in names:
        x = per[n].mean(1)
        sd = np.sqrt(per[n].var(1, ddof=1).mean())
        p = wilcoxon(x, per["fs1"].mean(1)).pvalue if n != "fs1" else np.nan
        diff = x - per["fs1"].mean(1)
        print(f"  {n:9s} mean {x.mean():6.3f}  diff vs fs1 {diff.mean():+6.3f} "
              f"(95% t {1.96*diff.std(ddof=1)/np.sqrt(len(diff)):.3f})  p {p:.3f}  "
              f"filter-seed sd {sd:.3f}")
