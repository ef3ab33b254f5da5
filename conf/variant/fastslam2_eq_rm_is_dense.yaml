# FastSLAM 2.0 at the compute of the importance-weighted fixed-lag blocks (fastslam1_rm_is, M = 100) on the dense random
# world of +experiment=resample_move_dense: M = 449.
# First measured on kinematic episodes of that world (tuning seeds 0 and 1; the method 1509 us of
# filter CPU time per control step on a 2.0 GHz Xeon VM) as M = 556 by
# `python benchmarks/equal_compute.py --hybrids fastslam1_rm fastslam1_rm_is ga_pso_fastslam_rm --fastslams fastslam1 fastslam2 --counts 200 400 800 1600 3200 6400 --world sim.engine=kinematic world=random world.n_landmarks=300 world.density=0.01 'world.seed=${seed}'`
# (CPU time, one numba thread, kernels warmed up first; docs/benchmarks.md). In the sweep itself
# M = 556 took 1659 us per step against the method's 1410 (means of 40 runs side by side),
# so M was scaled by (1410/1659)^(1/0.765) (FastSLAM 2.0's log-log slope between M = 400
# and 800 there) to give it no more than the method's time: timing only, no accuracy was used.
# resample_threshold: the equal-compute FastSLAM's, chosen on tuning seeds 0-29 (docs/results.md).
defaults:
  - particle_filter_schema
  - _self_

name: fastslam2_eq_rm_is_dense
proposal: fastslam2
particles: 449
resample_threshold: 0.5
