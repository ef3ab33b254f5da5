"""The estimator interface of :func:`testbed.sim.simulate.simulate` (closed loop), and its
adapter around the library's online estimators (:func:`hybridslam.estimators.online_estimator`:
the particle filters, EKF-SLAM and dead reckoning).

Every control step the simulator calls ``predict(odometry_row, dt)``; after a scan that saw
something, ``update(obs_range, obs_bearing, obs_id)``; when ``sim.steer_by == "estimate"``,
``pose_estimate()`` gives the pose the controller steers by. ``start(pose)``, if the estimator
has it, is called once with the settled pose before step 0.
"""

from __future__ import annotations

import dataclasses
from typing import Protocol, runtime_checkable

import numpy as np

from hybridslam.estimators import online_estimator

__all__ = ["Estimator", "ClosedLoopEstimator"]


@runtime_checkable
class Estimator(Protocol):
    """What :func:`~testbed.sim.simulate.simulate` needs of a closed-loop estimator."""

    def predict(self, odometry_row: np.ndarray, dt: float) -> None:
        """odometry_row : (2,) ``[v, omega]`` [m/s, rad/s] of this step; dt : [s]."""

    def update(self, obs_range: np.ndarray, obs_bearing: np.ndarray,
               obs_id: np.ndarray) -> None:
        """The scan after the latest step: (J,) [m], (J,) [rad], (J,) ids (-1 unknown)."""

    def pose_estimate(self) -> np.ndarray:
        """(3,) ``[x, y, theta]`` [m, m, rad]."""


class ClosedLoopEstimator:
    """An :class:`Estimator` around an online estimator of the library (an
    :class:`~hybridslam.runner.OnlineRun`, or an online EKF-SLAM or dead reckoning).

    The filter starts at ``initial_pose``; if the simulator calls ``start(pose)`` with the
    settled pose before step 0, it starts there instead, so that a replay of the episode (which
    starts at ``episode.initial_pose``) reproduces the closed-loop numbers exactly.

    Parameters
    ----------
    config : a :class:`hybridslam.config.FilterConfig`, or a baseline's variant mapping
        (``kind: ekf_slam`` or ``dead_reckoning``)
    initial_pose : (3,) [m, m, rad]
    odometry_cov, observation_cov : (2, 2) what the estimator assumes (a particle filter's after
        the variant's scales; a baseline applies its variant's keys itself)
    seed : the filter's seed
    """

    def __init__(self, config, initial_pose, odometry_cov, observation_cov, seed: int,
                 collect=()):
        # collect: extra collectors of the filter (hybridslam.collect), e.g. snapshots
        self._args = (config, odometry_cov, observation_cov, int(seed))
        self._collect = list(collect)
        self._initial_pose = np.asarray(initial_pose, dtype=float)
        self.online = None  # the online estimator, from start()
        self.step = -1

    @property
    def initial_pose(self) -> np.ndarray:
        """(3,) the pose the filter started from [m, m, rad]."""
        return self._initial_pose.copy()

    def start(self, initial_pose) -> None:
        config, odo, obs, seed = self._args
        self._initial_pose = np.asarray(initial_pose, dtype=float)
        self.online = online_estimator(config, self._initial_pose, odo, obs, seed,
                                       collect=self._collect)
        self.step = -1

    def predict(self, odometry_row, dt) -> None:
        if self.online is None:
            self.start(self._initial_pose)
        self.step += 1
        self.online.advance(np.asarray(odometry_row, float)[None], np.asarray([dt], float))

    def update(self, obs_range, obs_bearing, obs_id) -> None:
        z = np.column_stack([np.asarray(obs_range, float), np.asarray(obs_bearing, float)])
        self.online.observe(self.step, z, np.asarray(obs_id, dtype=np.int64))

    def pose_estimate(self) -> np.ndarray:
        if self.online is None or self.step < 0:
            return self._initial_pose.copy()
        return self.online.pose_estimate()

    def finish(self, total_wall_s: float, obs_true_id=None):
        """The run's :class:`~hybridslam.result.RunResult`; ``obs_true_id`` (J,) of every
        observation passed to ``update`` lets an unknown-association filter score its
        association."""
        if self.online is None:
            self.start(self._initial_pose)
        out = self.online.finish(total_wall_s, obs_true_id=obs_true_id)
        if out.seed != self._args[3]:  # a baseline's result carries the run's seed too
            out = dataclasses.replace(out, seed=self._args[3])
        return out
