"""The generated URDF and the loaded robot (base frame, track width, free caster)."""

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from hybridslam.checks import from_mapping
from hybridslam.errors import ConfigError
from testbed.app.paths import world_path
from testbed.sim.robot import RobotConfig, diffbot_urdf
from testbed.sim.world import World
from testbed.sim.worlds import load_world

REPO = Path(__file__).resolve().parents[1]


def _joint(root, name):
    (joint,) = [j for j in root.iter("joint") if j.get("name") == name]
    return joint


def test_urdf_is_generated_from_the_config():
    cfg = RobotConfig(track_width=0.9, wheel_radius=0.25, chassis_mass=120.0)
    root = ET.fromstring(diffbot_urdf(cfg))
    left, right = _joint(root, "left_wheel_joint"), _joint(root, "right_wheel_joint")
    assert left.get("type") == right.get("type") == "continuous"
    assert left.find("origin").get("xyz") == "0 0.45 0"
    assert right.find("origin").get("xyz") == "0 -0.45 0"
    assert left.find("axis").get("xyz") == "0 1 0"
    assert _joint(root, "caster_joint").get("type") == "spherical"
    links = {link.get("name"): link for link in root.iter("link")}
    cyl = links["left_wheel"].find("collision/geometry/cylinder")
    assert float(cyl.get("radius")) == 0.25
    assert float(links["base_link"].find("inertial/mass").get("value")) == 120.0
    for link in links.values():
        inertia = link.find("inertial/inertia")
        assert all(float(inertia.get(k)) > 0 for k in ("ixx", "iyy", "izz"))


def test_documented_default_urdf_matches_the_generator():
    assert (REPO / "urdf" / "diffbot.urdf").read_text() == diffbot_urdf(RobotConfig())


@pytest.mark.parametrize(
    "kwargs, key",
    [
        ({"track_width": 0.1}, "track_width"),
        ({"wheel_radius": -0.3}, "wheel_radius"),
        ({"chassis_mass": 0}, "chassis_mass"),
        ({"encoder_ticks_per_rev": 0}, "encoder_ticks_per_rev"),
        ({"caster_offset": 1.5}, "chassis_length"),
        ({"caster_radius": 0.4}, "caster_radius"),
        ({"ground_clearance": 0}, "ground_clearance"),  # the chassis on the floor: no motion
    ],
)
def test_bad_robot_config_names_the_key(kwargs, key):
    with pytest.raises(ConfigError, match=key):
        RobotConfig(**kwargs)


def test_unknown_robot_key_is_an_error():
    with pytest.raises(ConfigError, match="'track' in conf/robot.yaml"):
        from_mapping(RobotConfig, {"track": 1.0}, "conf/robot.yaml")
    assert from_mapping(RobotConfig, {"track_width": "1.1"}).track_width == 1.1


@pytest.mark.sim
@pytest.mark.parametrize("track", [0.9, 1.4])
def test_base_frame_is_the_axle_midpoint(tmp_path, track):
    cfg = RobotConfig(track_width=track)
    with World() as w:
        w.build(load_world(world_path("simple"), start_pose=[2.0, -1.0, 0.7]), cfg, tmp_path)
        w.settle(0.5)
        wheels = w.link_positions()
        left, right = wheels["left_wheel_joint"], wheels["right_wheel_joint"]
        centre = w.robot_position_3d()
        pose = w.robot_pose()
    np.testing.assert_allclose(centre, (left + right) / 2, atol=1e-6)
    assert np.linalg.norm(left - right) == pytest.approx(track, abs=1e-6)
    np.testing.assert_allclose(pose, [2.0, -1.0, 0.7], atol=2e-3)
    # The left wheel is on the robot's +y side.
    assert np.dot(left[:2] - right[:2], [-np.sin(0.7), np.cos(0.7)]) > 0
    assert centre[2] == pytest.approx(cfg.wheel_radius, abs=5e-3)


@pytest.mark.sim
def test_caster_rolls_freely_and_wheels_drive_forward(tmp_path):
    cfg = RobotConfig()
    with World() as w:
        w.build(load_world(world_path("simple")), cfg, tmp_path)
        w.settle(0.2)
        speed = 1.5  # [m/s], reached after a 1 m/s^2 ramp as the controller does
        for k in range(80):  # 2 s
            v = min(speed, (k + 1) / 40)
            w.set_wheel_speeds(v / cfg.wheel_radius, v / cfg.wheel_radius)
            w.step_control()
        pose = w.robot_pose()
        caster = w.caster_speed()
    # Positive wheel speed drives along +x: 1 m/s^2 for 1.5 s then 0.5 s at 1.5 m/s = 1.875 m.
    assert pose[0] == pytest.approx(1.875, abs=0.05)
    assert abs(pose[1]) < 0.01 and abs(pose[2]) < 0.005
    # A ball rolling at 1.5 m/s spins at v / r = 10 rad/s; a locked caster would not spin.
    assert caster == pytest.approx(speed / cfg.caster_radius, rel=0.1)


@pytest.mark.sim
def test_wheel_frames_follow_the_base_while_driving(tmp_path):
    # link states from forward kinematics of the current state, not of the last physics step
    with World() as w:
        w.build(load_world(world_path("simple"), start_pose=[2.0, -1.0, 0.7]), RobotConfig(),
                tmp_path)
        w.settle(0.5)
        w.set_wheel_speeds(8.0, 7.0)
        for _ in range(40):
            w.step_control()
        wheels = w.link_positions()
        centre = w.robot_position_3d()
    mid = (wheels["left_wheel_joint"] + wheels["right_wheel_joint"]) / 2
    np.testing.assert_allclose(mid, centre, atol=1e-6)


@pytest.mark.sim
def test_a_kidnapping_moves_the_axle_by_the_configured_displacement(tmp_path):
    from testbed.sim.faults import FaultConfig, FaultInjector
    from testbed.sim.sensor import SensorConfig

    cfg = FaultConfig(kidnap_at_s=0.05, kidnap_dx=3.0, kidnap_dy=2.0, kidnap_dtheta=0.5)
    faults = FaultInjector(cfg, SensorConfig(), np.arange(3), 0.025, np.random.default_rng(0))
    with World() as w:
        w.build(load_world(world_path("simple"), start_pose=[2.0, -1.0, 0.7]), RobotConfig(),
                tmp_path)
        w.settle(0.5)
        before = w.robot_pose()
        faults.after_physics(1, w)
        after = w.robot_pose()
    assert faults.counts["kidnapped_at_step"] == 1
    np.testing.assert_allclose(after[:2] - before[:2], [3.0, 2.0], atol=1e-6)
    assert after[2] - before[2] == pytest.approx(0.5, abs=1e-6)


@pytest.mark.sim
@pytest.mark.parametrize("gap, touching", [(0.005, False), (0.01, False), (-0.005, True)])
def test_a_contact_is_a_touch_not_a_near_miss(tmp_path, gap, touching):
    # pybullet's manifold holds points up to about 2 cm apart; only a signed distance <= 0 is a
    # contact (a cylinder 5 mm ahead of the chassis counted as a collision before 2026-12-22)
    import dataclasses

    from testbed.nav.metrics import footprint_clearance

    cfg = RobotConfig()
    world = load_world(world_path("simple"))
    front = cfg.chassis_length - cfg.chassis_rear
    lm = np.array([[front + world.landmark_radius + gap, 0.0]])
    world = dataclasses.replace(world, landmarks=lm, landmark_ids=np.array([0]))
    with World() as w:
        w.build(world, cfg, tmp_path)
        w.settle(0.5)
        clearance = footprint_clearance(w.robot_pose()[None], lm, world.landmark_radius, cfg)[0]
        contacts = w.landmark_contacts()
    assert (clearance > 0) == (not touching)
    assert contacts.tolist() == ([0] if touching else [])
