"""Pure pursuit over a planned polyline (Coulter 1992), for a differential drive.

Each control step, from the steering pose ``(x, y, theta)`` (truth or the estimate):

1. ``s`` = arc length of the closest point of the path, never behind the previous ``s``
   (the robot does not drive back to a point it already passed);
2. the look-ahead point is the point at arc length ``s + lookahead`` (the path's end at most);
3. ``alpha = wrap(atan2(q - p) - theta)``; curvature ``kappa = 2 sin(alpha) / |q - p|``;
4. ``v* = min(speed, max_turn_rate / |kappa|)``, ``omega* = v* kappa``; if ``|alpha| > pi/2``
   the robot turns on the spot (``v* = 0``, ``omega* = +-max_turn_rate``);
5. ``[v, omega]`` move towards ``[v*, omega*]`` by at most ``[max_accel, max_turn_accel] dt``
   (the limits of :class:`testbed.sim.controller.ControllerConfig`).
"""

from __future__ import annotations

import math

import numpy as np

from hybridslam.angles import wrap_angle

__all__ = ["PurePursuit"]


class PurePursuit:
    """Follows ``set_path`` polylines (P, 2) [m]; see the module docstring.

    Parameters
    ----------
    speed : [m/s]; lookahead : [m]; controller : ControllerConfig (turn rate and accelerations)
    dt : control period [s]
    """

    def __init__(self, speed: float, lookahead: float, controller, dt: float):
        self.speed, self.lookahead = float(speed), float(lookahead)
        self.ctrl, self.dt = controller, float(dt)
        self.command_ = np.zeros(2)
        self.set_path(np.zeros((0, 2)))

    def set_path(self, path) -> None:
        self.path = np.asarray(path, float).reshape(-1, 2)
        seg = np.hypot(*np.diff(self.path, axis=0).T) if self.path.shape[0] > 1 else np.zeros(0)
        self._cum = np.concatenate([[0.0], np.cumsum(seg)])
        self.s = 0.0

    @property
    def length(self) -> float:
        return float(self._cum[-1]) if self._cum.size else 0.0

    def point_at(self, s: float) -> np.ndarray:
        """The path's point at arc length ``s`` (clamped) (2,)."""
        if self.path.shape[0] == 1:
            return self.path[0].copy()
        s = min(max(s, 0.0), self.length)
        i = int(np.clip(np.searchsorted(self._cum, s, side="right") - 1, 0, len(self._cum) - 2))
        seg = self._cum[i + 1] - self._cum[i]
        t = 0.0 if seg <= 0 else (s - self._cum[i]) / seg
        return self.path[i] + t * (self.path[i + 1] - self.path[i])

    def project(self, p) -> tuple[float, float]:
        """``(s, d)``: arc length of the closest path point not behind ``self.s``, and the
        distance to it [m]."""
        if self.path.shape[0] < 2:
            return 0.0, float(np.hypot(*(self.path[0] - p))) if self.path.size else math.inf
        a, b = self.path[:-1], self.path[1:]
        ab = b - a
        denom = np.maximum(np.sum(ab * ab, axis=1), 1e-18)
        seg = np.sqrt(denom)
        # never behind the progress made: on the segment that holds ``self.s`` the closest
        # point is sought from ``self.s`` on (excluding the whole segment instead, as once,
        # made a robot a hair behind its progress point look metres off the path)
        t_min = np.clip((self.s - self._cum[:-1]) / seg, 0.0, 1.0)
        t = np.clip(np.sum((p - a) * ab, axis=1) / denom, t_min, 1.0)
        s = self._cum[:-1] + t * seg
        d = np.hypot(*(a + t[:, None] * ab - p).T)
        d = np.where(self._cum[1:] >= self.s - 1e-9, d, np.inf)  # segments passed already
        i = int(np.argmin(d))
        return max(float(s[i]), self.s), float(d[i])

    def remaining(self) -> np.ndarray:
        """The path ahead of the progress point (R, 2)."""
        if self.path.shape[0] < 2:
            return self.path.copy()
        i = int(np.searchsorted(self._cum, self.s, side="right"))
        return np.vstack([self.point_at(self.s), self.path[i:]])

    def command(self, pose) -> np.ndarray:
        """``[v, omega]`` (2,) [m/s, rad/s] for the next step."""
        cfg = self.ctrl
        pose = np.asarray(pose, float)
        wanted = np.zeros(2)
        if self.path.shape[0] >= 1:
            self.s, _ = self.project(pose[:2])
            q = self.point_at(self.s + self.lookahead)
            d = q - pose[:2]
            dist = float(np.hypot(*d))
            if dist > 1e-6:
                alpha = float(wrap_angle(math.atan2(d[1], d[0]) - pose[2]))
                if abs(alpha) > math.pi / 2:
                    wanted = np.array([0.0, math.copysign(cfg.max_turn_rate, alpha)])
                else:
                    kappa = 2.0 * math.sin(alpha) / max(dist, 1e-6)
                    v = self.speed if kappa == 0 else min(self.speed,
                                                          cfg.max_turn_rate / abs(kappa))
                    wanted = np.array([v, v * kappa])
        step = np.array([cfg.max_accel, cfg.max_turn_accel]) * self.dt
        self.command_ = self.command_ + np.clip(wanted - self.command_, -step, step)
        return self.command_.copy()
