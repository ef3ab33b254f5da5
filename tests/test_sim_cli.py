"""hybridslam-world: PNGs and an editable YAML that loads back as a world."""

import numpy as np
import pytest

from testbed.app.paths import world_path
from testbed.app.world_cli import main
from testbed.sim.worlds import load_world


@pytest.mark.sim
def test_cli_renders_a_random_world_and_writes_loadable_yaml(tmp_path, capsys):
    out, yaml_path = tmp_path / "pictures", tmp_path / "worlds" / "forest.yaml"
    code = main(["random", "--n-landmarks", "60", "--seed", "4", "--out", str(out),
                 "--write-yaml", str(yaml_path)])
    assert code == 0
    for name in ("random_map.png", "random_camera.png"):
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    printed = capsys.readouterr().out
    assert str(yaml_path) in printed
    world = load_world(yaml_path)
    expected = load_world(world_path("random"), n_landmarks=60, seed=4)
    assert world.n_landmarks == 60
    np.testing.assert_allclose(world.landmarks, expected.landmarks, atol=1e-6)
    np.testing.assert_allclose(world.waypoints, expected.waypoints, atol=1e-6)


@pytest.mark.sim
def test_camera_image_shows_the_landmarks(tmp_path):
    import matplotlib.image

    assert main(["simple", "--out", str(tmp_path)]) == 0
    rgb = matplotlib.image.imread(tmp_path / "simple_camera.png")[..., :3]
    # Landmarks are drawn red on a grey ground: some pixels must be clearly red.
    red = (rgb[..., 0] > 0.5) & (rgb[..., 1] < 0.4) & (rgb[..., 2] < 0.4)
    assert red.sum() > 20


def test_cli_errors_are_one_line_and_status_2(tmp_path, capsys):
    assert main(["no_such_world", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("hybridslam-world: error: unknown world 'no_such_world'")
    assert err.count("\n") == 1
    assert main(["simple", "--seed", "3", "--out", str(tmp_path)]) == 2
