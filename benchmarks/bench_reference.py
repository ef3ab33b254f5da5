"""The project's FastSLAM 1.0 against a plain numpy FastSLAM 1.0 (``reference_fastslam.py``).

Both run on the same kinematic webmap episode (``bench_filters.episodes()[35]``: one loop,
about 8 900 control steps, 1.4 observations per epoch) with M particles, interleaved
(project, reference, project, ...) ``--repeats`` times; each figure is the best run. The
project's time is ``RunResult.filter_wall_s`` (prediction, updates, resampling and the per-step
estimate); the reference's is its whole call, which does the same work. Both position RMSEs
against the truth are printed so that the comparison is between filters of the same accuracy
(different random draws: they agree in distribution, not bit for bit)::

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_reference.py [--repeats 3]
        [--particles 100] [--seeds 5]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_filters import episodes  # noqa: E402
from reference_fastslam import reference_fastslam1  # noqa: E402

from hybridslam.config import FilterConfig  # noqa: E402
from hybridslam.metrics import rmse_position  # noqa: E402
from hybridslam.runner import run_filter  # noqa: E402


def time_pair(ep, m: int, repeats: int, seed: int = 0):
    """Best seconds per control step of (project, reference), interleaved."""
    best_p = best_r = np.inf
    for _ in range(repeats):
        res = run_filter(ep, FilterConfig(proposal="fastslam1", particles=m), seed=seed)
        best_p = min(best_p, res.filter_wall_s / ep.n_steps)
        t0 = time.perf_counter()
        reference_fastslam1(ep, m, np.random.default_rng(seed))
        best_r = min(best_r, (time.perf_counter() - t0) / ep.n_steps)
    return best_p, best_r


def accuracy(ep, m: int, seeds: int):
    """Mean position RMSE [m] over ``seeds`` seeds of (project, reference)."""
    rp, rr = [], []
    for s in range(seeds):
        res = run_filter(ep, FilterConfig(proposal="fastslam1", particles=m), seed=s)
        rp.append(rmse_position(res.pose_mean, ep.truth_pose))
        rr.append(rmse_position(reference_fastslam1(ep, m, np.random.default_rng(s)),
                                ep.truth_pose))
    return np.array(rp), np.array(rr)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--particles", type=int, nargs="+", default=[100])
    ap.add_argument("--seeds", type=int, default=5, help="seeds for the accuracy check")
    args = ap.parse_args(argv)
    ep = episodes(quick=True)[35]
    print(f"webmap: {ep.n_steps} control steps, {len(np.unique(ep.obs_step))} observation steps; "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores, "
          f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')}\n")
    print("| M | project us / step | reference us / step | project / reference | "
          f"RMSE project [m] | RMSE reference [m] (mean of {args.seeds} seeds) |")
    print("|---|---|---|---|---|---|")
    for m in args.particles:
        p, r = time_pair(ep, m, args.repeats)
        rp, rr = accuracy(ep, m, args.seeds)
        print(f"| {m} | {1e6 * p:.1f} | {1e6 * r:.1f} | {p / r:.2f} | "
              f"{rp.mean():.3f} +- {rp.std():.3f} | {rr.mean():.3f} +- {rr.std():.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
