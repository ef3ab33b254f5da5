"""Wheel odometry: encoder angles to ``[v, omega]``, plus the noise model of the episode.

Every control step the world reports both wheels' joint angles. The encoders quantise them to
``ticks_per_rev`` ticks (:func:`quantise`); the differences over the step give

    v     = r (dphi_L + dphi_R) / (2 dt)          [m/s]
    omega = r (dphi_R - dphi_L) / (track dt)      [rad/s]

with the *nominal* wheel radius ``r`` and track width (:func:`encoder_odometry`). Wheel slip
is whatever the physics produces. On top, Gaussian white noise with std ``v_std`` and
``omega_std`` is added per control step, and the episode records
``odometry_cov = diag(v_std^2, omega_std^2)`` as the nominal covariance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hybridslam.checks import check_number, set_fields
from hybridslam.episode import MAX_ANGLE, MAX_RANGE, MAX_SPEED, MAX_TURN_RATE

__all__ = ["NoiseConfig", "quantise", "encoder_odometry", "WheelOdometry"]

# A zero std would make the recorded covariance singular (the episode requires it positive
# definite); it is recorded with this floor instead [same units as the std].
_STD_FLOOR = 1e-6


@dataclass(frozen=True)
class NoiseConfig:
    """Noise added to odometry and observations (Gaussian, white).

    Defaults follow the reference toolbox (Bailey and Nieto's FastSLAM simulator):
    ``v_std`` 0.3 m/s is its sigmaV; ``range_std`` 0.1 m and ``bearing_std`` 1 deg are its
    sigmaR and sigmaB. Its steering noise (sigmaG = 3 deg on a 4 m wheelbase at 3 m/s) is
    about 2.3 deg/s of turn-rate noise, so ``omega_std`` is 3 deg/s (0.0524 rad/s), of
    similar severity.

    Attributes
    ----------
    v_std : float [m/s]
    omega_std : float [rad/s]
    range_std : float [m]
    bearing_std : float [rad]
    """

    v_std: float = 0.3
    omega_std: float = math.radians(3.0)
    range_std: float = 0.1
    bearing_std: float = math.radians(1.0)

    def __post_init__(self):
        o = "noise"
        set_fields(
            self,
            # physical bounds (hybridslam.episode): noise beyond them overflows the filters
            v_std=check_number(o, "v_std", self.v_std, lo=0.0, hi=MAX_SPEED, unit="m/s"),
            omega_std=check_number(o, "omega_std", self.omega_std, lo=0.0, hi=MAX_TURN_RATE,
                                   unit="rad/s"),
            range_std=check_number(o, "range_std", self.range_std, lo=0.0, hi=MAX_RANGE,
                                   unit="m"),
            bearing_std=check_number(o, "bearing_std", self.bearing_std, lo=0.0, hi=MAX_ANGLE,
                                     unit="rad"),
        )

    @property
    def odometry_cov(self) -> np.ndarray:
        """(2, 2) ``diag(v_std^2, omega_std^2)`` [(m/s)^2, (rad/s)^2], floored at 1e-12."""
        return np.diag([max(self.v_std, _STD_FLOOR) ** 2, max(self.omega_std, _STD_FLOOR) ** 2])

    @property
    def observation_cov(self) -> np.ndarray:
        """(2, 2) ``diag(range_std^2, bearing_std^2)`` [m^2, rad^2], floored at 1e-12."""
        return np.diag(
            [max(self.range_std, _STD_FLOOR) ** 2, max(self.bearing_std, _STD_FLOOR) ** 2]
        )


def quantise(angles, ticks_per_rev: int | None):
    """Encoder reading of ``angles`` [rad]: the angle of the last whole tick passed.

    ``ticks_per_rev=None`` is an ideal encoder (angles returned unchanged).
    """
    angles = np.asarray(angles, dtype=float)
    if ticks_per_rev is None:
        return angles
    tick = 2.0 * np.pi / ticks_per_rev
    return np.floor(angles / tick) * tick


def encoder_odometry(dphi_left, dphi_right, dt, wheel_radius, track_width):
    """``[v, omega]`` (2,) [m/s, rad/s] from wheel angle increments [rad] over ``dt`` [s]."""
    v = wheel_radius * (dphi_left + dphi_right) / (2.0 * dt)
    omega = wheel_radius * (dphi_right - dphi_left) / (track_width * dt)
    return np.array([v, omega])


class WheelOdometry:
    """Encoders on both wheels with white noise on the derived ``[v, omega]``.

    Parameters
    ----------
    wheel_radius, track_width : float [m]
        Nominal values the odometry assumes.
    ticks_per_rev : int or None
    v_std : float [m/s]
    omega_std : float [rad/s]
    rng : numpy.random.Generator
        Used for the noise only; two normals are drawn per step whatever the stds.
    """

    def __init__(self, wheel_radius, track_width, ticks_per_rev, v_std, omega_std,
                 rng: np.random.Generator):
        self.wheel_radius = float(wheel_radius)
        self.track_width = float(track_width)
        self.ticks_per_rev = ticks_per_rev
        self.std = np.array([v_std, omega_std], dtype=float)
        self.rng = rng
        self._last = None

    def reset(self, wheel_angles) -> None:
        """Start counting from the wheel angles (2,) [rad] before the first step."""
        self._last = quantise(wheel_angles, self.ticks_per_rev)

    def step(self, wheel_angles, dt: float) -> np.ndarray:
        """Odometry ``[v, omega]`` (2,) for the step ending at ``wheel_angles`` (2,) [rad]."""
        if self._last is None:
            raise RuntimeError("WheelOdometry.step before reset")
        now = quantise(wheel_angles, self.ticks_per_rev)
        d = now - self._last
        self._last = now
        clean = encoder_odometry(d[0], d[1], dt, self.wheel_radius, self.track_width)
        return clean + self.std * self.rng.standard_normal(2)
