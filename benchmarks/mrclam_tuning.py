"""Choose the noise a filter assumes on MRCLAM: a grid on some robots, checked on another.

FastSLAM 1.0 with 100 particles and known association runs over the first ``--duration``
seconds of each robot in ``--tune`` for every combination on the grid of assumed
``odometry_std``, ``observation_std`` and the loader's ``time_shift_s``, over ``--seeds`` seeds.
The score of a combination is the mean over the tuning robots of (mean + max robot RMSE over
seeds) / 2 divided by dead reckoning's RMSE on that robot: the worst seed counts, because
FastSLAM 1.0 with 100 particles varies a lot from seed to seed on these data and a default must
hold for every seed. The score is noisy, so the ``--refine`` best combinations
are scored again with ``--refine-seeds`` seeds and the least of those scores wins. The winner is
then run on the held-out robots (``--check``) with ``--refine-seeds`` seeds, next to dead
reckoning, EKF-SLAM and FastSLAM 2.0::

    python benchmarks/mrclam_tuning.py [DATASET_DIR] [--tune 2 3] [--check 1] [--seeds 3]

The chosen combination is ``conf/dataset/mrclam.yaml``'s default; docs/real_data.md gives the
tables. Takes about 15 minutes on one core.
"""

from __future__ import annotations

import argparse
import itertools
import os
import sys

import numpy as np

from hybridslam.datasets.mrclam import load_mrclam, locate_dataset
from hybridslam.errors import HybridSlamError
from hybridslam.evaluation import evaluate
from hybridslam.variants import run_variant

ODOMETRY_GRID = [(0.05, 0.10), (0.05, 0.15), (0.05, 0.20)]
OBSERVATION_GRID = [(r, b) for r in (0.3, 0.5, 0.8) for b in (0.05, 0.10, 0.15)]
SHIFT_GRID = [0.0, 0.18]
FASTSLAM1 = {"name": "fastslam1", "proposal": "fastslam1", "particles": 100}
FASTSLAM2 = {"name": "fastslam2", "proposal": "fastslam2", "particles": 100}


def episode(folder, robot, duration_s, odo, obs, shift):
    ep, _ = load_mrclam(folder, robot, 0.0, duration_s, odometry_std=odo, observation_std=obs,
                        time_shift_s=shift)
    return ep


def runs(ep, spec, seeds):
    """Robot RMSE (R,) and aligned landmark RMSE (R,) [m] over seeds 0..R-1."""
    rows = [evaluate(run_variant(ep, spec, seed), ep) for seed in range(seeds)]
    return (np.array([r["rmse_pose_m"] for r in rows]),
            np.array([r["rmse_landmarks_aligned_m"] for r in rows]))


def dead_reckoning_rmse(ep) -> float:
    return float(evaluate(run_variant(ep, {"kind": "dead_reckoning"}), ep)["rmse_pose_m"])


def score(folder, robots, duration_s, combo, seeds):
    """(mean over robots of (mean + max RMSE) / 2 / dead reckoning, "mean/max" cells)."""
    ratios, cells = [], []
    for robot in robots:
        ep = episode(folder, robot, duration_s, *combo)
        pose, _ = runs(ep, FASTSLAM1, seeds)
        ratios.append(0.5 * (pose.mean() + pose.max()) / dead_reckoning_rmse(ep))
        cells.append(f"{pose.mean():.3f}/{pose.max():.3f}")
    return float(np.mean(ratios)), cells


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dataset_dir", nargs="?", default=os.environ.get("HYBRIDSLAM_MRCLAM"))
    ap.add_argument("--tune", type=int, nargs="+", default=[2, 3])
    ap.add_argument("--check", type=int, nargs="*", default=[1])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--refine", type=int, default=5)
    ap.add_argument("--refine-seeds", type=int, default=8)
    ap.add_argument("--duration", type=float, default=300.0)
    args = ap.parse_args(argv)
    root = args.dataset_dir or os.path.join(os.path.dirname(__file__), "..", "..", "shared",
                                            "data", "mrclam")
    try:
        folder = locate_dataset(root, 6)
        print(f"tuning FastSLAM 1.0 (M=100) on robots {args.tune}, first {args.duration:.0f} s, "
              f"{args.seeds} seeds; score = mean over robots of (mean + max RMSE) / 2 / dead "
              "reckoning")
        print("odometry_std   observation_std  shift_s  score  " +
              "  ".join(f"robot{r} mean/max" for r in args.tune))
        scored = []
        for combo in itertools.product(ODOMETRY_GRID, OBSERVATION_GRID, SHIFT_GRID):
            value, cells = score(folder, args.tune, args.duration, combo, args.seeds)
            odo, obs, shift = combo
            print(f"{odo!s:14} {obs!s:16} {shift:7.2f}  {value:5.3f}  " + "  ".join(cells),
                  flush=True)
            scored.append((value, combo))
        print(f"\nthe best {args.refine} again with {args.refine_seeds} seeds:")
        best = None
        for _, combo in sorted(scored)[: args.refine]:
            value, cells = score(folder, args.tune, args.duration, combo, args.refine_seeds)
            odo, obs, shift = combo
            print(f"{odo!s:14} {obs!s:16} {shift:7.2f}  {value:5.3f}  " + "  ".join(cells),
                  flush=True)
            if best is None or value < best[0]:
                best = (value, combo)
        odo, obs, shift = best[1]
        print(f"\nchosen: odometry_std={odo}, observation_std={obs}, time_shift_s={shift}")
        print("\nrobot  seeds  dead reckoning  ekf_slam  fastslam1 mean/max (lm max)  "
              "fastslam2 mean/max (lm max)")
        for robot in [*args.tune, *args.check]:
            n = args.refine_seeds
            ep = episode(folder, robot, args.duration, odo, obs, shift)
            ekf = evaluate(run_variant(ep, {"kind": "ekf_slam"}), ep)["rmse_pose_m"]
            f1, l1 = runs(ep, FASTSLAM1, n)
            f2, l2 = runs(ep, FASTSLAM2, n)
            print(f"{robot:5d}  {n:5d}  {dead_reckoning_rmse(ep):14.3f}  {ekf:8.3f}  "
                  f"{f1.mean():.3f}/{f1.max():.3f} ({l1.max():.3f})          "
                  f"{f2.mean():.3f}/{f2.max():.3f} ({l2.max():.3f})")
    except HybridSlamError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
