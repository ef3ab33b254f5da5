"""Impossible worlds are refused before the simulation, near misses warned (issue 9, section 2);
world files are data, and a broken one is one line naming the file and line."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from hybridslam.errors import ConfigError, HybridSlamError
from testbed.app.config import build_settings, conf_dir
from testbed.app.paths import world_path
from testbed.sim.robot import RobotConfig
from testbed.sim.world_checks import WorldError, check_world, footprint_distance, robot_radius
from testbed.sim.worlds import load_world

BASE = {"name": "t", "landmarks": [[10.0, 5.0], [20.0, -6.0]],
        "waypoints": [[30.0, 0.0], [30.0, 20.0], [0.0, 20.0]], "landmark_radius": 0.3}


def _world(**changes):
    return load_world({**BASE, **changes})


def test_the_shipped_worlds_pass():
    for name in ("simple", "random", "webmap"):
        assert check_world(load_world(world_path(name))) == []
    # webmap's landmark 14 stands 1.62 m from the line between two waypoints, 0.66 m of gap
    # beside the robot: warned only with a margin above that
    (warning,) = check_world(load_world(world_path("webmap")), margin_m=1.0)
    assert "14 at 1.62 m" in warning


def test_a_robot_starting_inside_a_cylinder():
    world = _world(start_pose=[10.2, 5.0, 0.0])  # loads fine: it is well-formed
    with pytest.raises(WorldError, match=r"starts at \(10.2, 5\) inside or touching landmark"):
        check_world(world)
    # touching: the robot's half width plus the radius
    gap = 0.3 + robot_radius(RobotConfig()) - 0.01
    with pytest.raises(WorldError, match="starts at"):
        check_world(_world(start_pose=[10.0 - gap, 5.0, 0.0]))


@pytest.mark.parametrize("heading", [0.0, 1.0, -2.5])
def test_a_cylinder_behind_the_axle_under_the_chassis(heading):
    # the chassis reaches 0.95 m behind the axle, beyond the 0.66 m half width: a landmark
    # 1.1 m behind the start (0.8 m from the chassis' centre line to its surface) was let
    # through and the settling physics threw the robot 1.5 m forward
    robot = RobotConfig()
    back = np.array([np.cos(heading), np.sin(heading)])
    for dist, refused in ((1.1, True), (robot.chassis_rear + 0.3 - 0.01, True),
                          (robot.chassis_rear + 0.3 + 0.01, False)):
        lm = (np.array([40.0, 40.0]) - dist * back).tolist()
        world = _world(landmarks=[lm], start_pose=[40.0, 40.0, heading],
                       waypoints=[[70.0, 40.0], [70.0, 70.0]])
        if refused:
            with pytest.raises(WorldError, match="chassis at start_pose.*overlaps landmark"):
                check_world(world, route=False)
        else:
            check_world(world, route=False)
    # the footprint: inside the box 0, beside a wheel its gap
    d = footprint_distance(robot, [0.0, 0.0, 0.0], [[0.0, 0.0], [0.0, 1.0], [2.0, 0.0]])
    np.testing.assert_allclose(d, [0.0, 1.0 - 0.66, 2.0 - (1.4 - 0.95)])


@pytest.mark.parametrize("offset", [0.0, 0.5, 0.9])
def test_a_waypoint_inside_or_touching_a_cylinder(offset):
    with pytest.raises(WorldError, match=r"waypoint 1 \(30, 20\).*from landmark 0"):
        check_world(_world(landmarks=[[30.0 + offset, 20.0]]))


def test_overlapping_landmarks():
    with pytest.raises(WorldError, match="overlapping landmarks.*5 and 9"):
        check_world(_world(landmarks=[[10.0, 5.0], [10.5, 5.0]], landmark_ids=[5, 9]))


def test_a_landmark_on_the_route_is_refused_and_one_near_it_warned():
    with pytest.raises(WorldError, match=r"landmark\(s\) on the route.*0 at 0.50 m"):
        check_world(_world(landmarks=[[15.0, 0.5]]))
    (warning,) = check_world(_world(landmarks=[[15.0, 1.3]]))
    assert "1 landmark(s) within" in warning and "0 at 1.30 m" in warning
    assert check_world(_world(landmarks=[[15.0, 3.0]])) == []


def test_the_closing_segment_counts_only_with_more_loops():
    lm = [[15.0, 10.0]]  # on the segment from the last waypoint (0, 20) back to the first
    assert check_world(_world(landmarks=lm, loops=1)) == []
    with pytest.raises(WorldError, match="on the route"):
        check_world(_world(landmarks=lm, loops=2))


def test_the_app_refuses_before_simulating():
    with initialize_config_dir(version_base="1.3", config_dir=str(conf_dir()), job_name="t"):
        cfg = compose(config_name="config", overrides=["world=simple",
                                                       "world.start_pose=[8.0,4.0,0.0]"])
    with pytest.raises(WorldError, match="world 'simple'.*starts at"):
        build_settings(cfg)


def test_a_large_random_world_checks():
    w = load_world(world_path("random"), n_landmarks=20000, density=0.01)
    assert check_world(w) == []


# --- world files are data -----------------------------------------------------------------

@pytest.mark.parametrize("text, match", [
    ("landmarks: [[0, 0]\nwaypoints: [[1, 1]]\n", r"line 2, column 1: not valid YAML"),
    ("name: a\nlandmarks:\n  - [0, 0]\n bad: [\n", r"line \d+, column \d+: not valid YAML"),
    ("# @package _global_\nhydra:\n  callbacks: {}\n", r"line 1: .*must not carry Hydra"),
    ("defaults: [webmap]\nlandmarks: [[0, 0]]\n", r"'defaults' are Hydra directives"),
    ("!!python/object/apply:os.system ['echo hi']\n", "not valid YAML"),
])
def test_broken_or_directive_world_files(tmp_path, text, match):
    path = tmp_path / "w.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=match) as err:
        load_world(path)
    assert str(path) in str(err.value) and "\n" not in str(err.value)


def test_binary_bytes_name_the_line(tmp_path):
    path = tmp_path / "bin.yaml"
    path.write_bytes(b"name: x\nloops: 1\n\xff\xfe\x00 junk\n")
    with pytest.raises(HybridSlamError, match=r"bin.yaml', line 3: not UTF-8"):
        load_world(path)


def test_hybridslam_world_prints_one_line(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_bytes(b"landmarks: [[0, 0]\n\x00")
    proc = subprocess.run([sys.executable, "-m", "testbed.app.world_cli", str(path),
                           "--no-camera", "--out", str(tmp_path)], capture_output=True, text=True)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "bad.yaml', line" in lines[0], proc.stderr
