"""The one place that wraps angles.

Every heading and bearing difference in the project goes through :func:`wrap_angle`, so that an
innovation of 359 degrees is never mistaken for a large error.
"""

import math

import numpy as np

from .compiled import kernel

_TWO_PI = 2.0 * np.pi
_INV_TWO_PI = 1.0 / _TWO_PI
_PI = np.pi


@kernel
def wrap(a):
    """One angle [rad] wrapped to ``[-pi, pi)`` (the kernels' form of :func:`wrap_angle`)."""
    # floor rather than a float remainder (several times slower in numpy)
    out = a - _TWO_PI * math.floor((a + _PI) * _INV_TWO_PI)
    # rounding can leave a result a few ulps outside [-pi, pi): fold those back in
    if out < -_PI:
        out = out + _TWO_PI
    if out >= _PI:
        out = -_PI
    return out


@kernel
def _wrap_all(a, out):
    for i in range(a.shape[0]):
        out[i] = wrap(a[i])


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
    if not a.ndim:
        return np.float64(wrap(float(a)))
    flat = np.ascontiguousarray(a).reshape(-1)
    out = np.empty(a.shape)
    _wrap_all(flat, out.reshape(-1))
    return out


def circular_mean(angles, weights, axis=-1):
    """Weighted circular mean ``atan2(sum w sin a, sum w cos a)`` along ``axis`` [rad].

    ``weights`` is 1-D, one weight per element along ``axis``, or broadcastable to
    ``angles``' shape.
    """
    a = np.asarray(angles, dtype=float)
    w = np.asarray(weights, dtype=float)
    if w.ndim == 1:
        a = np.moveaxis(a, axis, -1)
        return np.arctan2(np.sin(a) @ w, np.cos(a) @ w)
    w = np.broadcast_to(w, a.shape)
    return np.arctan2(np.sum(w * np.sin(a), axis=axis), np.sum(w * np.cos(a), axis=axis))
