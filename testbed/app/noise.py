"""The noise the estimator assumes, from the ``noise`` config group.

``noise`` sets the simulated odometry and sensor noise (:class:`testbed.sim.odometry.NoiseConfig`)
and, by default, the estimator assumes the same::

    estimator cov = filter_inflation * floor(nominal cov)

where ``floor`` raises each standard deviation to at least ``filter_min_*_std`` (a noise-free
simulation still has encoder quantisation and wheel slip, and a filter needs positive definite
covariances). The variant's ``odometry_cov_scale`` / ``observation_cov_scale`` multiply on top
(:func:`assumed_noise`). The ``filter_*`` keys are :class:`FilterNoiseOptions`; the ``noise``
schema is both dataclasses' fields (:mod:`testbed.app.config`).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from hybridslam.checks import check_number, set_fields
from hybridslam.noise import resolve_estimator_noise

from ..sim.odometry import NoiseConfig

__all__ = ["FilterNoiseOptions", "EstimatorNoise", "assumed_noise", "noise_overridden"]

_FLOOR_UNITS = (("v", "m/s"), ("omega", "rad/s"), ("range", "m"), ("bearing", "rad"))


@dataclass(frozen=True)
class FilterNoiseOptions:
    """The ``filter_*`` keys of the ``noise`` group: what the estimator makes of the noise.

    Attributes
    ----------
    filter_inflation : factor on both estimator covariances
    filter_min_v_std : [m/s]
    filter_min_omega_std : [rad/s]
    filter_min_range_std : [m]
    filter_min_bearing_std : [rad]
        Floors of the standard deviations the estimator assumes.
    """

    filter_inflation: float = 1.0
    filter_min_v_std: float = 0.02
    filter_min_omega_std: float = 0.01
    filter_min_range_std: float = 0.01
    filter_min_bearing_std: float = 0.002

    def __post_init__(self):
        pos = dict(lo=0.0, lo_open=True)
        set_fields(self, filter_inflation=check_number("noise", "filter_inflation",
                                                       self.filter_inflation, **pos))
        for q, unit in _FLOOR_UNITS:
            key = f"filter_min_{q}_std"
            set_fields(self, **{key: check_number("noise", key, getattr(self, key), **pos,
                                                  unit=unit)})

    @property
    def min_std(self) -> tuple:
        """(4,) floors of ``[v, omega, range, bearing]`` [m/s, rad/s, m, rad]."""
        return tuple(getattr(self, f"filter_min_{q}_std") for q, _ in _FLOOR_UNITS)


@dataclass(frozen=True)
class EstimatorNoise:
    """What the estimator assumes; see the module docstring.

    Attributes
    ----------
    inflation : factor on both covariances
    min_std : (4,) floors of ``[v, omega, range, bearing]`` [m/s, rad/s, m, rad]
    odometry_from_config, observation_from_config : take the ``noise`` config's covariance even
        when a replayed episode records its own (the command line overrode ``noise``)
    """

    inflation: float
    min_std: tuple
    odometry_from_config: bool = True
    observation_from_config: bool = True

    def covariances(self, noise: NoiseConfig, episode=None):
        """(odometry_cov (2, 2), observation_cov (2, 2), sources dict) for the filter.

        ``episode``: a replayed episode, whose recorded covariances are used unless the command
        line overrode the noise (or the episode has none).
        """
        out, sources = [], {}
        for kind, nominal, floor in (
            ("odometry", noise.odometry_cov, self.min_std[:2]),
            ("observation", noise.observation_cov, self.min_std[2:]),
        ):
            recorded = None if episode is None else getattr(episode, f"{kind}_cov")
            use_config = recorded is None or getattr(self, f"{kind}_from_config")
            cov = np.array(nominal if use_config else recorded, dtype=float)
            sources[kind] = "config" if use_config else "episode"
            # raise each variance to its floor; adding a diagonal keeps the matrix PD
            cov = cov + np.diag(np.maximum(np.square(floor) - np.diag(cov), 0.0))
            out.append(self.inflation * cov)
        return out[0], out[1], sources


_ODOMETRY_KEYS = {"noise", "noise.v_std", "noise.omega_std"}
_OBSERVATION_KEYS = {"noise", "noise.range_std", "noise.bearing_std"}


def noise_overridden(overrides: Iterable[str]) -> tuple[bool, bool]:
    """Whether command-line ``overrides`` set the odometry noise and the observation noise
    (``noise=NAME`` sets both; ``noise.v_std=...`` the odometry one, ...)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    keys = {o.key_or_group.lstrip("+~") for o in OverridesParser.create().parse_overrides(
        list(overrides))}
    return bool(keys & _ODOMETRY_KEYS), bool(keys & _OBSERVATION_KEYS)


def assumed_noise(s, episode=None):
    """The estimator's noise for the run's :class:`~testbed.app.config.Settings` ``s``:
    ``(odometry_cov, observation_cov)`` before the variant's scales (what a variant mapping
    gets), the same after them (what the filter uses), and where each came from (``config``,
    ``episode`` or ``variant``)."""
    odo, obs, sources = s.estimator_noise.covariances(s.noise, episode)
    fc = s.filter_config
    if fc is None:
        return (odo, obs), (odo, obs), sources
    assumed = resolve_estimator_noise(fc, odo, obs)
    if assumed.odometry_source == "variant":
        sources["odometry"] = "variant"
    if assumed.observation_source == "variant":
        sources["observation"] = "variant"
    return (odo, obs), tuple(assumed), sources
