"""The resample-move variants on MRCLAM dataset 6, robots 1-3, first 300 s (issue 11, a first
look): against FastSLAM 1.0 at 100 particles and at the equal-time particle count measured on
the particle counts ``--equal-particles`` (the filter-time ratio of the variants on these data
differs from the webmap's: measure it in the table's last column), EKF-SLAM and the
smoothing optimum (gtsam, if installed). The filters assume the tuned noise of
``conf/dataset/mrclam.yaml``. Prints a markdown table (robot RMSE without alignment, landmark
RMSE after one rigid alignment, median pose NEES, filter time), progress on stderr::

    python benchmarks/study_resample_move_mrclam.py /work/shared/data/mrclam --seeds 4 \
        --equal-particles 300,400,1390
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path

import numpy as np

from hybridslam.evaluation import evaluate
from hybridslam.variants import run_variant
from testbed.app.config import dataset_config, variant_spec  # noqa: E402
from testbed.app.sources import (
    episode_from_dataset,
)

ROOT = Path(__file__).resolve().parents[1]


def conf_variant(name):
    return variant_spec(name)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dataset_dir", nargs="?", default=str(ROOT.parent / "shared" / "data" /
                                                          "mrclam"))
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--robots", default="1,2,3")
    ap.add_argument("--equal-particles", default="300,400,1390")
    args = ap.parse_args()
    variants = [("ekf_slam", {"kind": "ekf_slam"}),
                ("smoothing", {"kind": "smoothing"}),
                ("fastslam1", conf_variant("fastslam1")),
                *[(f"fastslam1 M={m}", {**conf_variant("fastslam1"), "particles": int(m)})
                  for m in args.equal_particles.split(",")],
                ("fastslam1_rm", conf_variant("fastslam1_rm")),
                ("ga_pso_fastslam_rm", conf_variant("ga_pso_fastslam_rm"))]
    print("| robot | variant | runs | robot RMSE [m] mean / max | landmark RMSE aligned [m] | "
          "median NEES | filter time [s] |")
    print("|---|---|---|---|---|---|---|")
    for robot in [int(r) for r in args.robots.split(",")]:
        cfg = dataset_config("mrclam")
        cfg.update(path=args.dataset_dir, robot=robot, duration_s=300.0)
        ep = episode_from_dataset(cfg)
        for name, spec in variants:
            if spec.get("kind") == "smoothing" and importlib.util.find_spec("gtsam") is None:
                continue
            n = args.seeds if spec.get("kind") is None else 1
            runs = [run_variant(ep, spec, seed) for seed in range(n)]
            ms = [evaluate(r, ep) for r in runs]
            pose = np.array([m["rmse_pose_m"] for m in ms])
            lm = np.mean([m["rmse_landmarks_aligned_m"] for m in ms])
            nees = np.median([m["nees_pose_median"] or np.nan for m in ms])
            t = np.mean([r.filter_wall_s for r in runs])
            print(f"| {robot} | {name} | {n} | {pose.mean():.2f} / {pose.max():.2f} | {lm:.2f} | "
                  f"{nees:.1f} | {t:.2f} |", flush=True)
            print(f"robot {robot} {name} done", file=sys.stderr, flush=True)


if __name__ == "__main__":
    main()
