"""Wheel odometry: encoder maths, noise, and the measured drift of a noise-free loop."""

import math

import numpy as np
import pytest

from hybridslam.angles import wrap_angle
from hybridslam.errors import ConfigError
from testbed.app.paths import world_path
from testbed.sim.odometry import NoiseConfig, WheelOdometry, encoder_odometry, quantise
from testbed.sim.robot import RobotConfig
from testbed.sim.simulate import SensorConfig, SimConfig, simulate
from testbed.sim.worlds import load_world


def dead_reckon(initial_pose, odometry, dt):
    """Integrate ``[v, omega]`` rows with the midpoint heading: (K, 3) poses."""
    pose = np.array(initial_pose, dtype=float)
    out = np.empty((len(odometry), 3))
    for k, ((v, omega), h) in enumerate(zip(odometry, dt, strict=True)):
        mid = pose[2] + 0.5 * omega * h
        pose = pose + [v * h * math.cos(mid), v * h * math.sin(mid), omega * h]
        pose[2] = wrap_angle(pose[2])
        out[k] = pose
    return out


def test_quantise_floors_to_whole_ticks():
    tick = 2 * np.pi / 100
    angles = np.array([0.0, 0.5 * tick, 1.0 * tick, 2.99 * tick, -0.5 * tick])
    np.testing.assert_allclose(quantise(angles, 100), [0, 0, tick, 2 * tick, -tick])
    np.testing.assert_array_equal(quantise(angles, None), angles)


def test_encoder_odometry_straight_and_turning():
    r, track, dt = 0.3, 1.2, 0.025
    np.testing.assert_allclose(encoder_odometry(0.25, 0.25, dt, r, track), [3.0, 0.0])
    v, omega = encoder_odometry(-0.1, 0.1, dt, r, track)
    assert v == pytest.approx(0.0) and omega == pytest.approx(0.3 * 0.2 / (1.2 * dt))


def test_wheel_odometry_noise_has_the_configured_std():
    dt, r, track = 0.025, 0.3, 1.2
    rng = np.random.default_rng(3)
    odo = WheelOdometry(r, track, None, 0.3, math.radians(3.0), rng)
    odo.reset([0.0, 0.0])
    rows = np.array([odo.step([0.25 * (k + 1), 0.3 * (k + 1)], dt) for k in range(4000)])
    clean = encoder_odometry(0.25, 0.3, dt, r, track)
    assert np.std(rows[:, 0] - clean[0]) == pytest.approx(0.3, rel=0.05)
    assert np.std(rows[:, 1] - clean[1]) == pytest.approx(math.radians(3.0), rel=0.05)
    assert abs(np.mean(rows[:, 0]) - clean[0]) < 0.02


def test_noise_config_covariances_and_ranges():
    noise = NoiseConfig()
    np.testing.assert_allclose(noise.odometry_cov, np.diag([0.09, math.radians(3) ** 2]))
    np.testing.assert_allclose(noise.observation_cov, np.diag([0.01, math.radians(1) ** 2]))
    # Zero noise still records a positive-definite covariance (the episode requires it).
    assert np.all(np.linalg.eigvalsh(NoiseConfig(0, 0, 0, 0).odometry_cov) > 0)
    with pytest.raises(ConfigError, match="v_std"):
        NoiseConfig(v_std=-0.1)


@pytest.mark.sim
def test_noise_free_odometry_drift_over_a_loop_is_small():
    zero = NoiseConfig(v_std=0.0, omega_std=0.0, range_std=0.0, bearing_std=0.0)
    result = simulate(load_world(world_path("simple")), RobotConfig(), SensorConfig(), zero,
                      SimConfig(), seed=0)
    ep = result.episode
    assert result.waypoints_reached
    est = dead_reckon(ep.initial_pose, ep.odometry, ep.control_dt)
    steps = np.diff(np.vstack([ep.initial_pose[:2], ep.truth_pose[:, :2]]), axis=0)
    travelled = np.sum(np.hypot(steps[:, 0], steps[:, 1]))
    position_error = np.hypot(*(est[:, :2] - ep.truth_pose[:, :2]).T)
    heading_error = np.abs(wrap_angle(est[:, 2] - ep.truth_pose[:, 2]))
    # Measured: about 0.06 m over 64 m (0.1 %) and 0.03 deg; the bounds leave a margin of ~5.
    assert travelled > 55.0
    assert position_error.max() < 0.005 * travelled
    assert np.degrees(heading_error.max()) < 0.2
