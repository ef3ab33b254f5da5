# Victoria Park (gtsam's victoria_park.txt; docs/real_data.md): odometry increments and tree
# sightings with known ids, no ground truth. The keys are hybridslam.datasets.VictoriaParkOptions:
# `path` (default null) finds the file in the installed gtsam wheel (pip install
# hybridslam[smoothing]).
#   hybridslam-run dataset=victoria_park variant=ekf_slam
defaults:
  - victoria_park_schema
  - _self_
