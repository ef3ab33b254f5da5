"""The ray-cast sensor: geometry, occlusion, field of view, noise, self-exclusion."""

import numpy as np
import pytest

from hybridslam.angles import wrap_angle
from hybridslam.errors import ConfigError
from testbed.sim.robot import RobotConfig
from testbed.sim.sensor import (
    MIN_RANGE,
    SensorConfig,
    add_observation_noise,
    cylinder_centres,
    range_bearing,
    ray_angles,
    scan,
)
from testbed.sim.world import World
from testbed.sim.worlds import load_world

POSE = [1.0, 2.0, 0.4]
# Landmark 1 hides behind landmark 0 (same bearing, farther); 3 is behind the robot;
# 4 is out of range (38 m).
LANDMARKS = np.array([
    [1.0 + 6 * np.cos(0.4), 2.0 + 6 * np.sin(0.4)],
    [1.0 + 12 * np.cos(0.4), 2.0 + 12 * np.sin(0.4)],
    [1.0 + 10 * np.cos(1.3), 2.0 + 10 * np.sin(1.3)],
    [1.0 - 8.0, 2.0],
    [1.0 + 38 * np.cos(-0.5), 2.0 + 38 * np.sin(-0.5)],
    [1.0 + 25 * np.cos(-0.9), 2.0 + 25 * np.sin(-0.9)],
])


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    spec = load_world({"name": "sensor", "landmarks": LANDMARKS.tolist(),
                       "waypoints": [[30.0, 0.0]], "start_pose": POSE})
    w = World()
    w.build(spec, RobotConfig(), tmp_path_factory.mktemp("urdf"))
    w.settle(0.5)
    yield w
    w.close()


def _truth(pose, ids):
    return range_bearing(pose, LANDMARKS[ids])


def test_cylinder_centre_from_hits_and_normals_is_exact():
    rng = np.random.default_rng(0)
    centre, radius = np.array([3.0, -2.0]), 0.4
    phi = rng.uniform(-1.0, 1.0, size=5)
    normals = np.column_stack([np.cos(phi), np.sin(phi), np.zeros(5)])
    hits = np.column_stack([centre + radius * normals[:, :2], rng.uniform(0, 2, 5)])
    ids, centres, counts = cylinder_centres(np.array([7, 7, -1, 7, 7]), hits, normals, radius)
    assert ids.tolist() == [7] and counts.tolist() == [4]
    np.testing.assert_allclose(centres[0], centre, atol=1e-12)


@pytest.mark.sim
def test_zero_noise_scan_matches_the_geometry(world):
    pose = world.robot_pose()
    ranges, bearings, ids = scan(world, pose, SensorConfig(), 0.0, 0.0, np.random.default_rng(0))
    true_r, true_b = _truth(pose, ids)
    assert np.max(np.abs(ranges - true_r)) < 0.01
    assert np.max(np.abs(wrap_angle(bearings - true_b))) < np.radians(0.05)
    # Scan order is by bearing, not by id.
    assert np.all(np.diff(bearings) >= 0)
    # 0, 2 and 5 are visible; 1 is occluded by 0, 3 is behind, 4 is beyond 30 m.
    assert sorted(ids.tolist()) == [0, 2, 5]


@pytest.mark.sim
def test_full_circle_and_longer_range_see_more(world):
    pose = world.robot_pose()
    rng = np.random.default_rng(0)
    _, _, ids = scan(world, pose, SensorConfig(fov_deg=360.0, n_rays=1440), 0, 0, rng)
    assert sorted(ids.tolist()) == [0, 2, 3, 5]
    _, _, ids = scan(world, pose, SensorConfig(max_range=45.0, n_rays=2000), 0, 0, rng)
    assert sorted(ids.tolist()) == [0, 2, 4, 5]


@pytest.mark.sim
def test_noise_residuals_have_the_configured_std(world):
    pose = world.robot_pose()
    rng = np.random.default_rng(42)
    range_std, bearing_std = 0.1, np.radians(1.0)
    dr, db = [], []
    for _ in range(300):
        ranges, bearings, ids = scan(world, pose, SensorConfig(), range_std, bearing_std, rng)
        true_r, true_b = _truth(pose, ids)
        dr.append(ranges - true_r)
        db.append(wrap_angle(bearings - true_b))
    dr, db = np.concatenate(dr), np.concatenate(db)
    assert dr.size == 900
    assert abs(dr.mean()) < 0.02 and abs(db.mean()) < np.radians(0.2)
    assert np.std(dr) == pytest.approx(range_std, rel=0.1)
    assert np.std(db) == pytest.approx(bearing_std, rel=0.1)


@pytest.mark.sim
def test_noisy_ranges_near_the_sensor_stay_readable():
    # a reading pushed below zero by its noise was clamped to exactly 0, a range with no
    # bearing that the episode then refused
    rng = np.random.default_rng(0)
    near = np.full(2000, 0.3)
    r, b = add_observation_noise(near, np.zeros(2000), 0.5, 0.01, rng)
    assert (r == MIN_RANGE).sum() > 100 and r.min() == MIN_RANGE
    far = np.linspace(5.0, 10.0, 50)
    r_far, _ = add_observation_noise(far, np.zeros(50), 0.1, 0.01, np.random.default_rng(1))
    noise = np.random.default_rng(1).standard_normal((2, 50))
    np.testing.assert_array_equal(r_far, far + 0.1 * noise[0])  # far ranges untouched


def test_rays_ignore_the_robots_own_links(world):
    # At wheel-centre height a full circle of rays crosses both wheels and the chassis.
    pose = world.robot_pose()
    cfg = SensorConfig(fov_deg=360.0, n_rays=360, mount_height=0.3)
    angles = ray_angles(cfg) + pose[2]
    origin = np.array([pose[0], pose[1], 0.3])
    ends = origin + 5.0 * np.column_stack([np.cos(angles), np.sin(angles), np.zeros(360)])
    bodies, *_ = world.cast_rays(np.tile(origin, (360, 1)), ends)
    assert world.robot_id not in bodies.tolist()


@pytest.mark.sim
def test_large_scans_are_split_into_batches(world):
    pose = world.robot_pose()
    rng = np.random.default_rng(0)
    ranges, _, ids = scan(world, pose, SensorConfig(n_rays=40000), 0, 0, rng)
    true_r, _ = _truth(pose, ids)
    assert sorted(ids.tolist()) == [0, 2, 5]
    assert np.max(np.abs(ranges - true_r)) < 0.01


@pytest.mark.parametrize(
    "kwargs, key",
    [({"fov_deg": 0}, "fov_deg"), ({"fov_deg": 400}, "fov_deg"), ({"n_rays": 0}, "n_rays"),
     ({"max_range": -1}, "max_range"), ({"max_range": 0.04}, r"max_range.*> 0\.05"),
     ({"association": "oracle"}, "association")],
)
def test_bad_sensor_config_names_the_key(kwargs, key):
    with pytest.raises(ConfigError, match=key):
        SensorConfig(**kwargs)


def test_culled_rays_would_have_missed(world):
    """Casting only the rays near a landmark finds every hit that casting all rays finds,
    on the same rays, with the same points (at poses far from, near and inside the slack of a
    landmark, and over the full circle)."""
    from testbed.sim.sensor import rays_near_landmarks

    spec = world.spec
    poses = [np.array(POSE), np.array([6.5, 5.5, -2.0]), np.array([-3.0, 2.2, 0.1]),
             np.array([LANDMARKS[0, 0] + 0.4, LANDMARKS[0, 1], 1.0])]
    for fov in (180.0, 360.0):
        cfg = SensorConfig(fov_deg=fov, n_rays=1440)
        rel = ray_angles(cfg)
        for pose in poses:
            angles = rel + pose[2]
            origin = np.array([pose[0], pose[1], cfg.mount_height])
            to = origin + cfg.max_range * np.column_stack(
                [np.cos(angles), np.sin(angles), np.zeros_like(angles)])
            frm = np.broadcast_to(origin, to.shape).copy()
            bodies, pos, _, rays = world.cast_rays(frm, to)
            keep = rays_near_landmarks(pose, rel, spec.landmarks, spec.landmark_radius,
                                       cfg.max_range)
            assert keep.size < rel.size or pose is poses[-1]
            assert np.isin(rays, keep).all(), "a culled ray hit something"
            b2, pos2, _, r2 = world.cast_rays(frm[keep], to[keep])
            np.testing.assert_array_equal(keep[r2], rays)
            np.testing.assert_array_equal(b2, bodies)
            np.testing.assert_array_equal(pos2, pos)
