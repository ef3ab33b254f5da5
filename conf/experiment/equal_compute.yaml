# @package _global_
# Equal compute: the four GA/PSO hybrids (M = 100) against FastSLAM 1.0 and 2.0 given the
# particle count that matches each hybrid's measured filter time (conf/variant/*_eq_*.yaml), on
# the held-out seeds 100-129, one filter seed, with FastSLAM 1.0 / 2.0 at M = 100 beside them.
# Every method and its partners run in this one sweep, the variants of each episode side by side
# (`variant` varies fastest): CPU time on a shared machine drifts by the hour, so equal compute
# is judged within one sweep (docs/benchmarks.md, "Calibrating on a sweep's own times").
# The counts were measured by
#     python benchmarks/equal_compute.py        # CPU time per control step, tuning seeds 0 1
# on this 2-core machine (docs/benchmarks.md has the table); rerun it on another machine, or
# calibrate them on a finished sweep's own times (--calibrate below):
#   hybridslam-run -m +experiment=equal_compute hydra/launcher=joblib
#   python -m testbed.app.report.equal_compute multirun/equal_compute/DATE/TIME [--calibrate]
#   hybridslam-report multirun/equal_compute/DATE/TIME --baseline ga_fastslam
# (not together with the comparison's sweep: it holds the same variants, episodes and filter
# seed, and two runs of one are an error in the report). 14 variants x 30 seeds = 420 jobs;
# add filter_seed=0,1,2 on the command line for three filter seeds (1260 jobs).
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
      variant: fastslam1,fastslam2,ga_fastslam,pso_fastslam,ga_pso_fastslam,ga_pso_fastslam_c,fastslam1_eq_ga,fastslam1_eq_pso,fastslam1_eq_gapso,fastslam1_eq_gapso_c,fastslam2_eq_ga,fastslam2_eq_pso,fastslam2_eq_gapso,fastslam2_eq_gapso_c
