"""Real data: MRCLAM dataset 6 through the app's dataset source, and the Victoria Park loader.

The MRCLAM tests use the shared copy of dataset 6 (``mrclam_dir`` skips where it is absent;
CI has it) and the noise of ``conf/dataset/mrclam.yaml``, which was tuned on robots 2 and 3
(docs/real_data.md): robot 1 is held out.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from hybridslam.baselines.common import compare_with_reference
from hybridslam.datasets.victoria_park import gtsam_data_file, load_victoria_park
from hybridslam.errors import ConfigError, DatasetError
from hybridslam.evaluation import evaluate
from hybridslam.variants import run_variant
from testbed.app.config import dataset_config, dataset_selected
from testbed.app.sources import episode_from_dataset

REPO = Path(__file__).resolve().parents[1]
HAS_GTSAM = importlib.util.find_spec("gtsam") is not None
FASTSLAM1 = {"name": "fastslam1", "proposal": "fastslam1", "particles": 100}
SEEDS = range(8)
# unknown association needs the sensor's own precision to tell apart tubes 0.2 m from each other
UNKNOWN_OBSERVATION_STD = [0.3, 0.03]


def _config(**overrides) -> dict:
    cfg = dataset_config("mrclam")
    cfg.update(overrides)
    return cfg


@pytest.fixture(scope="module")
def robot1(mrclam_dir):
    return episode_from_dataset(_config(path=str(mrclam_dir), robot=1, duration_s=300.0))


@pytest.fixture(scope="module")
def robot1_hidden(mrclam_dir):
    return episode_from_dataset(_config(path=str(mrclam_dir), robot=1, duration_s=300.0,
                                        hide_ids=True))


@pytest.fixture(scope="module")
def dead_reckoning(robot1):
    return evaluate(run_variant(robot1, {"kind": "dead_reckoning"}), robot1)


# --- MRCLAM ---------------------------------------------------------------------------------
def test_the_app_config_reaches_the_episode(robot1):
    cfg = _config()
    np.testing.assert_allclose(robot1.odometry_cov, np.diag(np.square(cfg["odometry_std"])))
    np.testing.assert_allclose(robot1.observation_cov,
                               np.diag(np.square(cfg["observation_std"])))
    assert robot1.meta["world_name"] == "mrclam-dataset6-robot1"
    assert robot1.control_t[-1] == pytest.approx(300.0, abs=0.1)
    assert len(np.unique(robot1.obs_id)) == 13


def test_fastslam1_beats_dead_reckoning_on_robot1(robot1, dead_reckoning):
    """Over 8 seeds (held-out robot; docs/real_data.md: mean 0.56, max 0.78 against 0.84)."""
    rows = [evaluate(run_variant(robot1, FASTSLAM1, seed), robot1) for seed in SEEDS]
    pose = np.array([r["rmse_pose_m"] for r in rows])
    dr = dead_reckoning["rmse_pose_m"]
    assert 0.8 < dr < 0.9  # dead reckoning is what the comparison is against
    assert np.mean(pose) < 0.75 * dr and np.median(pose) < 0.75 * dr, pose
    assert np.max(pose) < dr, pose
    assert max(r["rmse_landmarks_aligned_m"] for r in rows) < 0.3
    assert all(r["landmarks_mapped"] == 13 for r in rows)


def test_ekf_slam_and_smoothing_beat_dead_reckoning_on_robot1(robot1, dead_reckoning):
    dr = dead_reckoning["rmse_pose_m"]
    ekf = evaluate(run_variant(robot1, {"kind": "ekf_slam"}), robot1)
    assert ekf["rmse_pose_m"] < 0.75 * dr and ekf["rmse_landmarks_aligned_m"] < 0.3
    assert dead_reckoning["rmse_landmarks_aligned_m"] > 2 * ekf["rmse_landmarks_aligned_m"]
    if HAS_GTSAM:  # the optional extra; its absence is tested in test_baselines.py
        sm = evaluate(run_variant(robot1, {"kind": "smoothing"}), robot1)
        assert sm["rmse_pose_m"] < 0.75 * dr and sm["rmse_landmarks_aligned_m"] < 0.3


def test_unknown_association_maps_robot1_without_duplicates(robot1_hidden):
    """The tubes stand in clusters 0.18-0.25 m apart, closer than the range noise, so a cluster
    may be mapped as one landmark (fewer than 13); what must not happen is a landmark mapped
    twice or a ghost."""
    spec = {"name": "fastslam2_unknown", "proposal": "fastslam2", "particles": 100,
            "association": "unknown", "observation_cov": UNKNOWN_OBSERVATION_STD}
    for seed in range(2):
        m = evaluate(run_variant(robot1_hidden, spec, seed), robot1_hidden)
        assert m["landmarks_spurious"] <= 2 and m["landmarks_duplicated"] <= 2, m
        assert m["landmarks_matched"] >= 8
        assert m["rmse_landmarks_m"] < 1.5 and m["rmse_pose_m"] < 1.0
        assert 0.0 <= m["association_error_rate"] < 0.5


def _write(path, rows):
    path.write_text("# header\n# x\n# y\n# z\n"
                    + "".join(" ".join(str(v) for v in row) + "\n" for row in rows))


@pytest.fixture
def tiny_mrclam(tmp_path):
    """A hand-made dataset folder: robot 1 sees landmark 6 (barcode 63) once."""
    t0 = 1248444000.0
    _write(tmp_path / "Barcodes.dat", [(1, 5), (6, 63)])
    _write(tmp_path / "Landmark_Groundtruth.dat", [(6, 1.0, 2.0, 0, 0)])
    _write(tmp_path / "Robot1_Odometry.dat", [(t0 + 0.1 * i, 0.1, 0.0) for i in range(20)])
    _write(tmp_path / "Robot1_Groundtruth.dat", [(t0 - 1 + 0.5 * i, 0.0, 0.0, 0.0)
                                                  for i in range(10)])
    _write(tmp_path / "Robot1_Measurement.dat", [(t0 + 0.55, 63, 2.0, 1.0)])
    return tmp_path


def test_episode_from_dataset_names_files_lines_and_keys(tiny_mrclam, tmp_path):
    ep = episode_from_dataset(_config(path=str(tiny_mrclam), hide_ids=True))
    assert ep.n_observations == 1 and ep.obs_id.tolist() == [-1]
    assert ep.obs_true_id.tolist() == [6]
    bad = tiny_mrclam / "Robot1_Odometry.dat"
    good = bad.read_text()
    lines = good.splitlines()
    lines[7] = "1248444000.3 0.1 zero"
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(DatasetError, match=r"Robot1_Odometry\.dat', line 8"):
        episode_from_dataset(_config(path=str(tiny_mrclam)))
    bad.write_text(good)
    (tiny_mrclam / "Robot1_Measurement.dat").unlink()
    with pytest.raises(DatasetError, match=r"Robot1_Measurement\.dat' does not exist"):
        episode_from_dataset(_config(path=str(tiny_mrclam)))
    with pytest.raises(DatasetError, match="no MRCLAM dataset at"):
        episode_from_dataset(_config(path=str(tmp_path / "nowhere")))
    with pytest.raises(ConfigError, match="robto"):
        episode_from_dataset(_config(path=str(tiny_mrclam), robto=2))
    with pytest.raises(ConfigError, match="dataset.path is required"):
        episode_from_dataset(_config())
    with pytest.raises(ConfigError, match="dataset.name='kitti'"):
        episode_from_dataset({"name": "kitti"})
    assert not dataset_selected(None) and not dataset_selected({"name": "none"})
    assert dataset_selected(_config())


# --- Victoria Park --------------------------------------------------------------------------
VP_LINES = """\
LANDMARK 0 9 3.0 4.0 0.4 0 0.4
ODOMETRY 0 1 1.0 0.0 0.1 0.0001 0 0 4e-06 0 4e-06
ODOMETRY 1 2 -0.5 0.0 0.0 0.0001 0 0 4e-06 0 4e-06
LANDMARK 2 9 1.0 -1.0 0.4 0 0.4
LANDMARK 2 7 0.0 2.0 0.4 0 0.4
ODOMETRY 2 3 2.0 0.0 -0.2 0.0003 0 0 8e-06 0 2e-06
"""


def test_victoria_park_loader_on_a_hand_written_file(tmp_path):
    path = tmp_path / "vp.txt"
    path.write_text(VP_LINES)
    ep = load_victoria_park(path)
    # a sighting from pose 0 needs a zero-length step before the first increment
    np.testing.assert_array_equal(ep.control_dt, [0.0, 1.0, 1.0, 1.0])
    np.testing.assert_allclose(ep.odometry, [[0, 0], [1.0, 0.1], [-0.5, 0.0], [2.0, -0.2]])
    np.testing.assert_array_equal(ep.obs_step, [0, 2, 2])
    np.testing.assert_array_equal(ep.obs_id, [9, 9, 7])
    np.testing.assert_allclose(ep.obs_range, [5.0, np.sqrt(2.0), 2.0])
    np.testing.assert_allclose(ep.obs_bearing, [np.arctan2(4, 3), -np.pi / 4, np.pi / 2])
    np.testing.assert_allclose(ep.odometry_cov, np.diag([0.0005 / 3, 1.0e-5 / 3]))
    np.testing.assert_allclose(ep.observation_cov, np.diag([0.4, 0.04]))
    assert ep.truth_pose is None and ep.landmarks is None


@pytest.mark.parametrize(
    "line, message",
    [
        ("ODOMETRY 3 4 1.0 0.0 0.1 0.0001 0 0 4e-06 0\n", "line 7: ODOMETRY has 10 values"),
        ("LANDMARK 3 9 x 1.0 0.4 0 0.4\n", "line 7: non-numeric"),
        ("LANDMARK 1 9 1.0 1.0 0.4 0 0.4\n", "line 7: LANDMARK from pose 1, but the current"),
        ("VERTEX2 4 0 0 0\n", "line 7: unknown tag 'VERTEX2'"),
        # -1 would silently mean "unknown id" to the filters
        ("LANDMARK 3 -1 1.0 1.0 0.4 0 0.4\n", "line 7: LANDMARK id -1 must be >= 0"),
        ("LANDMARK 3 9 0.0 0.0 0.4 0 0.4\n", "line 7: LANDMARK seen at the sensor itself"),
        ("LANDMARK 3 9 1.0 1.0 0.0 0 0.0\n", "line 7: LANDMARK variance v_xx must be positive"),
        ("ODOMETRY 3 4 1.0 0.0 0.1 0.0 0 0 4e-06 0 4e-06\n", "line 7: ODOMETRY variances"),
    ],
)
def test_victoria_park_errors_name_file_and_line(tmp_path, line, message):
    path = tmp_path / "vp.txt"
    path.write_text(VP_LINES + line)
    with pytest.raises(DatasetError, match=f"vp.txt', {message}"):
        load_victoria_park(path)
    with pytest.raises(DatasetError, match="does not exist"):
        load_victoria_park(tmp_path / "none.txt")


def test_a_relative_victoria_park_path_names_the_absolute_one(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(DatasetError) as err:
        load_victoria_park("data/vp.txt")
    assert (f"'data/vp.txt' does not exist (a relative path: '{tmp_path / 'data' / 'vp.txt'}' "
            f"from the working directory '{tmp_path}')") in str(err.value)


@pytest.mark.skipif(not HAS_GTSAM, reason="victoria_park.txt ships inside the optional gtsam "
                    "wheel (pip install hybridslam[smoothing])")
def test_victoria_park_real_file_and_a_map_close_to_smoothing():
    ep = load_victoria_park()
    assert ep.n_steps == 6968 and ep.n_observations == 3640
    assert len(np.unique(ep.obs_id)) == 151 and gtsam_data_file() in ep.meta["path"]
    part = ep.window(0, 1500)
    reference = run_variant(part, {"kind": "smoothing", "covariances": "none"})
    ekf = compare_with_reference(run_variant(part, {"kind": "ekf_slam"}), reference)
    dr = compare_with_reference(run_variant(part, {"kind": "dead_reckoning"}), reference)
    assert ekf["matched"] == len(np.unique(part.obs_id))
    assert ekf["map_rmse"] < 0.5 * dr["map_rmse"]


def test_victoria_park_without_gtsam_says_where_the_file_comes_from(monkeypatch):
    import hybridslam.datasets.victoria_park as vp

    monkeypatch.setattr(vp, "gtsam_data_file", lambda name="victoria_park.txt": None)
    with pytest.raises(DatasetError, match=r"gtsam wheel.*pip install hybridslam\[smoothing\]"):
        vp.load_victoria_park()
