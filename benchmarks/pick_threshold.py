#!/usr/bin/env python
"""Pick FastSLAM 1.0's and 2.0's resampling threshold from a tuning sweep (seeds 0-29): the
threshold with the lowest mean pose RMSE over the sweep's runs; prints the table, then the
choice as JSON (for conf/variant/fastslam*_eq_*.yaml).

    hybridslam-run -m +experiment=tuning 'variant=fastslam1,fastslam2' reference=false \
        hydra/launcher=joblib
    python benchmarks/pick_threshold.py multirun/tuning/DATE/TIME
"""
import glob, json, sys, collections, statistics as st
runs = collections.defaultdict(list)
for f in glob.glob(sys.argv[1] + "/*/metrics.json"):
    m = json.load(open(f))
    ov = open(f.replace("metrics.json", ".hydra/overrides.yaml")).read()
    thr = [l.split("=")[1] for l in ov.splitlines() if "resample_threshold" in l][0]
    runs[(m["variant"], float(thr))].append(m)
best = {}
print("| variant | threshold | runs | mean pose RMSE [m] | mean landmark RMSE [m] | median of median pose NEES | resamples |")
print("|---|---|---|---|---|---|---|")
for (v, t), ms in sorted(runs.items()):
    r = st.mean(m["rmse_pose_m"] for m in ms)
    print(f"| {v} | {t} | {len(ms)} | {r:.3f} | {st.mean(m['rmse_landmarks_m'] for m in ms):.3f} | "
          f"{st.median(m['nees_pose_median'] for m in ms):.1f} | {st.mean(m['resamples'] for m in ms):.0f} |")
    if v not in best or r < best[v][1]:
        best[v] = (t, r)
print(json.dumps({v: b[0] for v, b in best.items()}))
