# @package _global_
# Issue 11's decisive test: the fixed-lag resample-move variants (fastslam1_rm, its
# importance-weighted form fastslam1_rm_is, and the GA/PSO-centred ga_pso_fastslam_rm) against
# FastSLAM 1.0 and 2.0 given each one's filter time (conf/variant/fastslam{1,2}_eq_{rm,rm_is,
# gapso_rm}.yaml, measured by benchmarks/equal_compute.py on tuning seeds 0 1), on the held-out
# physics episodes of the comparison (webmap, one loop, seeds 100-129, 3 filter seeds), with
# the episode cache and the posterior reference. FastSLAM 1.0 / 2.0 at 100 particles come from
# the comparison's sweep (same episodes and filter seeds); report the two together:
#   hybridslam-run -m +experiment=resample_move hydra/launcher=joblib
#   hybridslam-report multirun/comparison/DATE/TIME multirun/resample_move/DATE/TIME
# 9 variants x 30 seeds x 3 filter seeds = 810 jobs.
cache: true
reference: true
plots: false
progress: false
world:
  loops: 1
hydra:
  sweep:
    dir: multirun/resample_move/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  sweeper:
    params:
      filter_seed: 0,1,2
      seed: range(100,130)
      variant: fastslam1_rm,fastslam1_rm_is,ga_pso_fastslam_rm,fastslam1_eq_rm,fastslam1_eq_rm_is,fastslam1_eq_gapso_rm,fastslam2_eq_rm,fastslam2_eq_rm_is,fastslam2_eq_gapso_rm
