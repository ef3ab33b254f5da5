# @package _global_
# The resample-move study on real data: MRCLAM dataset 6, robots 1-3, the first 300 s (the
# window the noise of conf/dataset/mrclam.yaml was tuned on), 4 filter seeds. The target is the
# smoothing optimum's robot RMSE (variant smoothing, gtsam: the [smoothing] extra); there is no
# posterior reference on real data (docs/metrics.md). FastSLAM 1.0 at each variant's filter time
# was measured on robot 1 (conf/variant/*_mrclam.yaml). The dataset's folder is required:
#   hybridslam-run -m +experiment=resample_move_mrclam dataset.path=../shared/data/mrclam \
#       hydra/launcher=joblib
#   hybridslam-report multirun/resample_move_mrclam/DATE/TIME
# 9 variants x 3 robots x 4 filter seeds = 108 jobs (EKF-SLAM and smoothing are deterministic:
# their filter seeds repeat one number).
reference: false
plots: false
progress: false
defaults:
  - override /dataset: mrclam
dataset:
  dataset: 6
  duration_s: 300.0
hydra:
  sweep:
    dir: multirun/resample_move_mrclam/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  sweeper:
    params:
      filter_seed: 0,1,2,3
      dataset.robot: 1,2,3
      variant: ekf_slam,smoothing,fastslam1,fastslam1_rm,fastslam1_rm_is,ga_pso_fastslam_rm,fastslam1_eq_rm_mrclam,fastslam1_eq_rm_is_mrclam,fastslam1_eq_gapso_rm_mrclam
