"""Obstacles for the planner: each mapped landmark becomes a disc.

For a landmark estimate with mean ``mu`` (2,) and covariance ``P`` (2, 2)::

    r = landmark_radius + robot_radius + k * sqrt(lambda_max(P))

``sqrt(lambda_max)`` is the standard deviation along the covariance's major axis, so the disc
covers the ``k``-sigma ellipse of the centre: a filter that is overconfident (``P`` too small)
plans too close to the true cylinder. Landmarks not yet mapped are not obstacles (the space is
free until the robot sees something there). The robot is a disc of ``robot_radius`` around its
base frame (the axle midpoint), the bounding circle of its footprint (:func:`robot_radius`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Obstacles", "inflate", "robot_radius", "SeenTruthMap", "EstimateMap"]


@dataclass(frozen=True)
class Obstacles:
    """Discs: ``ids`` (N,), ``centres`` (N, 2) [m], ``radii`` (N,) [m] (already inflated)."""

    ids: np.ndarray
    centres: np.ndarray
    radii: np.ndarray

    @classmethod
    def empty(cls) -> Obstacles:
        return cls(np.zeros(0, np.int64), np.zeros((0, 2)), np.zeros(0))

    def __len__(self) -> int:
        return int(self.radii.shape[0])

    def clear_of(self, points, margin: float, floor) -> Obstacles:
        """Shrink discs that hold one of ``points`` (Q, 2), so that each point is ``margin``
        outside them, but never below ``floor`` (the bare cylinder plus what the planner must
        keep); discs still holding a point after that are dropped. A robot whose estimate sits
        inside an inflated disc must still be able to plan its way out."""
        if len(self) == 0:
            return self
        q = np.asarray(points, float).reshape(-1, 2)
        d = np.linalg.norm(q[:, None] - self.centres[None], axis=2).min(axis=0)  # (N,)
        radii = np.where(d <= self.radii + margin, np.maximum(d - margin, floor), self.radii)
        keep = d > radii
        return Obstacles(self.ids[keep], self.centres[keep], radii[keep])


def inflate(ids, means, covs, landmark_radius: float, robot_r: float, k: float) -> Obstacles:
    """Discs for landmark estimates ``means`` (N, 2), ``covs`` (N, 2, 2) or None (exact)."""
    means = np.asarray(means, float).reshape(-1, 2)
    base = float(landmark_radius) + float(robot_r)
    if covs is None or k == 0:
        sigma = np.zeros(means.shape[0])
    else:
        c = np.asarray(covs, float).reshape(-1, 2, 2)
        # largest eigenvalue of a symmetric 2x2 in closed form
        tr, det = c[:, 0, 0] + c[:, 1, 1], c[:, 0, 0] * c[:, 1, 1] - c[:, 0, 1] * c[:, 1, 0]
        lam = tr / 2 + np.sqrt(np.maximum(tr * tr / 4 - det, 0.0))
        sigma = np.sqrt(np.maximum(lam, 0.0))
    return Obstacles(np.asarray(ids, np.int64).reshape(-1), means, base + float(k) * sigma)


def robot_radius(robot) -> float:
    """Bounding circle of a :class:`testbed.sim.robot.RobotConfig` footprint about the axle
    midpoint [m]: the chassis corners and the wheels' outer edges."""
    rear = robot.chassis_rear
    front = robot.chassis_length - rear
    half_w = robot.chassis_width / 2
    chassis = max(np.hypot(rear, half_w), np.hypot(front, half_w))
    wheels = np.hypot(robot.wheel_radius, robot.track_width / 2 + robot.wheel_width / 2)
    return float(max(chassis, wheels))


class SeenTruthMap:
    """The map of a robot with a perfect mapper: the true centres of the landmarks the sensor
    has seen so far, with zero covariance (truth-steered navigation)."""

    def __init__(self, landmark_ids, landmarks):
        self._ids = np.asarray(landmark_ids, np.int64)
        self._xy = np.asarray(landmarks, float).reshape(-1, 2)
        self._seen = np.zeros(self._ids.shape[0], bool)
        self._index = {int(i): n for n, i in enumerate(self._ids)}

    def observed(self, ids) -> None:
        for i in np.asarray(ids).tolist():
            n = self._index.get(int(i))
            if n is not None:
                self._seen[n] = True

    def current(self):
        """``(ids (L,), means (L, 2), covs (L, 2, 2))`` of the seen landmarks."""
        s = self._seen
        return self._ids[s], self._xy[s], np.zeros((int(s.sum()), 2, 2))


class EstimateMap:
    """The estimator's current map: ``current_map() -> (ids (L,), means (L, 2), covs (L, 2,
    2))``, a callable over the closed-loop estimator."""

    def __init__(self, current_map):
        self._current = current_map

    def observed(self, ids) -> None:  # the estimator gets the scan itself
        pass

    def current(self):
        return self._current()
