"""A kinematic scenario generator in pure numpy: point landmarks, a waypoint loop, white noise.

It produces an :class:`~hybridslam.episode.Episode` whose noise is exactly the filters' model
(the measured odometry is the true ``[v, omega]`` plus ``N(0, odometry_cov)`` each step; the
observations are the true range and bearing plus ``N(0, observation_cov)``), which makes it the
reference scenario for the library's own tests and benchmarks. The physics testbed lives in
``testbed``.
"""

from __future__ import annotations

import numpy as np

from .angles import wrap_angle
from .episode import Episode
from .models.motion import unicycle_step
from .models.observation import predict_observation


def square_world(n_landmarks: int, size: float, rng: np.random.Generator):
    """Landmarks uniform in a square of side ``size`` [m] around a square waypoint loop."""
    half = size / 2.0
    landmarks = rng.uniform(-half, half, size=(n_landmarks, 2))
    c = 0.6 * half
    waypoints = np.array([[c, -c], [c, c], [-c, c], [-c, -c]])
    return landmarks, waypoints


def simulate_episode(
    landmarks,
    waypoints,
    rng: np.random.Generator,
    loops: int = 1,
    speed: float = 3.0,
    control_dt: float = 0.025,
    observe_every: int = 8,
    max_range: float = 30.0,
    fov: float = np.pi,
    max_turn_rate: float = 0.3490658503988659,  # 20 deg/s
    at_waypoint: float = 2.0,
    odometry_std=(0.3, 0.05235987755982988),  # 0.3 m/s, 3 deg/s
    observation_std=(0.1, 0.017453292519943295),  # 0.1 m, 1 deg
    initial_pose=(0.0, 0.0, 0.0),
    max_steps: int = 200_000,
) -> Episode:
    """Drive a waypoint loop and return the episode with ground truth.

    Parameters
    ----------
    landmarks : (N, 2) [m]; waypoints : (W, 2) [m]
    rng : numpy.random.Generator
    speed : [m/s]; control_dt : [s]; observe_every : control steps per observation
    max_range : [m]; fov : full field of view [rad], centred on the heading
    max_turn_rate : [rad/s]; at_waypoint : [m]
    odometry_std : ``[v, omega]`` standard deviations [m/s, rad/s]
    observation_std : ``[range, bearing]`` standard deviations [m, rad]
        (zero: no noise; the recorded covariances are then floored at 1e-12)
    """
    landmarks = np.asarray(landmarks, dtype=float)
    waypoints = np.asarray(waypoints, dtype=float)
    # the recorded covariances are floored at (1e-6)^2, as the physics testbed's, so that a
    # noise-free episode (zero std) still records positive definite ones
    odometry_cov = np.diag(np.maximum(np.square(odometry_std), 1e-12))
    observation_cov = np.diag(np.maximum(np.square(observation_std), 1e-12))
    pose = np.asarray(initial_pose, dtype=float)
    truth, odo, obs = [], [], []
    target, loop = 0, 0
    for k in range(max_steps):
        d = waypoints[target] - pose[:2]
        if np.hypot(*d) < at_waypoint:
            target += 1
            if target == len(waypoints):
                target, loop = 0, loop + 1
                if loop == loops:
                    break
            d = waypoints[target] - pose[:2]
        heading_error = wrap_angle(np.arctan2(d[1], d[0]) - pose[2])
        omega = np.clip(heading_error / control_dt, -max_turn_rate, max_turn_rate)
        pose = unicycle_step(pose, speed, omega, control_dt)
        truth.append(pose)
        odo.append([speed, omega])
        if (k + 1) % observe_every == 0:
            z = predict_observation(pose, landmarks)
            seen = np.flatnonzero((z[:, 0] < max_range) & (np.abs(z[:, 1]) <= fov / 2))
            for j in seen:
                obs.append((k, z[j, 0], z[j, 1], j))
    K = len(truth)
    odometry = np.asarray(odo) + rng.standard_normal((K, 2)) * np.asarray(odometry_std)
    obs = np.asarray(obs, dtype=float).reshape(-1, 4)
    noise = rng.standard_normal((len(obs), 2)) * np.asarray(observation_std)
    return Episode(
        control_t=control_dt * np.arange(1, K + 1),
        control_dt=np.full(K, control_dt),
        odometry=odometry,
        obs_step=obs[:, 0].astype(np.int64),
        obs_range=np.abs(obs[:, 1] + noise[:, 0]),
        obs_bearing=wrap_angle(obs[:, 2] + noise[:, 1]),
        obs_id=obs[:, 3].astype(np.int64),
        initial_pose=np.asarray(initial_pose, dtype=float),
        truth_pose=np.asarray(truth),
        landmark_ids=np.arange(len(landmarks)),
        landmarks=landmarks,
        odometry_cov=odometry_cov,
        observation_cov=observation_cov,
        obs_true_id=obs[:, 3].astype(np.int64),
        meta={"source": "hybridslam.synthetic", "loops": loops},
    )
