# FastSLAM 1.0 at the compute of GA-PSO-FastSLAM (faithful) (ga_pso_fastslam, M = 100, 242 us of
# filter CPU time per control step): M = 983, measured on physics webmap episodes (one loop,
# tuning seeds 0 and 1) by `python benchmarks/equal_compute.py` (CPU time; docs/benchmarks.md).
# resample_threshold: the FastSLAM default until +experiment=tuning has chosen it (docs/results.md).
name: fastslam1_eq_gapso
proposal: fastslam1
particles: 983
resampler: systematic
resample_policy: ess
resample_threshold: 0.75
map_estimate: weighted
association: known
odometry_cov_scale: 1.0
observation_cov_scale: 1.0
stages: []
