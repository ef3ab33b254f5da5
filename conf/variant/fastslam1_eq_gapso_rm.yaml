# FastSLAM 1.0 at the compute of the GA/PSO-centred resample-move (ga_pso_fastslam_rm, M = 100, 444 us of
# filter CPU time per control step): M = 2661,
# measured on physics webmap episodes (one loop, tuning seeds 0 and 1) by
# `python benchmarks/equal_compute.py --hybrids fastslam1_rm fastslam1_rm_is ga_pso_fastslam_rm --counts 100 200 400 800 1600 3200`
# (CPU time, numba kernels warmed up first; docs/benchmarks.md). resample_threshold: the
# equal-compute FastSLAM's, chosen on tuning seeds 0-29 (docs/results.md, Equal compute).
defaults:
  - particle_filter_schema
  - _self_

name: fastslam1_eq_gapso_rm
particles: 2661
resample_threshold: 0.5
