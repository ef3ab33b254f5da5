"""The MRCLAM loader: exact rules on a tiny hand-made dataset, facts on the real dataset 6."""

from __future__ import annotations

import shutil
import warnings

import numpy as np
import pytest

from hybridslam.angles import wrap_angle
from hybridslam.datasets import MrclamOptions, load_mrclam
from hybridslam.datasets.mrclam import (
    OBSERVATION_STD,
    ODOMETRY_STD,
    interpolate_pose,
    locate_dataset,
    read_raw,
)
from hybridslam.episode import load_episode, save_episode
from hybridslam.errors import ConfigError, DatasetError, DatasetWarning
from hybridslam.models.motion import propagate_block

HEADER = "# UTIAS Multi-Robot Cooperative Localization and Mapping Dataset\n# synthetic\n# f\n# c\n"
T0 = 1248444000.0


def _write(path, rows):
    path.write_text(HEADER + "".join(" \t ".join(str(v) for v in row) + "\n" for row in rows))


@pytest.fixture
def tiny(tmp_path):
    """Robot 1 sees landmarks 6 (barcode 63) and 7 (barcode 81), robot 2 (barcode 14) and an
    unknown barcode 99. The truth ends at T0+10.5, before the last odometry row."""
    _write(tmp_path / "Barcodes.dat", [(1, 5), (2, 14), (6, 63), (7, 81)])
    _write(tmp_path / "Landmark_Groundtruth.dat", [(6, 1.0, 2.0, 0, 0), (7, -1.0, 0.5, 0, 0)])
    _write(
        tmp_path / "Robot1_Odometry.dat",
        [
            (T0 + 10.0, 0.1, 0.0),
            (T0 + 10.1, 0.2, 0.5),
            (T0 + 10.1, 0.3, -0.5),
            (T0 + 10.3, 0.0, 0.0),
            (T0 + 10.6, 0.5, 0.5),
        ],
    )
    _write(
        tmp_path / "Robot1_Groundtruth.dat",
        [
            (T0 + 9.9, 0.0, 0.0, 3.1),
            (T0 + 10.1, 0.2, -0.4, -3.1),
            (T0 + 10.5, 1.0, 0.0, 0.0),
        ],
    )
    _write(
        tmp_path / "Robot1_Measurement.dat",
        [
            (T0 + 9.95, 63, 1.0, 0.1),  # before the first step: outside
            (T0 + 10.05, 63, 2.0, 0.2),
            (T0 + 10.1, 81, 3.0, 0.3),  # at the zero-length step pair: after the later one
            (T0 + 10.2, 14, 4.0, 0.4),  # robot 2
            (T0 + 10.25, 99, 5.0, 0.5),  # in no table
            (T0 + 10.3, 63, 6.0, 3.5),  # at the last step; bearing beyond pi gets wrapped
        ],
    )
    return tmp_path


def test_tiny_steps_hold_each_command_over_the_following_interval(tiny):
    ep, report = load_mrclam(tiny, 1)
    np.testing.assert_allclose(ep.control_t, [0.0, 0.1, 0.1, 0.3], atol=1e-6)
    np.testing.assert_allclose(ep.control_dt, [0.0, 0.1, 0.0, 0.2], atol=1e-6)
    np.testing.assert_allclose(ep.odometry, [[0.1, 0.0], [0.1, 0.0], [0.2, 0.5], [0.3, -0.5]])
    np.testing.assert_array_equal(ep.obs_step, [0, 2, 3])
    np.testing.assert_array_equal(ep.obs_id, [6, 7, 6])
    np.testing.assert_allclose(ep.obs_range, [2.0, 3.0, 6.0])
    np.testing.assert_allclose(ep.obs_bearing, [0.2, 0.3, 3.5 - 2 * np.pi])
    assert (report.n_dropped_robot, report.n_dropped_unknown, report.n_outside_window) == (1, 1, 1)
    assert report.n_steps == 4 and report.n_zero_steps == 2
    assert report.truth_cut_end_s == pytest.approx(0.1, abs=1e-6)
    assert report.truth_cut_start_s == 0.0
    assert report.t_ref_unix == pytest.approx(T0 + 10.0)
    np.testing.assert_allclose(ep.odometry_cov, np.diag(np.square(ODOMETRY_STD)))
    np.testing.assert_allclose(ep.observation_cov, np.diag(np.square(OBSERVATION_STD)))


def test_tiny_split_at_measurements_ends_a_step_at_every_stamp(tiny):
    ep, report = load_mrclam(tiny, 1, split_at_measurements=True)
    # 10.05 splits the first interval (its command held on both parts); the file's two rows at
    # 10.1 become one step, the later command held after it, as the zero-length step did
    np.testing.assert_allclose(ep.control_t, [0.0, 0.05, 0.1, 0.3], atol=1e-6)
    np.testing.assert_allclose(ep.control_dt, [0.0, 0.05, 0.05, 0.2], atol=1e-6)
    np.testing.assert_allclose(ep.odometry, [[0.1, 0.0], [0.1, 0.0], [0.1, 0.0], [0.3, -0.5]])
    np.testing.assert_array_equal(ep.obs_step, [1, 2, 3])
    np.testing.assert_allclose(ep.obs_range, [2.0, 3.0, 6.0])
    assert report.n_steps == 4 and ep.meta["split_at_measurements"] is True
    # three quarters of the short arc from heading 3.1 to -3.1 (through pi)
    np.testing.assert_allclose(ep.truth_pose[1, :2], [0.15, -0.3], atol=1e-6)
    assert abs(wrap_angle(ep.truth_pose[1, 2] - (3.1 + 0.75 * (2 * np.pi - 6.2)))) < 1e-6


def test_tiny_truth_is_interpolated_along_the_short_arc(tiny):
    ep, _ = load_mrclam(tiny, 1)
    # t=10.0 is halfway between heading 3.1 and -3.1: the short arc passes through pi.
    np.testing.assert_allclose(ep.initial_pose[:2], [0.1, -0.2], atol=1e-6)
    assert abs(wrap_angle(ep.initial_pose[2] - np.pi)) < 1e-6
    np.testing.assert_allclose(ep.truth_pose[0], ep.initial_pose)
    # t=10.3: halfway from (0.2, -0.4, -3.1) to (1.0, 0.0, 0.0)
    np.testing.assert_allclose(ep.truth_pose[3], [0.6, -0.2, -1.55], atol=1e-6)


def test_tiny_hide_ids_keeps_the_true_ids(tiny):
    ep, _ = load_mrclam(tiny, 1, hide_ids=True)
    np.testing.assert_array_equal(ep.obs_id, [-1, -1, -1])
    np.testing.assert_array_equal(ep.obs_true_id, [6, 7, 6])


def test_tiny_window_shift_and_gains(tiny):
    ep, report = load_mrclam(tiny, 1, start_s=0.05, duration_s=0.2)
    np.testing.assert_allclose(ep.control_t, [0.1, 0.1], atol=1e-6)
    assert ep.control_dt[0] == 0.0 and report.t_start_s == pytest.approx(0.1)
    np.testing.assert_array_equal(ep.obs_step, [1])  # only the measurement at t=10.1 is inside
    assert ep.meta["start_s"] == 0.05 and ep.meta["duration_s"] == 0.2
    ep, _ = load_mrclam(tiny, 1, time_shift_s=0.05, gain_correction=(2.0, 0.5))
    np.testing.assert_allclose(ep.control_t, [0.0, 0.1, 0.1, 0.3], atol=1e-6)
    assert ep.meta["t_ref_unix"] == pytest.approx(T0 + 10.05)
    np.testing.assert_allclose(ep.odometry[2], [0.4, 0.25])
    np.testing.assert_array_equal(ep.obs_step, [0, 0, 2])  # t=10.1 now precedes the 10.15 step


def test_a_window_past_the_end_of_the_data_warns(tiny):
    """The data (odometry inside the truth span) end at 0.3 s: a 5 s window comes out 0.3 s long
    and says so; one within SHORT_WINDOW_WARN_S of its duration, or to the end by request
    (duration_s=None), does not warn."""
    with pytest.warns(DatasetWarning, match=r"robot 1 .*start_s=0 s, duration_s=5 s asks for "
                      r"\[0, 5\] s but the ground truth ends at 0\.5 s \(the odometry at "
                      r"0\.6 s\): the episode spans \[0\.0, 0\.3\] s, 0\.3 s of the 5 s"):
        ep, report = load_mrclam(tiny, 1, duration_s=5.0)
    assert report.span_s == pytest.approx(0.3)
    with warnings.catch_warnings():
        warnings.simplefilter("error", DatasetWarning)
        load_mrclam(tiny, 1, duration_s=1.2)  # 0.9 s short: no warning
        load_mrclam(tiny, 1)
        load_mrclam(tiny, 1, start_s=0.05, duration_s=0.2)  # inside the data


def test_a_cut_short_odometry_file_warns(tiny):
    """A download cut after the third odometry row: the odometry now ends before the truth."""
    _write(tiny / "Robot1_Odometry.dat",
           [(T0 + 10.0, 0.1, 0.0), (T0 + 10.1, 0.2, 0.5), (T0 + 10.1, 0.3, -0.5)])
    with pytest.warns(DatasetWarning, match=r"asks for \[0\.05, 3\.05\] s but the odometry "
                      r"ends at 0\.1 s: the episode spans \[0\.1, 0\.1\] s"):
        load_mrclam(tiny, 1, start_s=0.05, duration_s=3.0)


@pytest.mark.parametrize("robot", [0, 6, -1, 1.0, True, "1"])
def test_robot_out_of_range_is_refused(tiny, robot):
    with pytest.raises(ConfigError, match="robot"):
        load_mrclam(tiny, robot)


def test_robot_without_files_names_the_missing_file(tiny):
    with pytest.raises(DatasetError, match="Robot4_Odometry.dat"):
        load_mrclam(tiny, 4)


@pytest.mark.parametrize(
    "kwargs, key",
    [
        ({"duration_s": 0.0}, "duration_s"),
        ({"start_s": -1.0}, "start_s"),
        ({"start_s": 100.0}, "window"),
        ({"odometry_std": (0.1, 0.0)}, "odometry_std"),
        ({"observation_std": (0.1,)}, "observation_std"),
        ({"gain_correction": (1.0, np.nan)}, "gain_correction"),
        ({"gain_correction": (0.0, 0.0)}, "gain_correction"),
        ({"gain_correction": (-1.0, 1.0)}, "gain_correction"),
        ({"gain_correction": (1e6, 1.0)}, "gain_correction"),
    ],
)
def test_bad_options_name_the_option(tiny, kwargs, key):
    with pytest.raises(ConfigError, match=key):
        load_mrclam(tiny, 1, **kwargs)


@pytest.mark.parametrize(
    "bad_row, why",
    [
        ("10.2 \t 0.1", "columns"),
        ("10.2 \t x \t 0.1", "non-numeric"),
        ("10.2 nan 0.1", "non-finite"),
    ],
)
def test_malformed_row_names_file_and_line(tiny, bad_row, why):
    path = tiny / "Robot1_Odometry.dat"
    lines = path.read_text().splitlines(keepends=True)
    lines.insert(6, bad_row + "\n")  # line 7: after the 4 header lines and 2 rows
    path.write_text("".join(lines))
    with pytest.raises(DatasetError, match=rf"Robot1_Odometry\.dat', line 7 .*{why}"):
        load_mrclam(tiny, 1)


@pytest.mark.parametrize(
    "rows, match",
    [
        ([(1, 5), (2, 14), (6, 63), (7, 81), (8, 63)], r"barcode 63 appears on lines 7, 9"),
        ([(1, 5), (2, 14), (6, 63), (6, 81)], r"subject 6 appears on lines 7, 8"),
        ([(1, 5), (2, 14), (6, 63.5), (7, 81)], r"line 7: .*integers"),
        ([(1, 5), (2, 14), (6, 63)], r"landmark 7 .*has no barcode"),  # cut short
    ],
)
def test_a_wrong_barcode_table_is_an_error_naming_it(tiny, rows, match):
    _write(tiny / "Barcodes.dat", rows)
    with pytest.raises(DatasetError, match=r"Barcodes\.dat") as err:
        load_mrclam(tiny, 1)
    assert err.match(match)


def test_many_unknown_barcodes_warn_and_few_do_not(tiny):
    with warnings.catch_warnings():
        warnings.simplefilter("error", DatasetWarning)  # the fixture's one unknown: no warning
        _, report = load_mrclam(tiny, 1)
    assert report.n_dropped_unknown == 1
    rows = [(T0 + 10.05 + 0.01 * k, 99 + k, 1.0, 0.0) for k in range(5)]  # another table's
    _write(tiny / "Robot1_Measurement.dat", rows + [(T0 + 10.3, 63, 6.0, 0.5)])
    with pytest.warns(DatasetWarning, match=r"robot 1 .*5 of the window's 6 .*Barcodes\.dat"):
        _, report = load_mrclam(tiny, 1)
    assert report.n_dropped_unknown == 5 and report.n_observations == 1


def test_a_robot_among_the_landmarks_is_an_error(tiny):
    _write(tiny / "Landmark_Groundtruth.dat", [(6, 1.0, 2.0, 0, 0), (2, -1.0, 0.5, 0, 0)])
    with pytest.raises(DatasetError, match="landmark subject 2 is not a landmark"):
        load_mrclam(tiny, 1)


@pytest.mark.parametrize("name, row", [("Odometry", 2), ("Measurement", 3), ("Groundtruth", 1)])
def test_a_stamp_out_of_order_names_file_and_line(tiny, name, row):
    """A corrupt stamp is refused, not sorted into place (which would move a reading or
    stretch the truth's span and interpolate across it)."""
    path = tiny / f"Robot1_{name}.dat"
    lines = path.read_text().splitlines(keepends=True)
    fields = lines[4 + row].split()
    fields[0] = str(T0 + 50.0)
    lines[4 + row] = " ".join(fields) + "\n"
    path.write_text("".join(lines))
    with pytest.raises(DatasetError, match=rf"Robot1_{name}\.dat', line {4 + row + 2}: time"):
        load_mrclam(tiny, 1)


def test_options_refuse_a_robot_beyond_five():
    with pytest.raises(ConfigError, match="robot must be <= 5"):
        MrclamOptions(path="x", robot=9)


def test_truth_that_misses_the_odometry_is_an_error(tiny):
    _write(tiny / "Robot1_Groundtruth.dat", [(T0, 0, 0, 0), (T0 + 1, 0, 0, 0)])
    with pytest.raises(DatasetError, match="ground-truth span"):
        load_mrclam(tiny, 1)


def test_locate_dataset_accepts_a_parent_or_the_folder(tiny, tmp_path_factory):
    assert locate_dataset(tiny) == str(tiny)
    parent = tmp_path_factory.mktemp("root")
    shutil.copytree(tiny, parent / "dataset3")
    assert locate_dataset(parent, 3) == str(parent / "dataset3")
    with pytest.raises(DatasetError, match="asrl.utias"):
        locate_dataset(parent, 6)



def test_a_relative_path_that_does_not_resolve_names_the_absolute_one(tmp_path, monkeypatch):
    """'../shared/data/mrclam' works only from the repository root; from elsewhere the error
    says where it looked."""
    monkeypatch.chdir(tmp_path)
    with pytest.raises(DatasetError) as err:
        locate_dataset("../shared/data/mrclam")
    want = f"'{tmp_path.parent / 'shared' / 'data' / 'mrclam'}' from the working directory " \
           f"'{tmp_path}'"
    assert want in str(err.value)
    with pytest.raises(DatasetError) as err:  # an absolute path is shown as it is, once
        locate_dataset(tmp_path / "nowhere")
    assert "working directory" not in str(err.value)

# --- the real dataset 6 ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def robot1(mrclam_dir):
    """Robot 1: a 300 s window, the whole truth span, and the raw tables."""
    window = load_mrclam(mrclam_dir, 1, duration_s=300.0)
    full = load_mrclam(mrclam_dir, 1)
    return window, full, read_raw(mrclam_dir, 1)


@pytest.mark.mrclam
def test_real_window_past_the_end_warns_with_the_span_obtained(mrclam_dir):
    """Robot 1's truth ends 759.8 s after time zero: [700, 1000] s gives 59.8 s, with a word."""
    with pytest.warns(DatasetWarning, match=r"asks for \[700, 1000\] s but the ground truth "
                      r"ends at 759\.8 s .*59\.8 s of the 300 s asked for"):
        _, report = load_mrclam(mrclam_dir, 1, start_s=700.0, duration_s=300.0)
    assert report.span_s == pytest.approx(59.8, abs=0.05)


@pytest.mark.mrclam
def test_real_window_is_a_valid_episode_with_landmark_observations(robot1, tmp_path):
    (ep, report), _, _ = robot1
    assert report.n_steps == ep.n_steps > 15000  # ~67 Hz over 300 s
    assert report.span_s == pytest.approx(300.0, abs=0.5)
    assert 0.010 < np.mean(ep.control_dt) < 0.020 and ep.control_dt[0] == 0.0
    assert ep.n_observations > 100
    assert set(np.unique(ep.obs_id)) <= set(range(6, 21))
    np.testing.assert_array_equal(ep.landmark_ids, np.arange(6, 21))
    assert report.n_dropped_robot > 0  # robot 1 sees the other robots
    assert report.n_dropped_unknown <= 2  # a spurious reading or two: below the warning
    assert ep.meta["robot"] == 1 and ep.meta["dataset"] == "dataset6"
    path = tmp_path / "robot1.npz"
    save_episode(ep, path)
    back = load_episode(path)
    np.testing.assert_array_equal(back.obs_step, ep.obs_step)
    assert back.meta["duration_s"] == 300.0 and back.meta["dataset_dir"] == ep.meta["dataset_dir"]


@pytest.mark.mrclam
def test_real_obs_step_is_the_last_step_at_or_before_the_measurement(robot1):
    (ep, report), _, raw = robot1
    m = raw.measurement
    t = m[:, 0] - report.t_ref_unix
    landmark_barcodes = [b for b, s in raw.barcode_to_subject.items() if 6 <= s <= 20]
    t = t[np.isin(m[:, 1], landmark_barcodes) & (t >= 0) & (t <= ep.control_t[-1])]
    assert len(t) == ep.n_observations
    assert np.all(ep.control_t[ep.obs_step] <= t)
    later = ep.obs_step + 1 < ep.n_steps
    assert np.all(t[later] < ep.control_t[ep.obs_step[later] + 1])


@pytest.mark.mrclam
def test_real_split_makes_each_measurement_at_its_own_stamp(robot1, mrclam_dir):
    (ep, report), _, raw = robot1
    split, split_report = load_mrclam(mrclam_dir, 1, duration_s=300.0, split_at_measurements=True)
    m = raw.measurement
    landmark_barcodes = [b for b, s in raw.barcode_to_subject.items() if 6 <= s <= 20]
    keep = np.isin(m[:, 1], landmark_barcodes)
    t = m[keep, 0] - report.t_ref_unix
    t = t[(t >= 0) & (t <= ep.control_t[-1])]
    np.testing.assert_allclose(split.control_t[split.obs_step], t, atol=1e-9)
    assert np.max(t - ep.control_t[ep.obs_step]) > 0.5  # what the split mends
    np.testing.assert_array_equal(split.obs_range, ep.obs_range)
    # every odometry time stays a step time, and dead reckoning over the finer steps ends
    # where the coarse one does: the same held commands, only integrated more finely
    assert np.all(np.isin(np.unique(ep.control_t), split.control_t))
    assert split_report.n_steps == split.n_steps > ep.n_steps
    k = int(np.searchsorted(ep.control_t, 60.0))
    j = int(np.searchsorted(split.control_t, ep.control_t[k - 1])) + 1
    coarse = propagate_block(ep.initial_pose[None], ep.odometry[:k], ep.control_dt[:k])[-1, 0]
    fine = propagate_block(split.initial_pose[None], split.odometry[:j], split.control_dt[:j])
    assert np.hypot(*(fine[-1, 0, :2] - coarse[:2])) < 0.01
    assert abs(wrap_angle(fine[-1, 0, 2] - coarse[2])) < 1e-9  # the heading integrates exactly


@pytest.mark.mrclam
def test_real_truth_matches_the_raw_rows(robot1):
    (ep, report), _, raw = robot1
    gt = raw.groundtruth
    ks = np.linspace(0, ep.n_steps - 1, 25).astype(int)
    t = ep.control_t[ks] + report.t_ref_unix
    # independent interpolation: np.interp on the unwrapped heading
    heading = wrap_angle(np.interp(t, gt[:, 0], np.unwrap(gt[:, 3])))
    np.testing.assert_allclose(ep.truth_pose[ks, 0], np.interp(t, gt[:, 0], gt[:, 1]), atol=1e-6)
    np.testing.assert_allclose(ep.truth_pose[ks, 1], np.interp(t, gt[:, 0], gt[:, 2]), atol=1e-6)
    assert np.all(np.abs(wrap_angle(ep.truth_pose[ks, 2] - heading)) < 1e-6)
    # and the nearest raw row (within one Vicon period) is within a mm and a degree
    near = np.abs(gt[:, 0][None, :] - t[:, None]).argmin(axis=1)
    assert np.all(np.hypot(*(ep.truth_pose[ks, :2] - gt[near, 1:3]).T) < 1e-3)
    assert np.all(np.abs(wrap_angle(ep.truth_pose[ks, 2] - gt[near, 3])) < np.radians(1.0))
    np.testing.assert_allclose(interpolate_pose(gt, gt[100:110, 0]), gt[100:110, 1:], atol=1e-9)


@pytest.mark.mrclam
def test_real_run_is_cut_to_the_truth_span(robot1):
    _, (ep, report), raw = robot1
    assert ep.control_t[-1] + report.t_ref_unix <= raw.groundtruth[-1, 0]
    assert raw.odometry[-1, 0] - raw.groundtruth[-1, 0] > 100.0  # the data fact the cut handles
    assert report.truth_cut_end_s == pytest.approx(128.1, abs=0.5)
    assert report.span_s == pytest.approx(759.8, abs=0.5)


@pytest.mark.mrclam
def test_real_dead_reckoning_drifts_a_little(robot1):
    (ep, _), _, _ = robot1
    k_end = int(np.searchsorted(ep.control_t, 60.0))
    path = propagate_block(ep.initial_pose[None], ep.odometry[:k_end], ep.control_dt[:k_end])[:, 0]
    errors = np.hypot(*(path[:, :2] - ep.truth_pose[:k_end, :2]).T)
    pose = path[-1]
    assert max(errors) < 3.0
    assert errors[-1] > 0.01  # the command is not the true motion
    assert abs(wrap_angle(pose[2] - ep.truth_pose[k_end - 1, 2])) < 1.0


@pytest.mark.mrclam
def test_real_hide_ids(robot1, mrclam_dir):
    (ep, _), _, _ = robot1
    hidden, _ = load_mrclam(mrclam_dir, 1, duration_s=300.0, hide_ids=True)
    assert np.all(hidden.obs_id == -1)
    np.testing.assert_array_equal(hidden.obs_true_id, ep.obs_id)


@pytest.fixture
def robot1_copy(mrclam_dir, tmp_path):
    for name in (
        "Barcodes.dat",
        "Landmark_Groundtruth.dat",
        "Robot1_Odometry.dat",
        "Robot1_Measurement.dat",
        "Robot1_Groundtruth.dat",
    ):
        shutil.copy(mrclam_dir / name, tmp_path / name)
    return tmp_path


@pytest.mark.mrclam
def test_real_corrupted_line_names_file_and_line(robot1_copy):
    path = robot1_copy / "Robot1_Groundtruth.dat"
    lines = path.read_text().splitlines(keepends=True)
    lines[999] = lines[999].replace(".", ",", 1)
    path.write_text("".join(lines))
    with pytest.raises(DatasetError, match=r"Robot1_Groundtruth\.dat', line 1000 "):
        load_mrclam(robot1_copy, 1)


@pytest.mark.mrclam
def test_real_missing_file_names_the_path(robot1_copy):
    (robot1_copy / "Robot1_Measurement.dat").unlink()
    with pytest.raises(DatasetError, match="Robot1_Measurement.dat' does not exist"):
        load_mrclam(robot1_copy, 1)
