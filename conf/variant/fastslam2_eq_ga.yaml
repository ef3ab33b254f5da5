# FastSLAM 2.0 at the compute of GA-FastSLAM (ga_fastslam, M = 100, 153 us of
# filter CPU time per control step): M = 98, measured on physics webmap episodes (one loop,
# tuning seeds 0 and 1) by `python benchmarks/equal_compute.py` (CPU time; docs/benchmarks.md).
# resample_threshold: the FastSLAM default until +experiment=tuning has chosen it (docs/results.md).
defaults:
  - particle_filter_schema
  - _self_

name: fastslam2_eq_ga
proposal: fastslam2
particles: 98
