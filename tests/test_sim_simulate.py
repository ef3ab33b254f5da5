"""simulate(): the episode it records, determinism, closed loop, and config errors."""

import math

import numpy as np
import pytest

from hybridslam.checks import from_mapping
from hybridslam.episode import load_episode, save_episode
from hybridslam.errors import ConfigError
from testbed.app.paths import world_path
from testbed.sim.simulate import (
    ControllerConfig,
    NoiseConfig,
    RobotConfig,
    SensorConfig,
    SimConfig,
    simulate,
)
from testbed.sim.world import World
from testbed.sim.worlds import load_world

pytestmark = pytest.mark.sim


def run(seed=7, **kw):
    args = dict(world=load_world(world_path("simple")), robot=RobotConfig(), sensor=SensorConfig(),
                noise=NoiseConfig(), sim=SimConfig(), seed=seed)
    args.update(kw)
    return simulate(**args)


@pytest.fixture(scope="module")
def result():
    return run()


def test_robot_reaches_every_waypoint_without_contact(result):
    assert result.waypoints_reached
    assert result.waypoints_visited == result.waypoints_total == 4
    assert result.landmark_contacts == 0 and result.landmarks_touched == []
    assert np.all(result.arrival_errors_m < 1.0)
    truth = result.episode.truth_pose
    for wp in load_world(world_path("simple")).waypoints:
        assert np.min(np.hypot(*(truth[:, :2] - wp).T)) < 1.0
    assert result.physics_wall_s > 0 and result.sensing_wall_s > 0 and result.control_wall_s > 0


def test_episode_fields_follow_the_contract(result):
    ep = result.episode
    k = ep.n_steps
    assert 600 < k < 1600  # ~25 s at 40 Hz
    np.testing.assert_allclose(ep.control_dt, 0.025)
    np.testing.assert_allclose(ep.control_t, 0.025 * np.arange(1, k + 1))
    # Scans every 8 control steps (5 Hz), after steps 7, 15, ...
    assert ep.n_observations > 100
    assert np.all(ep.obs_step % 8 == 7)
    np.testing.assert_array_equal(ep.obs_id, ep.obs_true_id)
    assert set(ep.obs_true_id.tolist()) == {0, 1, 2}
    np.testing.assert_allclose(ep.odometry_cov, NoiseConfig().odometry_cov)
    np.testing.assert_allclose(ep.observation_cov, NoiseConfig().observation_cov)
    np.testing.assert_allclose(ep.initial_pose, [0, 0, 0], atol=1e-3)
    np.testing.assert_array_equal(ep.landmarks, load_world(world_path("simple")).landmarks)
    assert ep.meta["world"]["name"] == "simple" and ep.meta["seed"] == 7
    assert ep.meta["config"]["robot"]["track_width"] == RobotConfig().track_width
    # Mean speed near the 3 m/s set point (slower in turns).
    assert 2.2 < np.mean(ep.odometry[:, 0]) < 3.1


def test_episode_saves_and_loads(result, tmp_path):
    save_episode(result.episode, tmp_path / "ep.npz")
    back = load_episode(tmp_path / "ep.npz")
    np.testing.assert_array_equal(back.odometry, result.episode.odometry)
    assert back.meta["world"]["name"] == "simple"


def test_same_seed_same_episode_bit_for_bit(result):
    again = run(seed=7).episode
    for name, value in result.episode.arrays().items():
        np.testing.assert_array_equal(getattr(again, name), value, err_msg=name)


def test_the_noise_seed_does_not_change_the_physics(result):
    other = run(seed=8).episode
    # Steering by truth, the robot drives the same path; only the measurements differ.
    np.testing.assert_array_equal(other.truth_pose, result.episode.truth_pose)
    assert not np.array_equal(other.odometry, result.episode.odometry)
    assert not np.array_equal(other.obs_range, result.episode.obs_range)


def test_unknown_association_hides_ids_but_keeps_the_truth():
    ep = run(sensor=SensorConfig(association="unknown"), sim=SimConfig(max_duration_s=5)).episode
    assert ep.n_observations > 0
    assert np.all(ep.obs_id == -1)
    assert np.all(ep.obs_true_id >= 0)


def test_duration_cap_ends_the_episode():
    calls = []
    res = run(sim=SimConfig(max_duration_s=2.0), progress=lambda k, n: calls.append((k, n)))
    assert res.episode.n_steps == 80
    assert not res.waypoints_reached and res.waypoints_visited == 0
    assert calls[0] == (1, 80) and calls[-1] == (80, 80)


class DeadReckoning:
    """A stand-in estimator: integrates odometry, counts updates."""

    def __init__(self, pose):
        self.pose = np.array(pose, dtype=float)
        self.predicts = 0
        self.updates = 0

    def predict(self, odometry_row, dt):
        v, omega = odometry_row
        mid = self.pose[2] + 0.5 * omega * dt
        self.pose += [v * dt * math.cos(mid), v * dt * math.sin(mid), omega * dt]
        self.predicts += 1

    def update(self, obs_range, obs_bearing, obs_id):
        assert obs_range.shape == obs_bearing.shape == obs_id.shape
        self.updates += 1

    def pose_estimate(self):
        return self.pose.copy()


def test_closed_loop_steers_by_the_estimate(result):
    est = DeadReckoning([0.0, 0.0, 0.0])
    res = run(sim=SimConfig(steer_by="estimate"), estimator=est)
    ep = res.episode
    assert est.predicts == ep.n_steps
    assert est.updates == np.unique(ep.obs_step).size
    assert res.waypoints_reached
    # The path differs from the truth-steered run, and the drift shows in the arrival errors.
    assert not np.array_equal(ep.truth_pose[:100], result.episode.truth_pose[:100])
    assert res.arrival_errors_m.shape == (4,)
    assert res.arrival_errors_m.max() > result.arrival_errors_m.max()
    assert res.estimator_wall_s > 0


def test_a_steer_by_estimate_needs_an_estimator():
    with pytest.raises(ConfigError, match="estimator"):
        run(sim=SimConfig(steer_by="estimate"))


def test_physics_rate_must_be_a_multiple_of_the_control_rate():
    with pytest.raises(ConfigError, match="physics_hz 250 Hz must be an integer multiple"):
        SimConfig(physics_hz=250, control_hz=40)
    with pytest.raises(ConfigError, match="physics_hz"):
        World(physics_hz=100, control_hz=40)


def test_sensor_rate_must_divide_the_control_rate():
    with pytest.raises(ConfigError, match="rate_hz"):
        run(sensor=SensorConfig(rate_hz=3.0))


def test_configs_build_from_hydra_style_mappings():
    sim = from_mapping(SimConfig, {"physics_hz": 480, "control_hz": 40, "steer_by": "truth"})
    assert sim.physics_hz == 480
    ctrl = from_mapping(ControllerConfig, {"speed": "2.5"})
    assert ctrl.speed == 2.5
    with pytest.raises(ConfigError, match="steer_by"):
        SimConfig(steer_by="oracle")


def test_contact_with_a_landmark_is_reported():
    blocked = load_world({"name": "blocked", "landmarks": [[8.0, 0.0], [8.0, 10.0]],
                          "waypoints": [[15.0, 0.0]]})
    res = run(world=blocked, sim=SimConfig(max_duration_s=8.0))
    assert res.landmark_contacts > 0
    assert res.landmarks_touched == [0]
