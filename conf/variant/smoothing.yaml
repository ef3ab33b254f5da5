# Smoothing reference (hybridslam.baselines.smoothing, docs/baselines.md): gtsam ISAM2 then
# batch Levenberg-Marquardt over the whole episode (odometry between observation epochs,
# bearing-range factors), known association. Needs the optional extra:
#   pip install hybridslam[smoothing]
# Defaults: testbed.app.config.VARIANT_SCHEMAS (FilterConfig, the stages' Options); only
# what differs is written here.
defaults:
  - smoothing_schema
  - _self_

kind: smoothing
name: smoothing
