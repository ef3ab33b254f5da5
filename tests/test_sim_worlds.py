"""World files, random worlds, and the errors they raise."""

import numpy as np
import pytest

from hybridslam.errors import ConfigError
from testbed.app.paths import world_names, world_path
from testbed.sim.robot import RobotConfig
from testbed.sim.world import World
from testbed.sim.worlds import _segment_distance, load_world, world_to_yaml


def test_the_three_world_files_load():
    assert {"webmap", "simple", "random"} <= set(world_names())
    web = load_world(world_path("webmap"))
    assert web.landmarks.shape == (35, 2) and web.waypoints.shape == (17, 2)
    assert web.loops == 2
    np.testing.assert_array_equal(web.landmark_ids, np.arange(35))
    np.testing.assert_allclose(web.landmarks[0], [2.992212, -25.700935])
    np.testing.assert_allclose(web.landmarks[-1], [48.175670, 57.997879])
    np.testing.assert_allclose(web.waypoints[0], [12.649533, -41.588785])
    np.testing.assert_allclose(web.waypoints[-1], [-17.568536, -51.557632])
    np.testing.assert_array_equal(web.start_pose, [0.0, 0.0, 0.0])
    simple = load_world(world_path("simple"))
    assert simple.landmarks.shape == (3, 2) and simple.waypoints.shape == (4, 2)


def test_a_hydra_style_mapping_loads():
    spec = load_world({"name": "m", "landmarks": [[1, 2], [3, 4]], "waypoints": [[5, 0]]})
    assert spec.name == "m" and spec.source == "<mapping>"
    assert spec.loops == 1 and spec.landmark_radius == 0.3
    np.testing.assert_array_equal(spec.landmarks, [[1, 2], [3, 4]])


def test_random_world_is_seeded_and_keeps_its_route_clear():
    a = load_world(world_path("random"), n_landmarks=1000, seed=5)
    b = load_world(world_path("random"), n_landmarks=1000, seed=5)
    c = load_world(world_path("random"), n_landmarks=1000, seed=6)
    assert a.landmarks.shape == (1000, 2)
    np.testing.assert_array_equal(a.landmarks, b.landmarks)
    np.testing.assert_array_equal(a.waypoints, b.waypoints)
    assert not np.allclose(a.landmarks, c.landmarks)
    route = np.vstack([a.start_pose[:2], a.waypoints, a.waypoints[:1]])
    assert _segment_distance(a.landmarks, route).min() >= a.generator["clearance"]
    d = np.linalg.norm(a.landmarks[:, None] - a.landmarks[None], axis=2)
    np.fill_diagonal(d, np.inf)
    assert d.min() >= a.generator["min_separation"]
    half = np.asarray(a.generator["area"]) / 2
    assert np.all(np.abs(a.landmarks) <= half)


def test_density_rescales_the_area():
    spec = load_world(world_path("random"), n_landmarks=50, density=0.01)
    area = spec.generator["area"]
    assert area[0] * area[1] == pytest.approx(50 / 0.01)


def test_world_to_yaml_round_trips(tmp_path):
    spec = load_world(world_path("random"), n_landmarks=40, seed=2)
    path = tmp_path / "edited.yaml"
    path.write_text(world_to_yaml(spec))
    back = load_world(path)
    assert back.name == "random" and back.generator is None
    np.testing.assert_allclose(back.landmarks, spec.landmarks, atol=1e-6)
    np.testing.assert_allclose(back.waypoints, spec.waypoints, atol=1e-6)
    assert back.loops == spec.loops
    assert back.goals is None


def test_world_to_yaml_keeps_the_goals(tmp_path):
    for name in ("webmap", "forest"):  # given goals, generated goals
        spec = load_world(world_path(name))
        assert spec.goals is not None
        path = tmp_path / f"{name}.yaml"
        path.write_text(world_to_yaml(spec))
        np.testing.assert_allclose(load_world(path).goals, spec.goals, atol=1e-6)


@pytest.mark.parametrize(
    "text, match",
    [
        ("landmarks: [[0, 0]]\nwaypoints: [[1, 1]]\nlandmark_raduis: 1\n", "'landmark_raduis'"),
        ("landmarks: [[0, 0]]\n", "'waypoints'"),
        ("landmarks: [[0, 0, 1]]\nwaypoints: [[1, 1]]\n", "'landmarks'.*shape \\(1, 3\\)"),
        ("landmarks: [[0, 0]]\nwaypoints: [[1, 1]]\nloops: 0\n", "loops must be >= 1"),
        ("landmarks: [[0, 0]]\nwaypoints: [[1, 1]]\nn_landmarks: 4\n", "not both"),
        ("landmarks: [[0, 0]]\nwaypoints: [[1, 1]]\nlandmark_radius: -1\n", "landmark_radius"),
        ("waypoints: [[1, 1]]\n", "'n_landmarks'"),
        ("- just a list\n", "YAML mapping"),
        ("landmarks: [[0, 0]\n", "not valid YAML"),
    ],
)
def test_bad_world_files_name_the_key_and_the_file(tmp_path, text, match):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=match) as info:
        load_world(path)
    assert "bad.yaml" in str(info.value)


def test_unknown_world_name_lists_the_known_ones():
    with pytest.raises(ConfigError, match="webmap"):
        world_path("no_such_world")


def test_crowded_random_world_is_a_clear_error():
    with pytest.raises(ConfigError, match="cannot place"):
        load_world(world_path("random"), n_landmarks=500, area=[20.0, 20.0])


@pytest.mark.sim
def test_a_1000_landmark_world_builds_with_mapped_ids(tmp_path):
    spec = load_world(world_path("random"), n_landmarks=1000, seed=1)
    with World() as w:
        w.build(spec, RobotConfig(), tmp_path)
        assert w.landmark_bodies.shape == (1000,)
        assert np.unique(w.landmark_bodies).size == 1000
        np.testing.assert_array_equal(w.landmark_ids_of(w.landmark_bodies), spec.landmark_ids)
        assert w.landmark_ids_of(np.array([w.robot_id, w.ground_id, -1])).tolist() == [-1] * 3
        # Each landmark stands where the spec says.
        import pybullet as pb

        pos = [pb.getBasePositionAndOrientation(int(b), physicsClientId=w.client)[0]
               for b in w.landmark_bodies[[0, 499, 999]]]
        np.testing.assert_allclose(np.asarray(pos)[:, :2], spec.landmarks[[0, 499, 999]])


def test_load_world_takes_a_path_not_a_name(tmp_path, monkeypatch):
    """The simulation never looks names up in the config tree: that is the app's job."""
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ConfigError, match="world file 'simple' does not exist"):
        load_world("simple")
    assert load_world(world_path("simple")).source.endswith("conf/world/simple.yaml")
