# FastSLAM 2.0 at the compute of GA-FastSLAM (ga_fastslam, M = 100, 334 us of
# filter CPU time per control step): M = 268, measured on physics webmap episodes (one loop,
# tuning seeds 0 and 1) on 2026-12-20 by `python benchmarks/equal_compute.py --rounds 2
# --counts 50 100 200 400 800 1600 3200` (CPU time, one numba thread, kernels warmed up first;
# docs/benchmarks.md).
# resample_threshold: chosen on tuning seeds 0-29 (+experiment=tuning with variant=fastslam2, docs/results.md).
defaults:
  - particle_filter_schema
  - _self_

name: fastslam2_eq_ga
proposal: fastslam2
particles: 268
resample_threshold: 0.5
