# @package _global_
# Tuning: the comparison on the tuning seeds 0-29 (never the held-out 100-129), plus FastSLAM
# 1.0 / 2.0 at equal compute (conf/variant/*_eq_*.yaml) over their resampling threshold, one
# filter seed. Constants are chosen here; the comparison and equal_compute presets then run
# on the held-out seeds.
#   hybridslam-run -m +experiment=tuning hydra/launcher=joblib
#   hybridslam-report multirun/tuning/DATE/TIME
# Labels carry the threshold (e.g. "fastslam1_eq_ga resample_threshold=0.5"); the soft
# variants' rows at threshold 0.75 are the comparison's on tuning seeds. 14 variants x 3
# thresholds x 30 seeds = 1260 jobs.
cache: true
reference: true
plots: false
progress: false
world:
  loops: 1
hydra:
  sweep:
    dir: multirun/tuning/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  sweeper:
    params:
      seed: range(0,30)
      variant.resample_threshold: 0.3,0.5,0.75
      variant: fastslam1,fastslam2,ga_fastslam,pso_fastslam,ga_pso_fastslam,ga_pso_fastslam_c,fastslam1_eq_ga,fastslam1_eq_pso,fastslam1_eq_gapso,fastslam1_eq_gapso_c,fastslam2_eq_ga,fastslam2_eq_pso,fastslam2_eq_gapso,fastslam2_eq_gapso_c
