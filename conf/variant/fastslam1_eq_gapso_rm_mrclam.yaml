# FastSLAM 1.0 at the compute of the GA/PSO-centred resample-move (ga_pso_fastslam_rm, M = 100, 134 us of
# filter CPU time per control step): M = 1054,
# measured on MRCLAM dataset 6 robot 1, the first 300 s by
# `python benchmarks/equal_compute.py --hybrids fastslam1_rm fastslam1_rm_is ga_pso_fastslam_rm --fastslams fastslam1 --counts 100 200 400 800 1600 3200 --world dataset=mrclam dataset.path=../shared/data/mrclam dataset.duration_s=300`
# (CPU time, numba kernels warmed up first; docs/benchmarks.md). resample_threshold: the
# equal-compute FastSLAM's, chosen on tuning seeds 0-29 (docs/results.md, Equal compute).
# Calibrated 2026-12-20 on the preset's own sweep (`python -m testbed.app.report.equal_compute
# SWEEP --calibrate`, commit 962a1c2): at M = 1054 this partner took 2.20 / 2.67 / 1.92x its method's
# CPU time on robots 1 / 2 / 3; the sweep's FastSLAM times put the method's at M = 422 / 327 / 417;
# the median, 417, is used (the preset then reran whole, methods beside partners).
defaults:
  - particle_filter_schema
  - _self_

name: fastslam1_eq_gapso_rm_mrclam
particles: 417
resample_threshold: 0.5
