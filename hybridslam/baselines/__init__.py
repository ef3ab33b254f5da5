"""Estimators that are not particle filters, run as variants (``kind: NAME``).

Each runner is ``runner(episode, spec, seed) -> RunResult``;
:data:`hybridslam.estimators.ESTIMATORS` maps the kinds to them and ``docs/baselines.md``
describes them.

=================  =====================================================================
kind               estimator
=================  =====================================================================
``dead_reckoning`` integrated odometry, linearised covariance, landmarks from first sightings
``ekf_slam``       full-covariance EKF-SLAM, known or nearest-neighbour association
``smoothing``      batch Levenberg-Marquardt over the whole episode (needs ``gtsam``)
=================  =====================================================================
"""

from .dead_reckoning import run_dead_reckoning
from .ekf_slam import run_ekf_slam
from .smoothing import run_smoothing

__all__ = ["run_dead_reckoning", "run_ekf_slam", "run_smoothing"]
