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

Valid only where the filter's noise model is the simulation's (simulated episodes, the
estimator assuming the simulated noise); on recorded data the large filter is no reference.
"""

from __future__ import annotations

import numpy as np

__all__ = ["REFERENCE_PARTICLES", "reference_distances", "reference_variant"]

REFERENCE_PARTICLES = 10_000


def reference_variant(particles: int = REFERENCE_PARTICLES) -> dict:
    """The reference's variant mapping: FastSLAM 1.0, known association, systematic resampling
    at ESS < 0.75 M, weighted map, no soft-computing stages."""
    return {"name": "reference_fastslam1", "proposal": "fastslam1", "particles": int(particles),
            "resampler": "systematic", "resample_policy": "ess", "resample_threshold": 0.75,
            "map_estimate": "weighted", "association": "known", "stages": []}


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
