"""The ray-cast range-bearing sensor.

A levelled scanner at the axle midpoint, ``mount_height`` above the ground, casts ``n_rays``
horizontal rays of length ``max_range`` spread evenly over ``fov_deg`` around the robot's x axis
(one ``rayTestBatch`` per scan, split into batches of at most 16,384 rays; the robot's own links
are masked out). Occlusion is whatever the physics says: a ray stops at the first body it hits.

Hits are grouped per landmark body; each landmark seen by at least ``min_hits`` rays gives one
observation of its *centre*. For a vertical cylinder the surface normal at a hit points straight
away from the axis, so ``hit - radius * normal`` lies on the axis and its ground projection is
the centre, exactly (:func:`cylinder_centres`). Range and bearing are measured from the robot's
pose to that centre; bearings are counter-clockwise from the robot's x axis, wrapped to
``[-pi, pi)``. Gaussian noise is added from a ``numpy.random.Generator``
(:func:`add_observation_noise`).

Observations of one scan are ordered by true bearing (scan order), never by id, so that an
unknown-association filter cannot read identities from the order.

``max_range`` and ``fov_deg`` bound the *rays*, as a scanner's do: a landmark is seen when its
surface is within them, so a reported centre can lie up to ``landmark_radius`` beyond
``max_range`` and its bearing a little outside ``fov_deg / 2``. The kinematic engine
(:mod:`hybridslam.synthetic`, ``sim.engine=kinematic``) has no surfaces and cuts on the centre.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hybridslam.angles import wrap_angle
from hybridslam.checks import check_choice, check_int, check_number, set_fields

__all__ = [
    "SensorConfig",
    "ASSOCIATIONS",
    "ray_angles",
    "cylinder_centres",
    "range_bearing",
    "rays_near_landmarks",
    "add_observation_noise",
    "scan",
    "MIN_RANGE",
]

ASSOCIATIONS = ("known", "unknown")

#: [m] the smallest range a noisy reading keeps: a range of 0 has no bearing, and an episode
#: refuses one (hybridslam.episode)
MIN_RANGE = 0.05


@dataclass(frozen=True)
class SensorConfig:
    """Ray-cast landmark sensor.

    ``fov_deg`` [deg] is centred on the robot's x axis (180: the forward half-plane).
    ``n_rays`` spread evenly over it: 720 rays over 180 deg are 0.25 deg apart, which puts
    about four rays on a 0.3 m cylinder at 30 m. ``rate_hz`` must divide the control rate
    (5 Hz = every 8 control steps at 40 Hz, as in the reference). ``association``: ``known``
    reports the landmark id, ``unknown`` reports ``-1`` (the true id is kept in
    ``obs_true_id`` either way).
    """

    fov_deg: float = 180.0
    n_rays: int = 720
    max_range: float = 30.0
    rate_hz: float = 5.0
    mount_height: float = 0.8
    min_hits: int = 1
    association: str = "known"

    def __post_init__(self):
        o = "sensor"
        set_fields(
            self,
            fov_deg=check_number(o, "fov_deg", self.fov_deg, lo=0.0, lo_open=True, hi=360.0,
                                 unit="deg"),
            n_rays=check_int(o, "n_rays", self.n_rays, lo=1, hi=1_000_000),
            # a reading below MIN_RANGE is dropped, so a shorter max_range sees nothing
            max_range=check_number(o, "max_range", self.max_range, lo=MIN_RANGE, lo_open=True,
                                   unit="m"),
            rate_hz=check_number(o, "rate_hz", self.rate_hz, lo=0.0, lo_open=True, unit="Hz"),
            mount_height=check_number(o, "mount_height", self.mount_height, lo=0.0,
                                      lo_open=True, unit="m"),
            min_hits=check_int(o, "min_hits", self.min_hits, lo=1),
            association=check_choice(o, "association", self.association, ASSOCIATIONS),
        )


def ray_angles(cfg: SensorConfig) -> np.ndarray:
    """Ray directions relative to the robot's x axis (n_rays,) [rad], cell centres of the FOV."""
    fov = np.radians(cfg.fov_deg)
    return -fov / 2 + (np.arange(cfg.n_rays) + 0.5) * fov / cfg.n_rays


def cylinder_centres(landmark_of_hit, positions, normals, radius):
    """Centre of each cylinder hit, from the hit points and normals.

    Parameters
    ----------
    landmark_of_hit : (H,) int
        Landmark id of each hit (``-1`` for hits on other bodies, which are dropped).
    positions, normals : (H, 3)
        Hit points [m] and unit normals.
    radius : float [m]

    Returns
    -------
    ids : (L,) int
        Each landmark hit, sorted.
    centres : (L, 2) [m]
        Mean of ``(hit - radius * normal)[:2]`` over the landmark's hits.
    counts : (L,) int
        Number of rays that hit it.
    """
    # Cap hits (normal mostly vertical) do not lie on the side surface.
    keep = (landmark_of_hit >= 0) & (np.abs(normals[:, 2]) < 0.5)
    lid = landmark_of_hit[keep]
    if lid.size == 0:
        return np.zeros(0, dtype=np.int64), np.zeros((0, 2)), np.zeros(0, dtype=np.int64)
    axis_points = positions[keep, :2] - radius * normals[keep, :2]
    ids, group, counts = np.unique(lid, return_inverse=True, return_counts=True)
    centres = np.column_stack([
        np.bincount(group, weights=axis_points[:, 0], minlength=ids.size),
        np.bincount(group, weights=axis_points[:, 1], minlength=ids.size),
    ]) / counts[:, None]
    return ids, centres, counts


def range_bearing(pose, points):
    """Range and bearing from ``pose`` (3,) [m, m, rad] to ``points`` (L, 2) [m].

    Returns ``(range (L,) [m], bearing (L,) [rad])``, bearing wrapped, counter-clockwise from
    the robot's x axis.
    """
    d = np.asarray(points, dtype=float) - np.asarray(pose[:2], dtype=float)
    return np.hypot(d[:, 0], d[:, 1]), wrap_angle(np.arctan2(d[:, 1], d[:, 0]) - pose[2])


def add_observation_noise(ranges, bearings, range_std, bearing_std, rng: np.random.Generator):
    """Add Gaussian noise: ``range + N(0, range_std^2)`` (kept >= ``MIN_RANGE``), ``bearing + N(0,
    bearing_std^2)`` wrapped. Draws ``2 L`` normals whether or not the stds are zero, so that
    the random stream does not depend on the noise level."""
    noise = rng.standard_normal((2, ranges.shape[0]))
    r = np.maximum(ranges + range_std * noise[0], MIN_RANGE)
    b = wrap_angle(bearings + bearing_std * noise[1])
    return r, b


# Slack of the ray cull [m]: far above Bullet's collision margin (0.04 m) and round-off, so a
# culled ray could not have touched a landmark.
CULL_SLACK_M = 0.25


def rays_near_landmarks(pose, rel_angles, landmarks, radius, max_range):
    """Indices of the rays that may hit a landmark; the others surely miss and are not cast.

    The scan's rays are horizontal and the world holds nothing else a ray at mount height can
    hit (the ground is below it; the robot is masked out), so a ray can only hit a landmark
    within ``max_range + radius`` whose centre lies within ``asin((radius + slack) / d)`` of
    the ray's direction (``d`` the distance to the centre). Casting only those rays returns
    the same hits, in the same order, as casting all of them: pybullet tests every ray alone.

    Parameters
    ----------
    pose : (3,) [m, m, rad]; rel_angles : (R,) ray directions relative to the heading [rad]
    landmarks : (N, 2) [m]; radius, max_range : [m]

    Returns
    -------
    (R',) int, increasing.
    """
    d = np.asarray(landmarks, dtype=float).reshape(-1, 2) - np.asarray(pose[:2], dtype=float)
    dist = np.hypot(d[:, 0], d[:, 1])
    reach = radius + CULL_SLACK_M
    near = dist < max_range + reach
    if np.any(dist[near] <= reach):  # inside a landmark's slack: every ray may hit it
        return np.arange(rel_angles.size)
    bearing = np.arctan2(d[near, 1], d[near, 0]) - pose[2]
    half = np.arcsin(reach / dist[near])
    off = np.abs(wrap_angle(rel_angles[:, None] - bearing[None, :]))
    return np.flatnonzero(np.any(off <= half[None, :] + 1e-6, axis=1))


def scan(world, pose, cfg: SensorConfig, range_std, bearing_std, rng: np.random.Generator):
    """Take one scan in ``world`` (a :class:`testbed.sim.world.World`) from the true ``pose``.

    Parameters
    ----------
    pose : (3,) [m, m, rad]
        True robot pose (rays start at its position, ``cfg.mount_height`` above the ground).
    range_std : float [m]
    bearing_std : float [rad]

    Returns
    -------
    ranges : (L,) [m]
    bearings : (L,) [rad]
    true_ids : (L,) int
        Ordered by true bearing.
    """
    rel = ray_angles(cfg)
    cast = rays_near_landmarks(pose, rel, world.spec.landmarks, world.spec.landmark_radius,
                               cfg.max_range)
    angles = rel[cast] + pose[2]
    origin = np.array([pose[0], pose[1], cfg.mount_height])
    ray_from = np.broadcast_to(origin, (angles.size, 3))
    ray_to = origin + cfg.max_range * np.column_stack(
        [np.cos(angles), np.sin(angles), np.zeros_like(angles)]
    )
    bodies, positions, normals, _ = world.cast_rays(np.ascontiguousarray(ray_from), ray_to)
    ids, centres, counts = cylinder_centres(
        world.landmark_ids_of(bodies), positions, normals, world.spec.landmark_radius
    )
    seen = counts >= cfg.min_hits
    ids, centres = ids[seen], centres[seen]
    ranges, bearings = range_bearing(pose, centres)
    order = np.argsort(bearings, kind="stable")
    ranges, bearings, ids = ranges[order], bearings[order], ids[order]
    ranges, bearings = add_observation_noise(ranges, bearings, range_std, bearing_std, rng)
    return ranges, bearings, ids
