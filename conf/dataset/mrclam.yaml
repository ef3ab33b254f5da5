# UTIAS MRCLAM (docs/real_data.md, docs/datasets.md): one robot of one recorded dataset is the
# episode, instead of a simulation. The keys are hybridslam.datasets.MrclamOptions (dataset 6,
# robot 1, the whole ground-truth span by default; docs/app.md lists them all). `path` is
# required: a folder holding dataset6/ (etc.) or a dataset folder itself
# (download: http://asrl.utias.utoronto.ca/datasets/mrclam/).
#   hybridslam-run dataset=mrclam dataset.path=/data/mrclam dataset.robot=2 variant=fastslam2
defaults:
  - mrclam_schema
  - _self_

path: ???
# The noise the filters assume on this data (tuned for FastSLAM 1.0 with 100 particles on
# robots 2 and 3 of dataset 6, first 300 s, by benchmarks/mrclam_tuning.py; docs/real_data.md).
# The loader's own defaults (0.10, 0.25) / (0.20, 0.02) are the measured noise instead.
odometry_std: [0.05, 0.2]      # [m/s, rad/s] per ~14 ms odometry step
observation_std: [0.8, 0.15]   # [m, rad]
