# FastSLAM 1.0 at the compute of GA-PSO-FastSLAM (corrected) (ga_pso_fastslam_c, M = 100, 342 us of
# filter CPU time per control step): M = 1332, measured on physics webmap episodes (one loop,
# tuning seeds 0 and 1) by `python benchmarks/equal_compute.py` (CPU time; docs/benchmarks.md).
# resample_threshold: the FastSLAM default until +experiment=tuning has chosen it (docs/results.md).
defaults:
  - particle_filter_schema
  - _self_

name: fastslam1_eq_gapso_c
particles: 1332
