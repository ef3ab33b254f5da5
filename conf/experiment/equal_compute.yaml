# @package _global_
# Equal compute: FastSLAM 1.0 and 2.0 given the particle count that matches each hybrid's
# measured filter time (conf/variant/*_eq_*.yaml), on the held-out seeds 100-129, one filter
# seed. The counts were measured by
#     python benchmarks/equal_compute.py        # CPU time per control step, tuning seeds 0 1
# on this 2-core machine (docs/benchmarks.md has the table); rerun it on another machine.
# Report it together with the comparison (same episodes, the same FastSLAM 1.0 baseline):
#   hybridslam-run -m +experiment=equal_compute hydra/launcher=joblib
#   hybridslam-report multirun/comparison/DATE/TIME multirun/equal_compute/DATE/TIME
# (the comparison's FastSLAM 1.0 and hybrids are not repeated here: two runs of one variant,
# episode and filter seed are an error in the report). 8 variants x 30 seeds = 240 jobs;
# add filter_seed=0,1,2 on the command line for three filter seeds (720 jobs).
cache: true
reference: true
plots: false
progress: false
world:
  loops: 1
hydra:
  sweep:
    dir: multirun/equal_compute/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  sweeper:
    params:
      filter_seed: 0
      seed: range(100,130)
      variant: fastslam1_eq_ga,fastslam1_eq_pso,fastslam1_eq_gapso,fastslam1_eq_gapso_c,fastslam2_eq_ga,fastslam2_eq_pso,fastslam2_eq_gapso,fastslam2_eq_gapso_c
