# Smoothing reference (hybridslam.baselines.smoothing, docs/baselines.md): gtsam ISAM2 then
# batch Levenberg-Marquardt over the whole episode (odometry between observation epochs,
# bearing-range factors), known association. Needs the optional extra:
#   pip install hybridslam[smoothing]
kind: smoothing
name: smoothing
solver: incremental           # incremental (ISAM2, then LM) | batch (LM from dead reckoning)
max_iterations: 100           # of Levenberg-Marquardt
covariances: marginals        # marginals (gtsam Marginals) | none (NaN, NEES undefined)
odometry_cov_scale: 1.0
observation_cov_scale: 1.0
