"""Waypoint following for a differential drive, over numpy arrays only (never the simulator).

:class:`WaypointController` steers by whatever pose it is given (the true pose, or an
estimator's estimate in closed loop). Each control step:

    heading_error = wrap(atan2(wp - p) - theta)
    omega* = clip(heading_gain * heading_error, +-max_turn_rate)
    v*     = speed * max(cos(heading_error), 0)          # slow down to turn, never reverse
    [v, omega] move towards [v*, omega*] by at most [max_accel, max_turn_accel] * dt

A waypoint counts as reached within ``at_waypoint`` of it; after the last one the list starts
again until ``loops`` rounds are done. :func:`wheel_speeds` turns ``[v, omega]`` into wheel
angular velocities.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hybridslam.angles import wrap_angle
from hybridslam.checks import check_number, set_fields

__all__ = ["ControllerConfig", "WaypointController", "wheel_speeds"]


@dataclass(frozen=True)
class ControllerConfig:
    """Waypoint follower settings.

    Attributes
    ----------
    speed : float [m/s]
        Speed set point (the reference drives at 3 m/s).
    at_waypoint : float [m]
        Distance at which a waypoint counts as reached (the reference's AT_WAYPOINT, 1 m).
    heading_gain : float [1/s]
    max_turn_rate : float [rad/s]
        Heading rate limit. 0.5 rad/s at 3 m/s is a 6 m turning radius, close to the
        reference vehicle (30 deg of steer on a 4 m wheelbase: 6.9 m).
    max_accel : float [m/s^2]
    max_turn_accel : float [rad/s^2]
    """

    speed: float = 3.0
    at_waypoint: float = 1.0
    heading_gain: float = 2.0
    max_turn_rate: float = 0.5
    max_accel: float = 1.0
    max_turn_accel: float = 2.0

    def __post_init__(self):
        o, pos = "controller", dict(lo=0.0, lo_open=True)
        set_fields(
            self,
            speed=check_number(o, "speed", self.speed, **pos, unit="m/s"),
            at_waypoint=check_number(o, "at_waypoint", self.at_waypoint, **pos, unit="m"),
            heading_gain=check_number(o, "heading_gain", self.heading_gain, **pos, unit="1/s"),
            max_turn_rate=check_number(o, "max_turn_rate", self.max_turn_rate, **pos,
                                       unit="rad/s"),
            max_accel=check_number(o, "max_accel", self.max_accel, **pos, unit="m/s^2"),
            max_turn_accel=check_number(o, "max_turn_accel", self.max_turn_accel, **pos,
                                        unit="rad/s^2"),
        )


def wheel_speeds(v, omega, wheel_radius, track_width) -> np.ndarray:
    """Left and right wheel angular velocities (2,) [rad/s] for body ``v`` [m/s] and
    ``omega`` [rad/s]: ``(v -+ omega track / 2) / r``."""
    half = omega * track_width / 2.0
    return np.array([(v - half) / wheel_radius, (v + half) / wheel_radius])


class WaypointController:
    """Drives through ``waypoints`` (W, 2) [m] ``loops`` times; see the module docstring.

    Attributes
    ----------
    visited : int
        Waypoint arrivals so far (``W * loops`` when done).
    command_ : (2,) [m/s, rad/s]
        The last ``[v, omega]`` commanded.
    """

    def __init__(self, waypoints, loops: int, cfg: ControllerConfig, dt: float):
        self.waypoints = np.asarray(waypoints, dtype=float).reshape(-1, 2)
        self.loops = int(loops)
        self.cfg = cfg
        self.dt = float(dt)
        self.visited = 0
        self.command_ = np.zeros(2)

    @property
    def total(self) -> int:
        """Arrivals needed to finish: ``W * loops``."""
        return self.waypoints.shape[0] * self.loops

    @property
    def done(self) -> bool:
        return self.visited >= self.total

    @property
    def target(self) -> np.ndarray | None:
        """The waypoint being driven to (2,) [m], or None when done."""
        if self.done:
            return None
        return self.waypoints[self.visited % self.waypoints.shape[0]]

    def command(self, pose) -> np.ndarray:
        """``[v, omega]`` (2,) [m/s, rad/s] for the next step, steering from ``pose`` (3,)."""
        cfg = self.cfg
        target = self.target
        if target is not None and np.hypot(*(target - pose[:2])) < cfg.at_waypoint:
            self.visited += 1
            target = self.target
        if target is None:
            wanted = np.zeros(2)
        else:
            d = target - pose[:2]
            err = float(wrap_angle(math.atan2(d[1], d[0]) - pose[2]))
            omega = float(np.clip(cfg.heading_gain * err, -cfg.max_turn_rate, cfg.max_turn_rate))
            wanted = np.array([cfg.speed * max(math.cos(err), 0.0), omega])
        step = np.array([cfg.max_accel, cfg.max_turn_accel]) * self.dt
        self.command_ = self.command_ + np.clip(wanted - self.command_, -step, step)
        return self.command_.copy()
