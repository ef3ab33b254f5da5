"""Estimators that are not particle filters, run as variants (``kind: NAME``).

Importing this package registers their runners in
:data:`hybridslam.variants.BASELINE_RUNNERS`; :func:`hybridslam.variants.run_variant` does so
on demand. Each runner is ``runner(episode, spec, seed) -> RunResult``; ``docs/baselines.md``
describes them.

=================  =====================================================================
kind               estimator
=================  =====================================================================
``dead_reckoning`` integrated odometry, linearised covariance, landmarks from first sightings
``ekf_slam``       full-covariance EKF-SLAM, known or nearest-neighbour association
``smoothing``      batch Levenberg-Marquardt over the whole episode (needs ``gtsam``)
=================  =====================================================================
"""

from ..variants import BASELINE_RUNNERS
from .dead_reckoning import run_dead_reckoning
from .ekf_slam import run_ekf_slam
from .smoothing import run_smoothing

BASELINE_RUNNERS.update(
    {
        "dead_reckoning": run_dead_reckoning,
        "ekf_slam": run_ekf_slam,
        "smoothing": run_smoothing,
    }
)

__all__ = ["run_dead_reckoning", "run_ekf_slam", "run_smoothing"]
