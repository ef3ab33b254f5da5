"""A reference for the posterior: how far a variant's estimate is from a very large filter's.

On simulated episodes whose noise is exactly the filter's model, the posterior itself is wide:
no consistent estimator can be much closer to the *truth* than the posterior's spread, so the
truth RMSE of two good samplers differs mostly by chance. What samplers differ in is how close
they come to the posterior. FastSLAM 1.0 with many particles (``REFERENCE_PARTICLES``) run
once per episode approximates the posterior mean; the distances of a variant's estimate from
it measure the variant's sampling error:

- ``rmse_pose_ref_m = sqrt(1/K sum_k |p_k - p_ref,k|^2)`` over the K control steps, ``p`` the
  (x, y) of the mean pose [m];
- ``rmse_landmarks_ref_m = sqrt(1/L sum_i |m_i - m_ref,i|^2)`` over the L landmark ids both
  estimates hold [m] (None when a variant's ids are slots of unknown association).

The reference is itself a particle filter with its own Monte Carlo error, which puts a floor
under every distance. R independent runs of it (seeds ``s, s + 1, ...``) pooled by
:func:`pool_references` shrink that error's variance by R and measure it: with ``r_jk`` the
(x, y) of run j after step k and ``rbar_k`` their mean,

- ``s2_k = 1/(R - 1) sum_j |r_jk - rbar_k|^2`` estimates one run's variance ``E|r_k - E r_k|^2``
  without bias, so ``reference_mc_pose_m = sqrt(1/K sum_k s2_k)`` is one run's Monte Carlo
  error (RMS over the steps);
- an estimate independent of the runs has ``E|p_k - rbar_k|^2 = E|p_k - E r_k|^2 + E s2_k / R``,
  so ``msd_pose_post_m2 = 1/K sum_k (|p_k - rbar_k|^2 - s2_k / R)`` estimates the squared
  distance from the reference's expectation without bias (it can come out negative), and
  ``rmse_pose_post_m = sqrt(max(msd, 0))``; the same for the landmarks over the ids the
  estimate shares with the pool (``reference_mc_landmarks_m`` over all the pool's ids).

A run of the reference's own filter (FastSLAM 1.0 with as many particles and its settings)
whose filter seed is one of the reference seeds *is* that reference run, bit for bit; the app
refuses to score it (``testbed.app.reference``). With other particle counts such a run shares
that reference run's first draws (the first step's motion noise of its first M particles);
the streams part from the second step on, as the two draw different numbers of normals.
Filter seeds apart from the reference seeds avoid even that.

The reference's expectation is the posterior mean up to the large filter's own bias (order
1/M, shared by every run of it): pooling removes the reference's variance, not that bias.

Valid only where the filter's noise model is the simulation's (simulated episodes, the
estimator assuming the simulated noise); on recorded data the large filter is no reference.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["REFERENCE_PARTICLES", "PooledReference", "pool_references", "posterior_distances",
           "reference_distances", "reference_variant"]

REFERENCE_PARTICLES = 10_000


def reference_variant(particles: int = REFERENCE_PARTICLES) -> dict:
    """The reference's variant mapping: FastSLAM 1.0, known association, systematic resampling
    at ESS < 0.75 M, weighted map, no soft-computing stages."""
    return {"name": "reference_fastslam1", "proposal": "fastslam1", "particles": int(particles),
            "resampler": "systematic", "resample_policy": "ess", "resample_threshold": 0.75,
            "map_estimate": "weighted", "association": "known", "stages": []}


@dataclass(frozen=True)
class PooledReference:
    """R reference runs pooled (:func:`pool_references`).

    pose : (K, 3) mean (x, y) and circular mean heading [m, m, rad]
    landmark_ids : (L,) the ids every run holds, sorted
    landmarks : (L, 2) their mean positions [m]
    runs : R
    pose_var, landmark_var : (K,), (L,) the unbiased variance ``s2`` of one run's (x, y)
        [m^2] (module docstring); None when R = 1
    """

    pose: np.ndarray
    landmark_ids: np.ndarray
    landmarks: np.ndarray
    runs: int
    pose_var: np.ndarray | None
    landmark_var: np.ndarray | None


def pool_references(poses, ids, landmarks) -> PooledReference:
    """Pool R independent reference runs of one episode.

    Parameters
    ----------
    poses : sequence of R arrays (K, 3) [m, m, rad], the runs' mean poses
    ids : sequence of R arrays (L_j,) int, the runs' landmark ids
    landmarks : sequence of R arrays (L_j, 2) [m]
    """
    if len(poses) == 0 or not len(poses) == len(ids) == len(landmarks):
        raise ValueError(f"pool_references needs R >= 1 runs with poses, ids and landmarks "
                         f"each; got {len(poses)}, {len(ids)}, {len(landmarks)}")
    r = np.stack([np.asarray(p, dtype=float) for p in poses])      # (R, K, 3): shapes checked
    runs = r.shape[0]
    common = np.asarray(ids[0])
    for other in ids[1:]:
        common = np.intersect1d(common, np.asarray(other))
    common = np.unique(common)
    lm = np.stack([_by_id(i, m, common) for i, m in zip(ids, landmarks, strict=True)])
    pose = np.empty(r.shape[1:])
    pose[:, :2] = r[:, :, :2].mean(axis=0)
    pose[:, 2] = np.arctan2(np.sin(r[:, :, 2]).mean(axis=0), np.cos(r[:, :, 2]).mean(axis=0))
    pose_var = landmark_var = None
    if runs > 1:
        pose_var = np.sum((r[:, :, :2] - pose[:, :2]) ** 2, axis=(0, 2)) / (runs - 1)
        landmark_var = np.sum((lm - lm.mean(axis=0)) ** 2, axis=(0, 2)) / (runs - 1)
    return PooledReference(pose, common, lm.mean(axis=0), runs, pose_var, landmark_var)


def _by_id(ids, landmarks, wanted):
    """The rows of ``landmarks`` whose ids are ``wanted`` (each present), in that order."""
    ids = np.asarray(ids)
    order = np.argsort(ids, kind="stable")
    return np.asarray(landmarks, dtype=float).reshape(-1, 2)[order[np.searchsorted(ids[order],
                                                                                  wanted)]]


def posterior_distances(pose_mean, landmark_ids, landmark_mean, ref: PooledReference,
                        ids_are_slots: bool = False) -> dict:
    """:func:`reference_distances` from the pooled reference, and with R >= 2 runs its own
    Monte Carlo error and the distances with it removed (module docstring).

    Returns
    -------
    ``reference_distances``'s keys, ``reference_runs`` (R), and ``reference_mc_pose_m``,
    ``msd_pose_post_m2``, ``rmse_pose_post_m`` with their ``landmarks`` forms (None when R = 1;
    the landmarks' msd and rmse also when no id is shared, their Monte Carlo error when the
    pool holds no landmark).
    """
    out = reference_distances(pose_mean, landmark_ids, landmark_mean, ref.pose,
                              ref.landmark_ids, ref.landmarks, ids_are_slots)
    out["reference_runs"] = int(ref.runs)
    for part in ("pose", "landmarks"):
        out.update({f"reference_mc_{part}_m": None, f"msd_{part}_post_m2": None,
                    f"rmse_{part}_post_m": None})
    if ref.runs < 2:
        return out
    d2 = np.sum((np.asarray(pose_mean, dtype=float)[:, :2] - ref.pose[:, :2]) ** 2, axis=1)
    out["reference_mc_pose_m"] = float(np.sqrt(np.mean(ref.pose_var)))
    _post(out, "pose", d2, ref.pose_var, ref.runs)
    if ref.landmark_var.size:
        # the reference's own error over all its ids, whichever the estimate holds
        out["reference_mc_landmarks_m"] = float(np.sqrt(np.mean(ref.landmark_var)))
    if out["landmarks_ref_common"]:
        common, i, j = np.intersect1d(np.asarray(landmark_ids), ref.landmark_ids,
                                      return_indices=True)
        d = np.asarray(landmark_mean, dtype=float)[i] - ref.landmarks[j]
        _post(out, "landmarks", np.sum(d ** 2, axis=1), ref.landmark_var[j], ref.runs)
    return out


def _post(out: dict, part: str, d2, var, runs: int) -> None:
    msd = float(np.mean(d2 - var / runs))
    out[f"msd_{part}_post_m2"] = msd
    out[f"rmse_{part}_post_m"] = float(np.sqrt(max(msd, 0.0)))


def reference_distances(pose_mean, landmark_ids, landmark_mean, ref_pose, ref_ids, ref_landmarks,
                        ids_are_slots: bool = False) -> dict:
    """Distances of an estimate from the reference's (see the module docstring).

    Parameters
    ----------
    pose_mean, ref_pose : (K, 3) [m, m, rad]
    landmark_ids, ref_ids : (L,), (L_ref,) int
    landmark_mean, ref_landmarks : (L, 2), (L_ref, 2) [m]
    ids_are_slots : the estimate's ids are slot numbers (unknown association): no landmark
        distance

    Returns
    -------
    ``{"rmse_pose_ref_m", "rmse_landmarks_ref_m", "landmarks_ref_common"}``.
    """
    p = np.asarray(pose_mean, dtype=float)[:, :2]
    r = np.asarray(ref_pose, dtype=float)[:, :2]
    if p.shape != r.shape:
        raise ValueError(f"pose estimate {p.shape} and reference {r.shape} differ in steps")
    out = {"rmse_pose_ref_m": float(np.sqrt(np.mean(np.sum((p - r) ** 2, axis=1)))),
           "rmse_landmarks_ref_m": None, "landmarks_ref_common": 0}
    if ids_are_slots:
        return out
    ids = np.asarray(landmark_ids)
    rids = np.asarray(ref_ids)
    common, i, j = np.intersect1d(ids, rids, return_indices=True)
    if common.size:
        d = np.asarray(landmark_mean, float)[i] - np.asarray(ref_landmarks, float)[j]
        out["rmse_landmarks_ref_m"] = float(np.sqrt(np.mean(np.sum(d ** 2, axis=1))))
        out["landmarks_ref_common"] = int(common.size)
    return out
