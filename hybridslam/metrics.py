"""Accuracy and consistency metrics: pure functions of estimates and ground truth.

Formulas and conventions are in ``docs/metrics.md``; in short:

- position error ``e_k = ||p_hat_k - p_k||`` [m], RMSE ``sqrt(mean_k e_k^2)`` [m];
- landmark RMSE over landmarks matched by id, or by a gated optimal assignment;
- aligned RMSE after the least-squares rigid 2-D motion (rotation + translation, never a
  reflection) of the estimate onto the truth;
- NEES ``e^T P^-1 e`` with the heading error wrapped, and its two-sided chi-square band.

Nothing here changes its inputs. Inputs of the wrong shape raise
:class:`~hybridslam.errors.ConfigError` naming the argument.
"""

from __future__ import annotations

import numpy as np

from .angles import wrap_angle
from .errors import ConfigError

__all__ = [
    "aligned_rmse",
    "alignment_metrics",
    "apply_rigid_2d",
    "distinct_ancestors",
    "landmark_rmse",
    "landmark_rmse_assigned",
    "nees_band",
    "pose_nees",
    "pose_rmse_over_time",
    "position_errors",
    "position_nees",
    "rigid_align_2d",
    "rmse",
    "rmse_position",
]

# Eigenvalues of a covariance below this fraction of its largest are floored (see pose_nees).
_EIG_FLOOR_REL = 1e-12
_EIG_FLOOR_ABS = 1e-300
# A covariance whose largest eigenvalue is below this (a standard deviation of 1e-12 m or rad)
# claims no uncertainty at all (a one-particle filter, a collapsed particle set): its NEES is
# undefined (NaN), never the 1e299 that flooring a zero matrix gives.
_DEGENERATE = 1e-24


def _points(name, xy, cols=2):
    arr = np.asarray(xy, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != cols:
        raise ConfigError(f"{name} must have shape (., {cols}), got {arr.shape}")
    return arr


def _same_rows(name_a, a, name_b, b):
    if a.shape[0] != b.shape[0]:
        raise ConfigError(
            f"{name_a} has {a.shape[0]} rows but {name_b} has {b.shape[0]}; they must pair up"
        )


# --- positions ------------------------------------------------------------------------------
def position_errors(est_xy, true_xy) -> np.ndarray:
    """Euclidean position errors ``||est_xy_k - true_xy_k||``.

    Parameters
    ----------
    est_xy, true_xy : (K, 2) [m]

    Returns
    -------
    (K,) [m]
    """
    est = _points("est_xy", est_xy)
    true = _points("true_xy", true_xy)
    _same_rows("est_xy", est, "true_xy", true)
    return np.hypot(est[:, 0] - true[:, 0], est[:, 1] - true[:, 1])


def rmse(errors) -> float:
    """``sqrt(mean(errors^2))`` in the unit of ``errors``; NaN for an empty array."""
    e = np.asarray(errors, dtype=np.float64).ravel()
    if e.size == 0:
        return float("nan")
    return float(np.sqrt(np.mean(e**2)))


def rmse_position(est_pose, true_pose) -> float:
    """Robot position RMSE over the trajectory [m]; headings are ignored.

    Parameters
    ----------
    est_pose, true_pose : (K, 3) [m, m, rad]
    """
    est = _points("est_pose", est_pose, 3)
    true = _points("true_pose", true_pose, 3)
    return rmse(position_errors(est[:, :2], true[:, :2]))


def pose_rmse_over_time(est_pose, true_pose) -> np.ndarray:
    """Running position RMSE: element k is the RMSE over steps 0..k.

    ``r_k = sqrt(sum_{i<=k} e_i^2 / (k + 1))`` [m], so ``r[-1] == rmse_position(...)``.

    Parameters
    ----------
    est_pose, true_pose : (K, 3) [m, m, rad]

    Returns
    -------
    (K,) [m]
    """
    est = _points("est_pose", est_pose, 3)
    true = _points("true_pose", true_pose, 3)
    sq = position_errors(est[:, :2], true[:, :2]) ** 2
    return np.sqrt(np.cumsum(sq) / np.arange(1, sq.size + 1))


# --- landmarks ------------------------------------------------------------------------------
def _ids(name, ids, n_rows, rows_name):
    arr = np.asarray(ids)
    if arr.ndim != 1 or arr.shape[0] != n_rows:
        raise ConfigError(f"{name} must have shape ({n_rows},) like {rows_name}, got {arr.shape}")
    if np.unique(arr).size != arr.size:
        raise ConfigError(f"{name} must be unique, got duplicates in {arr}")
    return arr


def _match_by_id(est_ids, est_xy, true_ids, true_xy):
    est = _points("est_xy", est_xy)
    true = _points("true_xy", true_xy)
    e_ids = _ids("est_ids", est_ids, est.shape[0], "est_xy")
    t_ids = _ids("true_ids", true_ids, true.shape[0], "true_xy")
    _, ei, ti = np.intersect1d(e_ids, t_ids, assume_unique=True, return_indices=True)
    return est, true, ei, ti


def landmark_rmse(est_ids, est_xy, true_ids, true_xy) -> dict:
    """Landmark position RMSE over the landmarks present in both maps, matched by id.

    Parameters
    ----------
    est_ids : (N_est,) unique ids of the estimated landmarks
    est_xy : (N_est, 2) [m]
    true_ids : (N,) unique ids of the true landmarks
    true_xy : (N, 2) [m]

    Returns
    -------
    dict with ``rmse`` [m] (NaN when nothing matches), ``n_matched``, ``n_estimated``, ``n_true``.
    """
    est, true, ei, ti = _match_by_id(est_ids, est_xy, true_ids, true_xy)
    return {
        "rmse": rmse(position_errors(est[ei], true[ti])),
        "n_matched": int(ei.size),
        "n_estimated": int(est.shape[0]),
        "n_true": int(true.shape[0]),
    }


def landmark_rmse_assigned(est_xy, true_xy, gate: float) -> dict:
    """Landmark RMSE when ids are unknown: optimal one-to-one assignment with a distance gate.

    A pair farther apart than ``gate`` is never matched. Among the assignments, the one with the
    most gated pairs is chosen and, among those, the one with the least sum of squared distances
    (the cost is ``d^2`` inside the gate and a constant larger than any feasible total outside,
    solved by :func:`scipy.optimize.linear_sum_assignment`). Simply dropping the far pairs of the
    ungated optimum can lose matches that a different assignment keeps.

    Parameters
    ----------
    est_xy : (N_est, 2) [m]
    true_xy : (N, 2) [m]
    gate : float > 0 [m]; ``inf`` matches min(N_est, N) pairs.

    Returns
    -------
    dict with ``rmse`` [m] (NaN when nothing matches), ``n_matched``, ``n_estimated``, ``n_true``
    and ``pairs`` : (n_matched, 2) int64 rows ``[est index, true index]``, by est index.
    """
    # imported where used: scipy.optimize costs about a second of every run's start-up
    from scipy.optimize import linear_sum_assignment

    est = _points("est_xy", est_xy)
    true = _points("true_xy", true_xy)
    gate = float(gate)
    if not gate > 0.0:
        raise ConfigError(f"assignment gate must be > 0 [m], got {gate}")
    out = {"n_estimated": int(est.shape[0]), "n_true": int(true.shape[0])}
    if est.shape[0] == 0 or true.shape[0] == 0:
        return {"rmse": float("nan"), "n_matched": 0, **out, "pairs": np.zeros((0, 2), np.int64)}
    sq = np.sum((est[:, None, :] - true[None, :, :]) ** 2, axis=-1)
    inside = sq <= gate**2
    if np.isfinite(gate):
        beyond = (min(sq.shape) + 1) * gate**2 + 1.0
        cost = np.where(inside, sq, beyond)
    else:
        cost = sq
    rows, cols = linear_sum_assignment(cost)
    keep = inside[rows, cols]
    rows, cols = rows[keep], cols[keep]
    return {
        "rmse": rmse(np.sqrt(sq[rows, cols])),
        "n_matched": int(rows.size),
        **out,
        "pairs": np.stack([rows, cols], axis=1).astype(np.int64),
    }


# --- rigid alignment ------------------------------------------------------------------------
def rigid_align_2d(src, dst, weights=None):
    """Least-squares rigid motion taking ``src`` onto ``dst``: ``dst ~ src @ R.T + t``.

    Minimises ``sum_i w_i ||R src_i + t - dst_i||^2`` over rotations R (det +1, never a
    reflection) and translations t. This is Kabsch/Umeyama without scale; in 2-D the SVD with the
    determinant sign fixed reduces to the closed form, with centred points ``a_i``, ``b_i``::

        theta = atan2(sum w (a_x b_y - a_y b_x), sum w (a_x b_x + a_y b_y))
        t = mean_w(dst) - R mean_w(src)

    Fewer than two distinct points leave the rotation undetermined: it is then the identity and
    only the centroids are matched.

    Parameters
    ----------
    src, dst : (P, 2) [m], paired row by row, P >= 1
    weights : (P,) non-negative, not all zero; default uniform

    Returns
    -------
    R : (2, 2) rotation, t : (2,) [m]
    """
    a = _points("src", src)
    b = _points("dst", dst)
    _same_rows("src", a, "dst", b)
    if a.shape[0] == 0:
        raise ConfigError("rigid_align_2d needs at least one point pair, got 0")
    if weights is None:
        w = np.full(a.shape[0], 1.0 / a.shape[0])
    else:
        w = np.asarray(weights, dtype=np.float64)
        if w.shape != (a.shape[0],) or not np.all(np.isfinite(w)) or np.any(w < 0) or w.sum() <= 0:
            raise ConfigError(
                f"weights must be ({a.shape[0]},) finite, non-negative, not all zero; got {w}"
            )
        w = w / w.sum()
    mu_a = w @ a
    mu_b = w @ b
    ac = a - mu_a
    bc = b - mu_b
    sin_part = np.sum(w * (ac[:, 0] * bc[:, 1] - ac[:, 1] * bc[:, 0]))
    cos_part = np.sum(w * (ac[:, 0] * bc[:, 0] + ac[:, 1] * bc[:, 1]))
    theta = np.arctan2(sin_part, cos_part)  # atan2(0, 0) = 0: identity when undetermined
    c, s = np.cos(theta), np.sin(theta)
    rot = np.array([[c, -s], [s, c]])
    return rot, mu_b - rot @ mu_a


def apply_rigid_2d(rot, t, xy) -> np.ndarray:
    """``xy @ R.T + t``: points (P, 2) [m] moved by rotation (2, 2) and translation (2,) [m]."""
    pts = _points("xy", xy)
    return pts @ np.asarray(rot, dtype=np.float64).T + np.asarray(t, dtype=np.float64)


def aligned_rmse(est_xy, true_xy, weights=None) -> float:
    """RMSE [m] of ``est_xy`` (P, 2) against ``true_xy`` (P, 2) after the best rigid alignment."""
    rot, t = rigid_align_2d(est_xy, true_xy, weights)
    return rmse(position_errors(apply_rigid_2d(rot, t, est_xy), true_xy))


def alignment_metrics(est_pose, true_pose, est_ids, est_xy, true_ids, true_xy) -> dict:
    """Robot and landmark RMSE after one rigid alignment of the whole estimate onto the truth.

    One alignment serves both numbers, because trajectory and map share one frame: it is fitted
    on the landmarks matched by id when at least two exist (the map is static, so it fixes the
    frame best), else on the trajectory positions.

    Parameters
    ----------
    est_pose, true_pose : (K, 3) [m, m, rad]
    est_ids : (N_est,), est_xy : (N_est, 2) [m]
    true_ids : (N,), true_xy : (N, 2) [m]

    Returns
    -------
    dict with ``rmse_pose_aligned_m``, ``rmse_landmarks_aligned_m`` (NaN without matches),
    ``aligned_on`` (``"landmarks"`` or ``"trajectory"``), ``alignment_theta_rad``,
    ``alignment_tx_m``, ``alignment_ty_m`` (the motion applied to the estimate).
    """
    est_p = _points("est_pose", est_pose, 3)
    true_p = _points("true_pose", true_pose, 3)
    _same_rows("est_pose", est_p, "true_pose", true_p)
    est_l, true_l, ei, ti = _match_by_id(est_ids, est_xy, true_ids, true_xy)
    if ei.size >= 2:
        aligned_on = "landmarks"
        rot, t = rigid_align_2d(est_l[ei], true_l[ti])
    else:
        aligned_on = "trajectory"
        rot, t = rigid_align_2d(est_p[:, :2], true_p[:, :2])
    moved_path = apply_rigid_2d(rot, t, est_p[:, :2])
    moved_map = apply_rigid_2d(rot, t, est_l[ei])
    return {
        "rmse_pose_aligned_m": rmse(position_errors(moved_path, true_p[:, :2])),
        "rmse_landmarks_aligned_m": rmse(position_errors(moved_map, true_l[ti])),
        "aligned_on": aligned_on,
        "alignment_theta_rad": float(np.arctan2(rot[1, 0], rot[0, 0])),
        "alignment_tx_m": float(t[0]),
        "alignment_ty_m": float(t[1]),
    }


# --- consistency ----------------------------------------------------------------------------
def _nees(err, cov):
    """Batched ``e^T P^-1 e`` with eigenvalues of P floored; rows with non-finite input or a
    degenerate (zero) covariance -> NaN."""
    out = np.full(err.shape[0], np.nan)
    ok = np.all(np.isfinite(err), axis=1) & np.all(np.isfinite(cov), axis=(1, 2))
    if not ok.any():
        return out
    sym = 0.5 * (cov[ok] + np.swapaxes(cov[ok], 1, 2))
    vals, vecs = np.linalg.eigh(sym)
    floor = np.maximum(_EIG_FLOOR_REL * vals[:, -1:], _EIG_FLOOR_ABS)
    proj = np.einsum("kij,ki->kj", vecs, err[ok])
    with np.errstate(over="ignore"):
        nees = np.sum(proj**2 / np.maximum(vals, floor), axis=1)
    out[ok] = np.where(vals[:, -1] >= _DEGENERATE, nees, np.nan)
    return out


def pose_nees(est_pose, est_cov, true_pose) -> np.ndarray:
    """Normalised estimation error squared of the full pose, 3 DoF.

    ``nees_k = e_k^T P_k^-1 e_k`` with ``e_k = [x_hat - x, y_hat - y, wrap(theta_hat - theta)]``.

    The inverse is taken through the eigen-decomposition of the symmetrised covariance, each
    eigenvalue floored at ``1e-12`` times the largest (and at 1e-300). For a well-conditioned
    covariance that is the exact inverse; for a singular one an error along a direction of
    claimed zero variance gives a huge NEES (an overconfident filter is flagged) where a
    pseudo-inverse would silently ignore it. Rows with a non-finite input give NaN, and so do
    rows whose covariance is degenerate, its largest eigenvalue below 1e-24 (a one-particle
    filter, a collapsed particle set: no covariance at all, so NEES is undefined).

    Parameters
    ----------
    est_pose : (K, 3) [m, m, rad]
    est_cov : (K, 3, 3) pose covariance [m^2 on x, y; rad^2 on theta; m rad across]
    true_pose : (K, 3) [m, m, rad]

    Returns
    -------
    (K,) dimensionless; its mean over runs should lie in ``nees_band(3, runs)``.
    """
    est = _points("est_pose", est_pose, 3)
    true = _points("true_pose", true_pose, 3)
    _same_rows("est_pose", est, "true_pose", true)
    cov = np.asarray(est_cov, dtype=np.float64)
    if cov.shape != (est.shape[0], 3, 3):
        raise ConfigError(f"est_cov must have shape ({est.shape[0]}, 3, 3), got {cov.shape}")
    err = est - true
    err[:, 2] = wrap_angle(err[:, 2])
    return _nees(err, cov)


def position_nees(est_pose, est_cov, true_pose) -> np.ndarray:
    """NEES of the position ``[x, y]`` alone, 2 DoF (see :func:`pose_nees`).

    Parameters
    ----------
    est_pose, true_pose : (K, 3) [m, m, rad] or (K, 2) [m]; only x, y are used
    est_cov : (K, 3, 3) or (K, 2, 2); only the x, y block is used [m^2]

    Returns
    -------
    (K,) dimensionless; its mean over runs should lie in ``nees_band(2, runs)``.
    """
    est = np.asarray(est_pose, dtype=np.float64)
    true = np.asarray(true_pose, dtype=np.float64)
    cov = np.asarray(est_cov, dtype=np.float64)
    if est.ndim != 2 or est.shape[1] < 2 or true.shape != est.shape:
        raise ConfigError(
            f"est_pose and true_pose must share shape (K, 2) or (K, 3), got {est.shape}, "
            f"{true.shape}"
        )
    if cov.ndim != 3 or cov.shape[0] != est.shape[0] or cov.shape[1:] not in ((2, 2), (3, 3)):
        raise ConfigError(f"est_cov must have shape ({est.shape[0]}, 2|3, 2|3), got {cov.shape}")
    return _nees(est[:, :2] - true[:, :2], cov[:, :2, :2])


def nees_band(dof: int, runs: int, alpha: float = 0.05) -> tuple[float, float]:
    """Two-sided ``1 - alpha`` acceptance band of the NEES averaged over ``runs`` runs.

    If the filter is consistent, ``runs * mean NEES ~ chi2(dof * runs)``, so the band is
    ``chi2.ppf([alpha/2, 1 - alpha/2], dof * runs) / runs``. It contains ``dof`` and narrows as
    ``runs`` grows (Bar-Shalom, Li and Kirubarajan 2001, sec. 5.4).
    """
    if isinstance(dof, bool) or not isinstance(dof, int | np.integer) or dof < 1:
        raise ConfigError(f"NEES dof must be a positive integer, got {dof!r}")
    if isinstance(runs, bool) or not isinstance(runs, int | np.integer) or runs < 1:
        raise ConfigError(f"NEES runs must be a positive integer, got {runs!r}")
    if not 0.0 < alpha < 1.0:
        raise ConfigError(f"NEES band alpha must lie in (0, 1), got {alpha!r}")
    from scipy.stats import chi2

    lo, hi = chi2.ppf([alpha / 2.0, 1.0 - alpha / 2.0], dof * runs) / runs
    return float(lo), float(hi)


def distinct_ancestors(ancestors) -> int:
    """How many different particles survived a resampling: ``len(unique(ancestors))``."""
    return int(np.unique(np.asarray(ancestors)).size)
