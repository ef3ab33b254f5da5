# FastSLAM 2.0 at the compute of the fixed-lag resample-move control (fastslam1_rm, M = 100) on the dense random
# world of +experiment=resample_move_dense: M = 408.
# First measured on kinematic episodes of that world (tuning seeds 0 and 1; the method 1542 us of
# filter CPU time per control step on a 2.0 GHz Xeon VM) as M = 573 by
# `python benchmarks/equal_compute.py --hybrids fastslam1_rm fastslam1_rm_is ga_pso_fastslam_rm --fastslams fastslam1 fastslam2 --counts 200 400 800 1600 3200 6400 --world sim.engine=kinematic world=random world.n_landmarks=300 world.density=0.01 'world.seed=${seed}'`
# (CPU time, one numba thread, kernels warmed up first; docs/benchmarks.md). In the sweep itself
# M = 573 took 1597 us per step against the method's 1231 (means of 40 runs side by side),
# so M was scaled by (1231/1597)^(1/0.765) (FastSLAM 2.0's log-log slope between M = 400
# and 800 there) to give it no more than the method's time: timing only, no accuracy was used.
# resample_threshold: the equal-compute FastSLAM's, chosen on tuning seeds 0-29 (docs/results.md).
defaults:
  - particle_filter_schema
  - _self_

name: fastslam2_eq_rm_dense
proposal: fastslam2
particles: 408
resample_threshold: 0.5
