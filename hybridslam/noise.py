"""The noise an estimator assumes: the one place it is resolved.

Every estimator (particle filters, dead reckoning, EKF-SLAM, smoothing) and the app's report of
what the estimator assumed go through :func:`resolve_estimator_noise`::

    cov = (variant's own covariance if set, else the nominal one) * variant's scale factor

separately for the odometry ``[v, omega]`` [(m/s)^2, (rad/s)^2] and the observation
``[range, bearing]`` [m^2, rad^2]. The *nominal* covariance is the caller's: an episode's
recorded ``odometry_cov`` / ``observation_cov`` in the library, the app's floored and inflated
noise config (or a replayed episode's) in ``hybridslam-run``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .checks import check_number
from .errors import ConfigError

KINDS = ("odometry", "observation")
# the variant keys that take part
NOISE_KEYS = ("odometry_cov", "observation_cov", "odometry_cov_scale", "observation_cov_scale")


def as_cov2(name, value):
    """A (2, 2) covariance from a (2,2) array, or from ``[std_a, std_b]`` standard deviations."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{name} must be a (2, 2) covariance or two standard deviations, "
                          f"got {value!r}") from err
    if arr.shape == (2,):
        if not np.all(arr > 0) or not np.all(np.isfinite(arr)):
            # squaring would turn a negative standard deviation into a valid variance
            raise ConfigError(f"{name}: standard deviations must be positive and finite, "
                              f"got {value!r}")
        arr = np.diag(arr**2)
    if arr.shape == (2, 2) and not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be finite, got {value!r}")
    if arr.shape != (2, 2) or not np.allclose(arr, arr.T) or np.any(np.linalg.eigvalsh(arr) <= 0):
        raise ConfigError(
            f"{name} must be a symmetric positive definite (2, 2) covariance or two positive "
            f"standard deviations, got {value!r}"
        )
    return arr


@dataclass(frozen=True)
class AssumedNoise:
    """Resolved covariances and where each came from (``variant`` or ``nominal``)."""

    odometry_cov: np.ndarray  # (2, 2) [(m/s)^2, (rad/s)^2]
    observation_cov: np.ndarray  # (2, 2) [m^2, rad^2]
    odometry_source: str
    observation_source: str

    def __iter__(self):
        # ``odo, obs = resolve_estimator_noise(...)``
        return iter((self.odometry_cov, self.observation_cov))


def _variant_value(variant, key):
    if isinstance(variant, Mapping):
        return variant.get(key)
    return getattr(variant, key, None)


def resolve_estimator_noise(variant, nominal_odometry_cov=None, nominal_observation_cov=None,
                            where: str = "variant") -> AssumedNoise:
    """The odometry and observation covariances an estimator assumes.

    Parameters
    ----------
    variant : a :class:`~hybridslam.config.FilterConfig` or a variant mapping; only its keys
        ``odometry_cov``, ``observation_cov`` ((2, 2), or two standard deviations, or None) and
        ``odometry_cov_scale``, ``observation_cov_scale`` (> 0, default 1) are read
    nominal_odometry_cov, nominal_observation_cov : (2, 2) or None, used where the variant
        sets no covariance of its own
    where : the variant's place, for error messages

    Returns
    -------
    AssumedNoise (unpacks as ``odometry_cov, observation_cov``). A covariance set neither by
    the variant nor nominally, a bad covariance or a scale <= 0 is a ConfigError naming the key.
    """
    nominal = {"odometry": nominal_odometry_cov, "observation": nominal_observation_cov}
    covs, sources = {}, {}
    for kind in KINDS:
        own = _variant_value(variant, f"{kind}_cov")
        scale = _variant_value(variant, f"{kind}_cov_scale")
        scale = 1.0 if scale is None else scale
        try:
            check_number("", f"{kind}_cov_scale", scale, lo=0.0, lo_open=True)
            cov = as_cov2(f"{kind}_cov", own) if own is not None else nominal[kind]
        except ConfigError as err:
            raise ConfigError(f"{where}: {err}") from err
        if cov is None:
            raise ConfigError(
                f"{kind}_cov is set neither in the filter config nor in the episode")
        covs[kind] = np.asarray(cov, dtype=float) * scale
        sources[kind] = "variant" if own is not None else "nominal"
    return AssumedNoise(covs["odometry"], covs["observation"], sources["odometry"],
                        sources["observation"])
