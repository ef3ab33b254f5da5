# UTIAS MRCLAM (docs/real_data.md, docs/datasets.md): one robot of one recorded dataset is the
# episode, instead of a simulation. `path` is required: a folder holding dataset6/ (etc.) or a
# dataset folder itself (download: http://asrl.utias.utoronto.ca/datasets/mrclam/).
#   hybridslam-run dataset=mrclam dataset.path=/data/mrclam dataset.robot=2 variant=fastslam2
name: mrclam
path: ???
dataset: 6             # datasetN folder under path (unused when path is a dataset folder)
robot: 1               # 1-5
start_s: 0.0           # [s] from the first odometry row with ground truth
duration_s: null       # [s]; null: to the end of the ground truth
hide_ids: false        # true: obs_id = -1 (needs variant.association=unknown)
# The noise the filters assume on this data (tuned for FastSLAM 1.0 with 100 particles on
# robots 2 and 3 of dataset 6, first 300 s, by benchmarks/mrclam_tuning.py; docs/real_data.md).
# The loader's own defaults (0.10, 0.25) / (0.20, 0.02) are the measured noise instead.
odometry_std: [0.05, 0.2]      # [m/s, rad/s] per ~14 ms odometry step
observation_std: [0.8, 0.15]   # [m, rad]
time_shift_s: 0.0              # [s] added to odometry times (+0.18 undoes the command's lead)
gain_correction: [1.0, 1.0]    # factors on [v, omega]
