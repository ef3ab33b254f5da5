"""The one place that wraps angles.

Every heading and bearing difference in the project goes through :func:`wrap_angle`, so that an
innovation of 359 degrees is never mistaken for a large error.
"""

import numpy as np

_TWO_PI = 2.0 * np.pi
_INV_TWO_PI = 1.0 / _TWO_PI


def wrap_angle(angle):
    """Wrap angles to ``[-pi, pi)``.

    Parameters
    ----------
    angle : array_like [rad]

    Returns
    -------
    ndarray or float [rad], same shape as ``angle``.
    """
    a = np.asarray(angle, dtype=float)
    # floor rather than %: numpy's float remainder is several times slower on small arrays
    out = a - _TWO_PI * np.floor((a + np.pi) * _INV_TWO_PI)
    # rounding can leave a result a few ulps outside [-pi, pi): fold those back in
    if out.ndim:
        np.add(out, _TWO_PI, out=out, where=out < -np.pi)
        np.copyto(out, -np.pi, where=out >= np.pi)
    else:
        if out < -np.pi:
            out = out + _TWO_PI
        if out >= np.pi:
            out = np.float64(-np.pi)
    return out


def circular_mean(angles, weights, axis=-1):
    """Weighted circular mean ``atan2(sum w sin a, sum w cos a)`` along ``axis`` [rad]."""
    if axis in (-1, np.ndim(angles) - 1) and np.ndim(weights) == 1:
        return np.arctan2(np.sin(angles) @ weights, np.cos(angles) @ weights)
    s = np.sum(weights * np.sin(angles), axis=axis)
    c = np.sum(weights * np.cos(angles), axis=axis)
    return np.arctan2(s, c)
