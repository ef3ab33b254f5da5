"""Config values that used to pass silently (issue 9, section 1): a negative standard deviation
squared into a valid variance, and a seed rounded through float."""

from __future__ import annotations

import pytest
from hydra import compose, initialize_config_dir

from hybridslam.checks import check_int
from hybridslam.config import FilterConfig
from hybridslam.errors import ConfigError
from testbed.app.config import build_settings, conf_dir


def _compose(*overrides):
    with initialize_config_dir(version_base="1.3", config_dir=str(conf_dir()), job_name="t"):
        return compose(config_name="config", overrides=list(overrides))


@pytest.mark.parametrize("value", [[0.3, -0.03], [0.0, 0.1], [float("nan"), 0.1]])
def test_observation_cov_stds_must_be_positive(value):
    with pytest.raises(ConfigError, match="observation_cov: standard deviations must be positive"):
        FilterConfig(observation_cov=value)


def test_negative_std_through_the_app():
    cfg = _compose("world=simple", "+variant.observation_cov=[0.3,-0.03]")
    with pytest.raises(ConfigError, match=r"variant: observation_cov: .*\[0.3, -0.03\]"):
        build_settings(cfg)


def test_a_seed_beyond_2_53_is_kept_exactly():
    big = 9007199254740993  # 2**53 + 1: float(big) == 2**53
    assert check_int("config", "seed", big, lo=0) == big
    assert build_settings(_compose("world=simple", f"seed={big}")).seed == big


def test_check_int_still_accepts_whole_floats_and_rejects_others():
    assert check_int("o", "k", 4.0) == 4
    assert check_int("o", "k", "12") == 12
    with pytest.raises(ConfigError, match="must be an integer"):
        check_int("o", "k", 4.5)
    with pytest.raises(ConfigError, match="must be >= 0"):
        check_int("o", "k", -(2**60), lo=0)


def test_landmarks_below_the_scanner_are_refused_before_the_simulation():
    # the rays start sensor.mount_height above the ground: lower cylinders are never seen
    with pytest.raises(ConfigError, match=r"world.landmark_height=0.5 m is not above "
                                          r"sensor.mount_height=0.8 m"):
        build_settings(_compose("world=simple", "world.landmark_height=0.5"))
    assert build_settings(_compose("world=simple", "world.landmark_height=0.5",
                                   "sensor.mount_height=0.3")).sensor.mount_height == 0.3
    # the kinematic engine has no rays: its landmarks may be any height
    build_settings(_compose("world=simple", "world.landmark_height=0.5", "sim.engine=kinematic"))


@pytest.mark.parametrize("choice", ["variant=ekf_slam_schema", "variant=particle_filter_schema",
                                    "dataset=mrclam_schema"])
def test_a_schema_is_no_choice(choice):
    # Hydra offers the schemas among the group's options; a schema alone composed defaults
    # (variant=ekf_slam_schema ran FastSLAM 1.0 labelled fastslam1)
    overrides = ["world=simple", choice]
    group = choice.split("=")[0]
    with pytest.raises(ConfigError, match=rf"{choice} names a schema .*conf/{group}/"):
        build_settings(_compose(*overrides), overrides)
    build_settings(_compose("world=simple", "variant=ekf_slam"), ["variant=ekf_slam"])
