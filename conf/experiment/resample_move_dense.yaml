# @package _global_
# The resample-move study on a dense world: `random` with 300 landmarks at 0.01 per m^2 (about
# 12 observations per epoch against the webmap's few), kinematic episodes (sim.engine=kinematic:
# the physics robot collides with a forest this dense on the random world's route), a new
# landmark layout per seed (100-119), 2 filter seeds, with the episode cache and the posterior
# reference. FastSLAM 1.0 and 2.0 at each variant's filter time were measured on this world's
# tuning seeds 0 1 (conf/variant/*_dense.yaml):
#   hybridslam-run -m +experiment=resample_move_dense hydra/launcher=joblib
#   hybridslam-report multirun/resample_move_dense/DATE/TIME
# 11 variants x 20 seeds x 2 filter seeds = 440 jobs.
cache: true
reference: true
plots: false
progress: false
defaults:
  - override /world: random
world:
  loops: 1
  n_landmarks: 300
  density: 0.01
  seed: ${seed}   # a new forest per episode seed
sim:
  engine: kinematic
hydra:
  sweep:
    dir: multirun/resample_move_dense/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  sweeper:
    params:
      filter_seed: 0,1
      seed: range(100,120)
      variant: fastslam1,fastslam2,fastslam1_rm,fastslam1_rm_is,ga_pso_fastslam_rm,fastslam1_eq_rm_dense,fastslam1_eq_rm_is_dense,fastslam1_eq_gapso_rm_dense,fastslam2_eq_rm_dense,fastslam2_eq_rm_is_dense,fastslam2_eq_gapso_rm_dense
