# FastSLAM 2.0 at the compute of the GA/PSO-centred resample-move (ga_pso_fastslam_rm, M = 100, 4629 us of
# filter CPU time per control step on this measurement's machine, a 2.0 GHz Xeon VM): M = 1908,
# measured on kinematic episodes of the dense random world of +experiment=resample_move_dense (tuning seeds 0 and 1) by
# `python benchmarks/equal_compute.py --hybrids fastslam1_rm fastslam1_rm_is ga_pso_fastslam_rm --fastslams fastslam1 fastslam2 --counts 200 400 800 1600 3200 6400 --world sim.engine=kinematic world=random world.n_landmarks=300 world.density=0.01 'world.seed=${seed}'`
# (CPU time, one numba thread, kernels warmed up first; docs/benchmarks.md). resample_threshold:
# the equal-compute FastSLAM's, chosen on tuning seeds 0-29 (docs/results.md, Equal compute).
defaults:
  - particle_filter_schema
  - _self_

name: fastslam2_eq_gapso_rm_dense
proposal: fastslam2
particles: 1908
resample_threshold: 0.5
