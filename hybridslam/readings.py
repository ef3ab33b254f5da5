"""Invalid readings in recorded data: drop them or refuse the episode.

Recorded logs hold readings no estimator can use: NaN or infinite odometry (a dropped CAN
frame), NaN ranges (a missed return), ranges of exactly 0 or beyond any sensor. An
:class:`~hybridslam.episode.Episode` never holds them (its construction refuses non-finite and
implausible values); this module decides what happens to them *before* an episode is built,
from the raw field arrays (what :func:`hybridslam.episode.load_episode` reads from a file):

``invalid_readings="error"``
    :class:`InvalidReadingError` naming the field, the first bad row and the count.
``invalid_readings="drop"``
    * an observation ``j`` whose ``obs_range`` or ``obs_bearing`` is invalid is removed (all of
      its ``obs_*`` rows);
    * an odometry row ``k`` with an invalid ``v`` or ``omega`` is *bridged*: replaced by the
      previous valid row (zero-order hold; the first valid row for a leading gap), so that the
      step keeps its duration and the trajectory its length. The bridged reading is a guess,
      so its odometry covariance should be inflated: the factor on the variance of step ``k``
      is ``1 + g_k``, where ``g_k`` is the number of steps from the reading held to ``k``:
      the consecutive bridged steps up to and including ``k``, or for a leading gap those from
      ``k`` to the first valid row (a random walk in the velocity error: the longer the gap,
      the less the held value is worth). :func:`clean_readings` returns these factors as
      ``odometry_cov_scale`` (K,), 1 on valid steps.

A reading is invalid when it is not finite or lies outside the physical bounds of
:mod:`hybridslam.episode` (``|v| <= 1e3`` m/s, ``|omega| <= 1e3`` rad/s, ``0 < range <= 1e6`` m,
``|bearing| <= 1e3`` rad).

What was done is counted in a :class:`ReadingsReport`, whose :meth:`ReadingsReport.as_dict`
is small and JSON-ready for ``metrics.json``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass

import numpy as np

from .errors import EpisodeError

# physical plausibility bounds of every reading (hybridslam.episode checks them too)
MAX_SPEED, MAX_TURN_RATE, MAX_RANGE, MAX_ANGLE, MAX_COORD, MAX_DT = 1e3, 1e3, 1e6, 1e3, 1e7, 1e6

__all__ = [
    "INVALID_READINGS",
    "InvalidReadingError",
    "ReadingsReport",
    "bridge_inflation",
    "clean_readings",
]

INVALID_READINGS = ("error", "drop")
_OBS_FIELDS = ("obs_step", "obs_range", "obs_bearing", "obs_id", "obs_true_id")


class InvalidReadingError(EpisodeError):
    """An episode holds a non-finite or physically implausible reading and the policy is
    ``error``."""


@dataclass(frozen=True)
class ReadingsReport:
    """What :func:`clean_readings` did.

    Attributes
    ----------
    policy : ``error`` or ``drop``
    observations_dropped : observations removed (J_in - J_out)
    odometry_bridged : odometry rows replaced by the previous valid row
    longest_bridge : the longest run of consecutive bridged steps
    odometry_cov_scale_max : the largest variance factor applied (1 when nothing was bridged)
    """

    policy: str
    observations_dropped: int = 0
    odometry_bridged: int = 0
    longest_bridge: int = 0
    odometry_cov_scale_max: float = 1.0

    def as_dict(self) -> dict:
        return asdict(self)


def bridge_inflation(bridged: np.ndarray) -> np.ndarray:
    """Variance factor per step from a (K,) bool mask of bridged steps: ``1 + g_k`` with ``g_k``
    the length of the run of bridged steps ending at ``k`` (0 on valid steps).

    >>> bridge_inflation(np.array([False, True, True, False, True])).tolist()
    [1.0, 2.0, 3.0, 1.0, 2.0]
    """
    bridged = np.asarray(bridged, dtype=bool)
    idx = np.arange(bridged.size)
    # index of the last valid step at or before k (-1 before the first)
    last_valid = np.maximum.accumulate(np.where(bridged, -1, idx))
    run = np.where(bridged, idx - last_valid, 0)
    return 1.0 + run.astype(float)


def _invalid_odometry(odo: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        return ~np.all(np.isfinite(odo), axis=1) | (np.abs(odo[:, 0]) > MAX_SPEED) | (
            np.abs(odo[:, 1]) > MAX_TURN_RATE)


def _invalid_observations(rng: np.ndarray, brg: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        return (~np.isfinite(rng) | ~np.isfinite(brg) | (rng <= 0) | (rng > MAX_RANGE)
                | (np.abs(brg) > MAX_ANGLE))


def clean_readings(arrays: Mapping[str, np.ndarray], policy: str = "error", *,
                   where: str = "episode") -> tuple[dict, np.ndarray, ReadingsReport]:
    """Apply ``policy`` to the raw episode fields ``arrays`` (contract names, see
    :mod:`hybridslam.episode`).

    Parameters
    ----------
    arrays : mapping with at least ``odometry`` (K, 2) and ``obs_range``, ``obs_bearing`` (J,)
        (the other ``obs_*`` fields are filtered alongside)
    policy : ``error`` or ``drop``
    where : named in errors (e.g. ``episode file 'x.npz'``)

    Returns
    -------
    arrays : a new dict, the readings cleaned (arrays not touched are shared, not copied)
    odometry_cov_scale : (K,) variance factor per step (1 where the reading was valid)
    report : :class:`ReadingsReport`

    Raises
    ------
    InvalidReadingError
        ``policy="error"`` and a reading is invalid.
    EpisodeError
        an unknown policy.
    """
    if policy not in INVALID_READINGS:
        raise EpisodeError(f"invalid_readings={policy!r} is not one of "
                           f"{', '.join(INVALID_READINGS)}")
    out = dict(arrays)
    try:
        odo = np.asarray(out["odometry"], dtype=float)
        rng = np.asarray(out["obs_range"], dtype=float).reshape(-1)
        brg = np.asarray(out["obs_bearing"], dtype=float).reshape(-1)
    except (KeyError, TypeError, ValueError):
        return out, np.ones(0), ReadingsReport(policy)  # the episode's validation names it
    if odo.ndim != 2 or odo.shape[1] != 2 or odo.dtype == np.bool_:
        return out, np.ones(odo.shape[:1]), ReadingsReport(policy)
    bad_odo = _invalid_odometry(odo)
    bad_obs = (_invalid_observations(rng, brg) if rng.shape == brg.shape
               else np.zeros(rng.shape, dtype=bool))
    if policy == "error":
        for name, bad, noun, values in (
                ("odometry", bad_odo, "step", odo),
                ("obs_range/obs_bearing", bad_obs, "row", np.column_stack([rng, brg])
                 if rng.shape == brg.shape else rng[:, None])):
            if np.any(bad):
                k = int(np.argmax(bad))
                raise InvalidReadingError(
                    f"{where}: field '{name}' holds {int(bad.sum())} invalid reading(s) "
                    f"(non-finite, range <= 0 or beyond the physical bounds), the first at "
                    f"{noun} {k}: {values[k].tolist()}; pass invalid_readings='drop' to drop "
                    "and bridge them")
        return out, np.ones(odo.shape[0]), ReadingsReport(policy)

    scale = np.ones(odo.shape[0])
    if np.any(bad_odo):
        if np.all(bad_odo):
            raise InvalidReadingError(f"{where}: field 'odometry' holds no valid reading in "
                                      f"{odo.shape[0]} steps; nothing to bridge from")
        idx = np.arange(odo.shape[0])
        prev = np.maximum.accumulate(np.where(bad_odo, -1, idx))
        prev = np.where(prev < 0, int(np.argmax(~bad_odo)), prev)  # a leading gap holds forward
        odo = odo[prev]
        out["odometry"] = odo
        scale = bridge_inflation(bad_odo)
        first = int(np.argmax(~bad_odo))
        # a leading gap holds the reading *after* it: the farther back, the less it is worth
        scale[:first] = 1.0 + (first - idx[:first])
    if np.any(bad_obs):
        keep = ~bad_obs
        for name in _OBS_FIELDS:
            if out.get(name) is not None:
                value = np.asarray(out[name])
                if value.shape[:1] == keep.shape:
                    out[name] = value[keep]
    runs = scale - 1.0
    report = ReadingsReport(
        policy=policy,
        observations_dropped=int(bad_obs.sum()),
        odometry_bridged=int(bad_odo.sum()),
        longest_bridge=int(runs.max()) if runs.size else 0,
        odometry_cov_scale_max=float(scale.max()) if scale.size else 1.0,
    )
    return out, scale, report


def episode_cov_scale(episode) -> np.ndarray | None:
    """The (K,) per-step odometry variance factor an episode's ``meta["odometry_cov_scale"]``
    holds (``[[step, factor], ...]``, written by :func:`hybridslam.episode.load_episode` with
    ``invalid_readings="drop"``), or None when no step was bridged (then every estimator runs
    exactly as without the factor).

    Raises
    ------
    EpisodeError
        the entry is not a list of ``[step, factor]`` with a step in range and a factor >= 1.
    """
    entries = episode.meta.get("odometry_cov_scale") if isinstance(episode.meta, dict) else None
    if not entries:
        return None
    try:
        table = np.asarray(entries, dtype=float).reshape(-1, 2)
    except (TypeError, ValueError) as err:
        raise EpisodeError("meta 'odometry_cov_scale' must be a list of [step, factor], got "
                           f"{entries!r:.80}") from err
    steps, factors = table[:, 0], table[:, 1]
    k = episode.n_steps
    if (not np.all(np.isfinite(table)) or np.any(steps != np.round(steps)) or np.any(steps < 0)
            or np.any(steps >= k) or np.any(factors < 1.0)):
        raise EpisodeError(f"meta 'odometry_cov_scale' must hold [step, factor] with 0 <= step "
                           f"< {k} and factor >= 1, got {entries!r:.80}")
    scale = np.ones(k)
    scale[steps.astype(np.int64)] = factors
    return scale
