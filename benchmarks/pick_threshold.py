#!/usr/bin/env python
"""Pick FastSLAM 1.0's and 2.0's resampling threshold from a tuning sweep (seeds 0-29): the
threshold with the lowest mean pose RMSE over the sweep's runs; prints the table, then the
choice as JSON (for conf/variant/fastslam*_eq_*.yaml).

    hybridslam-run -m +experiment=tuning 'variant=fastslam1,fastslam2' reference=false \
        hydra/launcher=joblib
    python benchmarks/pick_threshold.py multirun/tuning/DATE/TIME
"""

import collections
import json
import statistics as st
import sys
from pathlib import Path


def threshold(run_dir: Path) -> float:
    overrides = (run_dir / ".hydra" / "overrides.yaml").read_text().splitlines()
    return float(next(o for o in overrides if "resample_threshold" in o).split("=")[1])


def main(sweep: str) -> None:
    runs = collections.defaultdict(list)
    for f in sorted(Path(sweep).glob("*/metrics.json")):
        m = json.loads(f.read_text())
        runs[(m["variant"], threshold(f.parent))].append(m)
    best = {}
    print("| variant | threshold | runs | mean pose RMSE [m] | mean landmark RMSE [m] "
          "| median of median pose NEES | resamples |")
    print("|---|---|---|---|---|---|---|")
    for (v, t), ms in sorted(runs.items()):
        r = st.mean(m["rmse_pose_m"] for m in ms)
        lm = st.mean(m["rmse_landmarks_m"] for m in ms)
        nees = st.median(m["nees_pose_median"] for m in ms)
        resamples = st.mean(m["resamples"] for m in ms)
        print(f"| {v} | {t} | {len(ms)} | {r:.3f} | {lm:.3f} | {nees:.1f} | {resamples:.0f} |")
        if v not in best or r < best[v][1]:
            best[v] = (t, r)
    print(json.dumps({v: b[0] for v, b in best.items()}))


if __name__ == "__main__":
    main(sys.argv[1])
