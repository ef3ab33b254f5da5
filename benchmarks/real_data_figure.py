"""The README's real-data figure: MRCLAM dataset 6, robot 1, the first 300 s.

Left: the Vicon truth (path and the 15 landmarks), dead reckoning, EKF-SLAM, FastSLAM 1.0
(M = 100, known association) and FastSLAM 2.0 with unknown association (its map as crosses),
each map and path as estimated (no alignment), seed 0. Right: the position error over time.
The noise the filters assume is ``conf/dataset/mrclam.yaml``'s (FastSLAM 2.0 with unknown
association assumes the tighter observation noise of docs/real_data.md). It also prints the
table of docs/real_data.md: per variant the mean and max over ``--seeds`` seeds::

    python benchmarks/real_data_figure.py [DATASET_DIR] [--out docs/figures/mrclam_map.png]

Takes about a minute.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hybridslam.errors import HybridSlamError  # noqa: E402
from hybridslam.evaluation import evaluate  # noqa: E402
from hybridslam.variants import run_variant  # noqa: E402
from testbed.app.config import dataset_config  # noqa: E402
from testbed.app.sources import episode_from_dataset  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
# unknown association needs the sensor's own precision to tell landmarks 0.2 m apart
UNKNOWN_OBSERVATION_STD = [0.3, 0.03]  # [m, rad]
VARIANTS = [
    ("dead reckoning", {"kind": "dead_reckoning"}, "tab:gray", False, True),
    ("EKF-SLAM", {"kind": "ekf_slam"}, "tab:green", False, True),
    ("smoothing (gtsam)", {"kind": "smoothing"}, "tab:purple", False, False),
    ("FastSLAM 1.0, M=100", {"proposal": "fastslam1", "particles": 100}, "tab:blue", False, True),
    ("FastSLAM 2.0, M=100", {"proposal": "fastslam2", "particles": 100}, "tab:cyan", False,
     False),
    ("FastSLAM 2.0, M=100, unknown assoc.",
     {"proposal": "fastslam2", "particles": 100, "association": "unknown",
      "observation_cov": UNKNOWN_OBSERVATION_STD}, "tab:red", True, True),
]
# the last flag: drawn in the figure


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dataset_dir", nargs="?", default=os.environ.get(
        "HYBRIDSLAM_MRCLAM", str(REPO.parent / "shared" / "data" / "mrclam")))
    ap.add_argument("--out", default=str(REPO / "docs" / "figures" / "mrclam_map.png"))
    ap.add_argument("--seeds", type=int, default=4)
    args = ap.parse_args(argv)
    cfg = dataset_config("mrclam")
    cfg.update(path=args.dataset_dir, robot=1, duration_s=300.0)
    try:
        known = episode_from_dataset(cfg)
        hidden = episode_from_dataset({**cfg, "hide_ids": True})
    except HybridSlamError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    fig, (ax, ax_err) = plt.subplots(1, 2, figsize=(13, 5.5),
                                     gridspec_kw={"width_ratios": [1.3, 1]})
    truth = known.truth_pose
    ax.plot(truth[:, 0], truth[:, 1], color="black", lw=2.0, label="truth (Vicon)")
    ax.scatter(known.landmarks[:, 0], known.landmarks[:, 1], s=60, facecolors="none",
               edgecolors="black", label="true landmarks")
    t = known.control_t
    print(f"{'variant':38} {'runs':>4}  {'rmse pose mean/max':>18}  {'lm aligned mean/max':>19}"
          f"  {'mapped':>6}  {'nees pose median':>16}")
    for name, spec, color, unknown, drawn in VARIANTS:
        if spec.get("kind") == "smoothing" and importlib.util.find_spec("gtsam") is None:
            continue
        ep = hidden if unknown else known
        stochastic = spec.get("kind") is None
        runs = [run_variant(ep, spec, seed) for seed in range(args.seeds if stochastic else 1)]
        ms = [evaluate(r, ep) for r in runs]
        pose = np.array([m["rmse_pose_m"] for m in ms])
        lm = np.array([m["rmse_landmarks_aligned_m"] for m in ms])
        nees = np.median([m["nees_pose_median"] or np.nan for m in ms])
        print(f"{name:38} {len(ms):4d}  {pose.mean():8.3f} / {pose.max():7.3f}  "
              f"{lm.mean():8.3f} / {lm.max():8.3f}  {ms[0]['landmarks_mapped']:6d}  "
              f"{nees:16.2f}")
        if not drawn:
            continue
        result, m = runs[0], ms[0]
        p = result.pose_mean
        ax.plot(p[:, 0], p[:, 1], color=color, lw=1.0, label=name)
        ax.scatter(result.landmark_mean[:, 0], result.landmark_mean[:, 1], s=22, color=color,
                   marker="x" if unknown else "+")
        err = np.hypot(*(p[:, :2] - truth[:, :2]).T)
        ax_err.plot(t, err, color=color, lw=1.0,
                    label=f"{name} (RMSE {m['rmse_pose_m']:.2f} m)")
    seen = np.zeros(known.n_steps, dtype=bool)
    seen[known.obs_step] = True
    ax_err.fill_between(t, 0, 0.05, where=seen, color="tab:orange", step="post",
                        label="landmark sighted", alpha=0.8)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("MRCLAM dataset 6, robot 1, first 300 s")
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.0, 0.5))
    ax_err.set_xlabel("time [s]")
    ax_err.set_ylabel("position error [m]")
    ax_err.set_title("position error (no alignment)")
    ax_err.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
