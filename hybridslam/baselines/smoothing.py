"""Smoothing reference: batch Levenberg-Marquardt over the whole episode with gtsam.

The optional extra ``smoothing`` installs gtsam (``pip install hybridslam[smoothing]``); without
it ``variant=smoothing`` raises :class:`~hybridslam.errors.ConfigError` saying so.

The factor graph, on the same episode and noise the filters see:

* **keyframes**: the pose before step 0 (``x0``, a prior at ``initial_pose`` with the standard
  deviations ``initial_pose_std``, floored at 1e-4, as for every estimator) and the
  pose after every control step with observations;
* **odometry**: between consecutive keyframes a ``BetweenFactorPose2`` whose measurement is the
  relative pose of the integrated odometry (the filters' noise-free motion model) and whose
  covariance is the linearised motion covariance accumulated over the steps between them
  (:func:`~hybridslam.baselines.dead_reckoning.motion_covariance_path`), rotated into the body
  frame of the later keyframe (gtsam's tangent space), plus ``1e-6`` m^2 on the lateral axis
  (1 mm): the ``[v, omega]`` noise gives no lateral spread over a straight or stationary
  interval, and without it gtsam's Marginals find Victoria Park indeterminate. The forward
  and heading axes get only ``1e-12`` (a zero-length interval has no spread at all); until
  2026-12-22 all three axes got ``1e-6``, more than the filters' model where the motion noise
  is small (Victoria Park's path moved by 0.11 m RMS, MRCLAM's by at most 5 mm);
* **observations**: a ``BearingRangeFactor2D`` per observation, covariance ``observation_cov``.

Solvers: ``incremental`` (the default) runs ISAM2 over the keyframes in time order, each new
keyframe seeded from its predecessor's estimate and each new landmark from its first sighting,
then polishes with batch Levenberg-Marquardt; ``batch`` starts Levenberg-Marquardt from dead
reckoning, which on long runs with large loops (Victoria Park) stops in a poor local minimum
(2 x error / dof about 400 after 100 iterations, against 0.67 incremental). The optimum is a
MAP estimate of the whole path and map (no filter approximations, but the same models and
assumed noise), so it is the reference the filters' maps are compared with where no ground
truth exists.

Outputs at every control step: between keyframes the pose is the previous optimised keyframe
composed with the integrated odometry since it. Covariances are gtsam ``Marginals`` of the
keyframes (rotated from the body to the world frame), grown by the motion covariance between
keyframes; ``covariances: none`` skips the marginals and reports NaN covariances (NEES then
undefined), as does a failure of the marginals (``extras['covariances']`` says which).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, fields

import numpy as np

from ..angles import wrap_angle
from ..checks import check_choice, check_int, check_number
from ..errors import ConfigError
from ..models.observation import inverse_observation
from ..readings import episode_cov_scale
from .common import (
    COMMON_KEYS,
    assumed_noise,
    baseline_result,
    check_spec,
    initial_pose_cov,
    scan_bounds,
)
from .dead_reckoning import dead_reckoning, motion_covariance_path

INSTALL_HINT = "pip install hybridslam[smoothing]  (or: pip install gtsam)"
# [m^2, m^2, rad^2] added to every between-factor covariance in the later keyframe's frame:
# the lateral axis is the one the [v, omega] noise leaves singular; the others only need to
# stay positive where an interval has no duration
_FLOOR = np.diag([1e-12, 1e-6, 1e-12])
_PRIOR_SIGMA = 1e-4  # [m, m, rad] the prior's floor (gtsam needs a positive sigma)


def import_gtsam():
    """The ``gtsam`` module, or a ConfigError that says how to install it."""
    try:
        import gtsam
    except ImportError as err:
        raise ConfigError(
            f"variant kind 'smoothing' needs the optional dependency gtsam, which is not "
            f"installed ({err}); install it with: {INSTALL_HINT}"
        ) from err
    return gtsam


def _rot3(theta):
    """blockdiag(R(theta), 1) for angles (...,): (..., 3, 3)."""
    c, s = np.cos(theta), np.sin(theta)
    out = np.zeros(np.shape(theta) + (3, 3))
    out[..., 0, 0], out[..., 0, 1], out[..., 1, 0], out[..., 1, 1] = c, -s, s, c
    out[..., 2, 2] = 1.0
    return out


def relative_pose(a, b):
    """``a^-1 b`` for poses (..., 3): b in the frame of a [m, m, rad]."""
    d = b[..., :2] - a[..., :2]
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = c * d[..., 0] + s * d[..., 1]
    out[..., 1] = -s * d[..., 0] + c * d[..., 1]
    out[..., 2] = wrap_angle(b[..., 2] - a[..., 2])
    return out


def compose_pose(a, rel):
    """``a rel`` for poses (..., 3)."""
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    out = np.empty(np.broadcast_shapes(a.shape, rel.shape))
    out[..., 0] = a[..., 0] + c * rel[..., 0] - s * rel[..., 1]
    out[..., 1] = a[..., 1] + s * rel[..., 0] + c * rel[..., 1]
    out[..., 2] = wrap_angle(a[..., 2] + rel[..., 2])
    return out


@dataclass(frozen=True)
class SmoothingOptions:
    """The smoothing baseline's own keys of a variant mapping.

    solver : ``incremental`` (ISAM2 over the keyframes in time order, then Levenberg-Marquardt
        from its estimate) or ``batch`` (Levenberg-Marquardt from dead reckoning)
    max_iterations : of Levenberg-Marquardt
    covariances : ``marginals`` (gtsam Marginals) or ``none`` (NaN, NEES undefined)
    robust : ``none`` (Gaussian observation factors: the MAP of the filters' own model) or
        ``huber`` (a Huber kernel on every bearing-range factor, ``huber_k`` standard
        deviations: a misread bearing then costs linearly, not quadratically; a robust
        optimum, no longer the filters' model)
    huber_k : the Huber threshold in whitened units (standard deviations)
    """

    solver: str = "incremental"
    max_iterations: int = 100
    covariances: str = "marginals"
    robust: str = "none"
    huber_k: float = 3.0

    def __post_init__(self):
        where = "variant"
        check_choice(where, "solver", self.solver, ("incremental", "batch"))
        check_choice(where, "covariances", self.covariances, ("marginals", "none"))
        check_choice(where, "robust", self.robust, ("none", "huber"))
        object.__setattr__(self, "max_iterations",
                           check_int(where, "max_iterations", self.max_iterations, lo=1))
        object.__setattr__(self, "huber_k", check_number(where, "huber_k", self.huber_k,
                                                         lo=0.0, lo_open=True))


SMOOTHING_KEYS = frozenset(f.name for f in fields(SmoothingOptions))


def _prior_noise(gtsam, x0, cov):
    """The start pose's prior as gtsam's noise model. ``initial_pose_std`` is in the world
    frame, as every estimator reads it; a ``Pose2`` prior's error is in the body frame, so an
    anisotropic position std is turned by the start heading (an isotropic one is the same in
    both frames and stays the diagonal model)."""
    sigmas = np.maximum(np.sqrt(np.diag(cov)), _PRIOR_SIGMA)
    if sigmas[0] == sigmas[1]:
        return gtsam.noiseModel.Diagonal.Sigmas(sigmas)
    c, s = np.cos(x0[2]), np.sin(x0[2])
    turn = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return gtsam.noiseModel.Gaussian.Covariance(turn.T @ np.diag(sigmas**2) @ turn)


def run_smoothing(episode, spec, seed: int = 0):
    """``kind: smoothing`` -> :class:`~hybridslam.result.RunResult` (see the module doc).

    Extra keys: ``solver`` (``incremental``: ISAM2 over the keyframes in time order, then
    Levenberg-Marquardt from its estimate; ``batch``: Levenberg-Marquardt from dead reckoning),
    ``max_iterations`` (100, of Levenberg-Marquardt), ``covariances`` (``marginals`` | ``none``).
    """
    t_start = time.perf_counter()
    where = "variant"
    spec = check_spec(spec, COMMON_KEYS | SMOOTHING_KEYS, where)
    options = SmoothingOptions(**{k: spec[k] for k in SMOOTHING_KEYS if k in spec})
    solver, cov_mode, max_iter = options.solver, options.covariances, options.max_iterations
    gtsam = import_gtsam()
    if np.any(episode.obs_id < 0):
        raise ConfigError(f"{where}: smoothing needs known association, but the episode has "
                          "observations with obs_id -1")
    odo_cov, obs_cov = assumed_noise(spec, episode, where)
    t0 = time.perf_counter()

    # dead reckoning: initial values, relative motions and their covariances
    K = episode.n_steps
    x0 = np.asarray(episode.initial_pose, dtype=float)
    scale = episode_cov_scale(episode)  # bridged odometry steps, or None
    dr, _ = dead_reckoning(x0, episode.odometry, episode.control_dt, odo_cov)
    dr_all = np.vstack([x0[None], dr])  # row k + 1 is the pose after step k
    scans = scan_bounds(episode.obs_step)
    key_step = np.array([-1] + [k for k, _, _ in scans], dtype=np.int64)
    # per step: the last keyframe at or before it, and the covariance grown since it
    owner = np.searchsorted(key_step, np.arange(K), side="right") - 1
    grown = np.zeros((K, 3, 3))
    phi_u = np.zeros((K, 3))
    for i in range(len(key_step)):
        lo = key_step[i] + 1
        hi = key_step[i + 1] + 1 if i + 1 < len(key_step) else K
        if hi > lo:
            grown[lo:hi], phi_u[lo:hi] = motion_covariance_path(
                dr_all[lo:hi], episode.odometry[lo:hi], episode.control_dt[lo:hi], odo_cov,
                cov_scale=None if scale is None else scale[lo:hi])

    X, L = gtsam.symbol_shorthand.X, gtsam.symbol_shorthand.L
    prior = gtsam.PriorFactorPose2(X(0), gtsam.Pose2(*x0),
                                   _prior_noise(gtsam, x0, initial_pose_cov(spec, where)))
    # gtsam orders bearing before range
    br_noise = gtsam.noiseModel.Gaussian.Covariance(np.asarray(obs_cov)[::-1, ::-1].copy())
    if options.robust == "huber":
        br_noise = gtsam.noiseModel.Robust.Create(
            gtsam.noiseModel.mEstimator.Huber.Create(options.huber_k), br_noise)
    slot_of_id: dict[int, int] = {}
    z = np.stack([episode.obs_range, episode.obs_bearing], axis=1)
    # per keyframe i >= 1: its factors, its odometry from keyframe i-1, landmarks it starts
    frames = []
    for i, (k, lo, hi) in enumerate(scans, start=1):
        a, b = dr_all[key_step[i - 1] + 1], dr_all[k + 1]
        rb = _rot3(-b[2])  # world -> body frame of the later keyframe
        noise = rb @ grown[k] @ rb.T + _FLOOR
        rel = relative_pose(a, b)
        factors = [gtsam.BetweenFactorPose2(X(i - 1), X(i), gtsam.Pose2(*rel),
                                            gtsam.noiseModel.Gaussian.Covariance(noise))]
        starts = []
        for row in range(lo, hi):
            lid = int(episode.obs_id[row])
            if lid not in slot_of_id:
                slot_of_id[lid] = len(slot_of_id)
                starts.append((slot_of_id[lid], z[row]))
            factors.append(gtsam.BearingRangeFactor2D(
                X(i), L(slot_of_id[lid]), gtsam.Rot2(z[row, 1]), z[row, 0], br_noise))
        frames.append((factors, rel, starts))

    def seed_frame(values, i, pose, starts):
        values.insert(X(i), gtsam.Pose2(*pose))
        for slot, zr in starts:
            values.insert(L(slot), gtsam.Point2(*inverse_observation(pose, zr)))

    graph = gtsam.NonlinearFactorGraph()
    graph.add(prior)
    for factors, _, _ in frames:
        for f in factors:
            graph.add(f)
    initial = gtsam.Values()
    if solver == "batch":
        # initial values from dead reckoning
        initial.insert(X(0), gtsam.Pose2(*x0))
        for i, (_, _, starts) in enumerate(frames, start=1):
            seed_frame(initial, i, dr_all[key_step[i] + 1], starts)
    else:
        # ISAM2 over the keyframes in time order, each new one seeded from the estimate of
        # its predecessor; the batch optimiser then polishes the result
        isam_params = gtsam.ISAM2Params()
        isam_params.setFactorization("QR")  # Cholesky fails on nearly singular steps
        isam = gtsam.ISAM2(isam_params)
        first = gtsam.NonlinearFactorGraph()
        first.add(prior)
        start_values = gtsam.Values()
        start_values.insert(X(0), gtsam.Pose2(*x0))
        isam.update(first, start_values)
        last = x0
        for i, (factors, rel, starts) in enumerate(frames, start=1):
            new_graph = gtsam.NonlinearFactorGraph()
            for f in factors:
                new_graph.add(f)
            new_values = gtsam.Values()
            guess = compose_pose(last, rel)
            seed_frame(new_values, i, guess, starts)
            isam.update(new_graph, new_values)
            p = isam.calculateEstimatePose2(X(i))
            last = np.array([p.x(), p.y(), p.theta()])
        initial = isam.calculateEstimate()
    params = gtsam.LevenbergMarquardtParams()
    params.setMaxIterations(int(max_iter))
    optimizer = gtsam.LevenbergMarquardtOptimizer(graph, initial, params)
    result = optimizer.optimize()

    keys = np.array([[result.atPose2(X(i)).x(), result.atPose2(X(i)).y(),
                      result.atPose2(X(i)).theta()] for i in range(len(key_step))])
    n_lm = len(slot_of_id)
    lm_mean = np.array([result.atPoint2(L(n)) for n in range(n_lm)]).reshape(n_lm, 2)
    # between keyframes: the optimised keyframe composed with the odometry since it
    rel = relative_pose(dr_all[key_step[owner] + 1], dr)
    poses = compose_pose(keys[owner], rel)
    cov_source = cov_mode
    marginals = None
    if cov_mode == "marginals":
        try:
            marginals = gtsam.Marginals(graph, result)
            key_cov = np.array([marginals.marginalCovariance(X(i))
                                for i in range(len(key_step))])
            lm_cov = np.array([marginals.marginalCovariance(L(n)) for n in range(n_lm)])
        except RuntimeError:
            # gtsam's Cholesky reports a nearly singular system as indeterminate (when the
            # marginals are formed or only when one is read, e.g. a landmark seen once from
            # kilometres away): the estimate stands, its covariances are left undefined (NaN)
            # rather than failing the run
            marginals = None
            cov_source = "failed: gtsam Marginals found the system indeterminate"
    if marginals is not None:
        key_cov = _rot3(keys[:, 2]) @ key_cov @ np.swapaxes(_rot3(keys[:, 2]), 1, 2)
        # the motion covariance was grown along the dead-reckoned path: turn it onto the
        # optimised one, and transport the keyframe's covariance along the steps since it
        turn = _rot3(keys[owner, 2] - dr_all[key_step[owner] + 1, 2])
        phi = np.broadcast_to(np.eye(3), (K, 3, 3)).copy()
        phi[:, :, 2] += phi_u
        at_key = np.swapaxes(turn, 1, 2) @ key_cov[owner] @ turn
        pose_cov = turn @ (grown + phi @ at_key @ np.swapaxes(phi, 1, 2)) @ np.swapaxes(turn, 1, 2)
        is_key = key_step[owner] == np.arange(K)
        pose_cov[is_key] = key_cov[owner[is_key]]
    else:
        pose_cov = np.full((K, 3, 3), np.nan)
        lm_cov = np.full((n_lm, 2, 2), np.nan)
    wall = time.perf_counter() - t0
    extras = {
        "solver": solver,
        "covariances": cov_source,
        "keyframes": int(len(key_step)),
        "lm_iterations": int(optimizer.iterations()),
        # at the optimiser's start: dead reckoning (batch) or the ISAM2 estimate (incremental)
        "graph_error_initial": float(graph.error(initial)),
        "graph_error_final": float(graph.error(result)),
        # residual dimensions minus unknowns: 2 * error / dof near 1 if the noise is right
        "graph_dof": int(3 + 3 * (len(key_step) - 1) + 2 * episode.n_observations
                         - 3 * len(key_step) - 2 * len(slot_of_id)),
    }
    ids = np.array(sorted(slot_of_id, key=slot_of_id.get), dtype=np.int64)
    return baseline_result(
        spec.get("name", "smoothing"), seed, poses, pose_cov, key_step[1:], ids, lm_mean,
        lm_cov.reshape(n_lm, 2, 2), wall, time.perf_counter() - t_start, extras,
    )
