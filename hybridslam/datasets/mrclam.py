"""Loader of the UTIAS Multi-Robot Cooperative Localization and Mapping dataset (MRCLAM).

K. Y. K. Leung, Y. Halpern, T. D. Barfoot, H. H. T. Liu, "The UTIAS Multi-Robot Cooperative
Localization and Mapping Dataset", IJRR 30(8):969-974, 2011. Download (9 datasets, 5 robots
each): http://asrl.utias.utoronto.ca/datasets/mrclam/ . The files are never copied into this
repository; :func:`load_mrclam` reads them where the user unpacked them.

The contract: ``load_mrclam(dataset_dir, robot) -> (Episode, LoadReport)``; its options, and
where to find the folder, are :class:`MrclamOptions` (the app's ``dataset=mrclam`` schema is
derived from it).

Files of one dataset folder (whitespace separated, header lines start with ``#``):

===========================  ===================================================================
``Barcodes.dat``             subject, barcode (subjects 1-5 are robots, 6-20 landmarks)
``Landmark_Groundtruth.dat`` subject, x [m], y [m], x std [m], y std [m]
``RobotN_Odometry.dat``      time [s], commanded v [m/s], commanded omega [rad/s]
``RobotN_Measurement.dat``   time [s], BARCODE, range [m], bearing [rad]
``RobotN_Groundtruth.dat``   time [s], x [m], y [m], heading [rad] (Vicon, about 64 Hz)
===========================  ===================================================================

How the episode is built:

* Landmark ids are the dataset's subject numbers 6..20, found from the measured barcode through
  the dataset's own ``Barcodes.dat`` (the mapping differs between datasets). Measurements of
  robots (subjects 1-5) and of barcodes in no table are dropped and counted in the report; a
  :class:`~hybridslam.errors.DatasetWarning` says so when more than 1 % (and at least
  ``UNKNOWN_WARN_MIN``) of the window's non-robot measurements carry an unknown barcode, which
  points at another dataset's ``Barcodes.dat`` (dataset 6: 0-2 per robot, about 0.05 %).
* A window that reaches past the end of the data (``start_s + duration_s`` beyond the last
  odometry row inside the truth span: a late window, or a file cut short) is shortened to the
  data, with a :class:`~hybridslam.errors.DatasetWarning` naming the window asked for and the
  span obtained when the episode is more than ``SHORT_WINDOW_WARN_S`` (1 s) shorter than asked.
* The run is cut to the span that has ground truth (in dataset 6, robot 1's truth ends 128 s
  before its odometry). Time zero is the first odometry row inside that span; ``control_t`` is
  in seconds from it and the window is ``[start_s, start_s + duration_s]``.
* One control step per odometry row in the window. Step ``k >= 1`` lasts from row ``k - 1`` to
  row ``k`` and carries the command of row ``k - 1`` (zero-order hold: the command logged at
  ``t_k`` acts during ``[t_k, t_k+1)``). Step 0 is zero-length and ends at the first row, where
  ``initial_pose`` is taken from the truth; zero-length steps inside the file are kept.
* A measurement at time ``t`` gets ``obs_step`` = the last step ending at or before ``t``;
  measurements before the first or after the last step of the window are dropped.
* ``truth_pose`` is the Vicon pose linearly interpolated to ``control_t`` (heading on the circle).

The odometry is the logged COMMAND, not encoders: it leads the true motion by about 0.18 s
(0.16-0.19 s in omega, 0.23-0.25 s in v) and overstates it: the true speed and turn rate are
about 0.92x and 0.8x the command at the control rate (0.93-0.96x both, over 5 s). Its errors are
thus biased and correlated over seconds, and the default ``odometry_std`` is far larger than the
white residual; ``docs/datasets.md`` gives the measurements and ``benchmarks/mrclam_noise.py``
reproduces them. ``time_shift_s`` and ``gain_correction`` undo lead and gains (default: raw).
"""

from __future__ import annotations

import os
import warnings
from dataclasses import asdict, dataclass, fields

import numpy as np

from ..angles import wrap_angle
from ..checks import check_int, set_fields
from ..episode import Episode, cleaned_episode
from ..errors import ConfigError, DatasetError, DatasetWarning
from .paths import resolved_note

__all__ = [
    "DOWNLOAD_URL",
    "LoadReport",
    "MrclamOptions",
    "MrclamRaw",
    "ODOMETRY_STD",
    "OBSERVATION_STD",
    "interpolate_pose",
    "load_mrclam",
    "locate_dataset",
    "read_raw",
    "read_table",
]

DOWNLOAD_URL = "http://asrl.utias.utoronto.ca/datasets/mrclam/"
ROBOT_SUBJECTS = (1, 2, 3, 4, 5)

# Nominal noise, measured on dataset 6 by benchmarks/mrclam_noise.py (docs/datasets.md): the
# odometry std is the per-step white noise whose dead-reckoning spread over 1-5 s matches the
# command's drift (the white residual is only 0.02 m/s, 0.1 rad/s); the observation std is the
# central-95 % spread of the range and bearing residuals, rounded up.
UNKNOWN_WARN_SHARE = 0.01  # of the window's non-robot measurements
UNKNOWN_WARN_MIN = 5
#: a window that reaches past the end of the data and comes out more than this shorter than its
#: duration_s [s] warns (one odometry pause of the log lasts about 1 s)
SHORT_WINDOW_WARN_S = 1.0
ODOMETRY_STD = (0.10, 0.25)  # [m/s, rad/s]
OBSERVATION_STD = (0.20, 0.02)  # [m, rad]


@dataclass(frozen=True)
class LoadReport:
    """What :func:`load_mrclam` kept and dropped. Times in seconds."""

    dataset_dir: str
    robot: int
    n_steps: int
    n_zero_steps: int  # zero-length control steps kept (the first one included)
    max_dt_s: float  # longest control step
    n_observations: int
    n_dropped_robot: int  # measurements of other robots (subjects 1-5), inside the window
    n_dropped_unknown: int  # measurements whose barcode is in no table, inside the window
    n_outside_window: int  # measurement rows outside the episode's time span
    t_ref_unix: float  # time zero of control_t: first odometry row inside the truth span
    t_start_s: float  # control_t[0]
    span_s: float  # control_t[-1] - control_t[0]
    truth_cut_start_s: float  # odometry before the first ground-truth row, dropped
    truth_cut_end_s: float  # odometry after the last ground-truth row, dropped

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class MrclamRaw:
    """The raw tables of one robot, as in the files (times in Unix seconds)."""

    odometry: np.ndarray  # (R, 3) [s, m/s, rad/s]
    measurement: np.ndarray  # (P, 4) [s, barcode, m, rad]
    groundtruth: np.ndarray  # (G, 4) [s, m, m, rad], strictly increasing time
    barcode_to_subject: dict[int, int]
    landmark_ids: np.ndarray  # (N,) subject numbers
    landmarks: np.ndarray  # (N, 2) [m]


def _bad_line(path: str, ncols: int) -> tuple[int, str, str] | None:
    """The first data line of ``path`` that is not ``ncols`` finite numbers: (line, text, why)."""
    with open(path, encoding="utf-8", errors="replace") as fh:
        for lineno, line in enumerate(fh, start=1):
            fields = line.split("#", 1)[0].split()
            if not fields:
                continue
            if len(fields) != ncols:
                return lineno, line.rstrip("\n"), f"has {len(fields)} columns, expected {ncols}"
            try:
                values = [float(f) for f in fields]
            except ValueError:
                return lineno, line.rstrip("\n"), "holds a non-numeric value"
            if not all(np.isfinite(values)):
                return lineno, line.rstrip("\n"), "holds a non-finite value"
    return None


def read_table(path: str | os.PathLike, ncols: int) -> np.ndarray:
    """Read a whitespace-separated table with ``#`` comments as ``(rows, ncols)`` floats.

    Raises :class:`DatasetError` naming the file, and for a malformed row its line number.
    """
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise DatasetError(f"MRCLAM file '{path}' does not exist (download: {DOWNLOAD_URL})")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # loadtxt warns on a header-only file
            table = np.loadtxt(path, comments="#", dtype=np.float64, ndmin=2)
    except (ValueError, OSError) as err:
        bad = _bad_line(path, ncols)
        if bad is None:
            raise DatasetError(f"MRCLAM file '{path}' cannot be read: {err}") from err
        lineno, text, why = bad
        raise DatasetError(f"MRCLAM file '{path}', line {lineno} {why}: {text!r}") from err
    if table.size == 0:
        return np.zeros((0, ncols))
    if table.shape[1] != ncols or not np.all(np.isfinite(table)):
        bad = _bad_line(path, ncols)
        if bad is None:
            raise DatasetError(f"MRCLAM file '{path}' is not a table of {ncols} finite columns")
        lineno, text, why = bad
        raise DatasetError(f"MRCLAM file '{path}', line {lineno} {why}: {text!r}")
    return table


def locate_dataset(root: str | os.PathLike, dataset: int = 6) -> str:
    """The dataset folder: ``root`` itself if it holds ``Barcodes.dat``, else ``root/datasetN``.

    Raises :class:`DatasetError` naming the paths tried and where to download the data.
    """
    root = os.fspath(root)
    for folder in (root, os.path.join(root, f"dataset{dataset}")):
        if os.path.isfile(os.path.join(folder, "Barcodes.dat")):
            return folder
    raise DatasetError(
        f"no MRCLAM dataset at '{root}' (nor '{os.path.join(root, f'dataset{dataset}')}')"
        f"{resolved_note(root)}: a dataset folder holds Barcodes.dat; download from "
        f"{DOWNLOAD_URL}"
    )


def _require_rows(table: np.ndarray, path: str) -> np.ndarray:
    if table.shape[0] == 0:
        raise DatasetError(f"MRCLAM file '{path}' holds no data rows")
    return table


def _data_lines(path: str):
    """The line numbers of ``path``'s data rows, in order (comments and blank lines skipped)."""
    with open(path, encoding="utf-8", errors="replace") as fh:
        return [n for n, line in enumerate(fh, start=1) if line.split("#", 1)[0].split()]


def _barcodes(codes: np.ndarray, path: str) -> dict[int, int]:
    """``Barcodes.dat`` as ``{barcode: subject}``: integers, each subject and barcode once."""
    lines = _data_lines(path)
    for row, (subject, code) in enumerate(codes):
        if subject != np.round(subject) or code != np.round(code):
            raise DatasetError(f"MRCLAM file '{path}', line {lines[row]}: subject and barcode "
                               f"must be integers, got {subject:g} {code:g}")
    for col, what in ((0, "subject"), (1, "barcode")):
        values, counts = np.unique(codes[:, col], return_counts=True)
        if np.any(counts > 1):
            v = values[counts > 1][0]
            rows = np.flatnonzero(codes[:, col] == v)
            raise DatasetError(f"MRCLAM file '{path}': {what} {v:g} appears on lines "
                               f"{', '.join(str(lines[r]) for r in rows)}; each must appear once")
    return {int(b): int(s) for s, b in codes}


def _check_landmarks(ids: np.ndarray, barcode_to_subject: dict, files: dict) -> None:
    """Every landmark of ``Landmark_Groundtruth.dat`` is a landmark subject with a barcode (a
    landmark without one would silently lose all its measurements)."""
    have = set(barcode_to_subject.values())
    path = files["Landmark_Groundtruth.dat"]
    for subject in ids:
        if subject != np.round(subject) or int(subject) in ROBOT_SUBJECTS:
            raise DatasetError(f"MRCLAM file '{path}': landmark subject {subject:g} is not a "
                               f"landmark's number (robots are {ROBOT_SUBJECTS})")
        if int(subject) not in have:
            raise DatasetError(f"MRCLAM landmark {int(subject)} of '{path}' has no barcode in "
                               f"'{files['Barcodes.dat']}' (is the file cut short?)")


def _require_time_order(table: np.ndarray, path: str) -> None:
    """The rows' stamps never decrease; the first that does is named with its line."""
    back = np.flatnonzero(np.diff(table[:, 0]) < 0) if len(table) > 1 else []
    if len(back):
        row = int(back[0]) + 1
        raise DatasetError(f"MRCLAM file '{path}', line {_data_lines(path)[row]}: time "
                           f"{table[row, 0]:.3f} s is before the row above's "
                           f"{table[row - 1, 0]:.3f} s (the files are sorted by time: a "
                           "corrupt stamp?)")


def read_raw(dataset_dir: str | os.PathLike, robot: int) -> MrclamRaw:
    """Read the five tables of ``robot`` (1-5) in ``dataset_dir``, checked: a row out of time
    order, a repeated barcode or subject, a landmark without a barcode is a
    :class:`DatasetError` naming the file (and the line)."""
    if (
        isinstance(robot, bool)
        or not isinstance(robot, int | np.integer)
        or (robot not in ROBOT_SUBJECTS)
    ):
        raise ConfigError(f"MRCLAM robot must be one of {ROBOT_SUBJECTS}, got {robot!r}")
    root = os.fspath(dataset_dir)
    if not os.path.isdir(root):
        raise DatasetError(f"MRCLAM dataset folder '{root}' does not exist ({DOWNLOAD_URL})")
    files = {
        name: os.path.join(root, name) for name in ("Barcodes.dat", "Landmark_Groundtruth.dat")
    }
    for kind in ("Odometry", "Measurement", "Groundtruth"):
        files[kind] = os.path.join(root, f"Robot{robot}_{kind}.dat")

    codes = _require_rows(read_table(files["Barcodes.dat"], 2), files["Barcodes.dat"])
    barcode_to_subject = _barcodes(codes, files["Barcodes.dat"])
    marks = _require_rows(
        read_table(files["Landmark_Groundtruth.dat"], 5), files["Landmark_Groundtruth.dat"]
    )
    _check_landmarks(marks[:, 0], barcode_to_subject, files)
    odometry = _require_rows(read_table(files["Odometry"], 3), files["Odometry"])
    measurement = read_table(files["Measurement"], 4)
    truth = _require_rows(read_table(files["Groundtruth"], 4), files["Groundtruth"])

    # The files are time-sorted. A row out of order is a corrupt stamp, not a shuffle: sorting
    # would move its reading (or, in the truth, stretch the span and interpolate across it).
    for table, path in ((odometry, files["Odometry"]), (measurement, files["Measurement"]),
                        (truth, files["Groundtruth"])):
        _require_time_order(table, path)
    # Interpolation needs strictly increasing truth times: keep the first of equal stamps.
    truth = truth[np.concatenate([[True], np.diff(truth[:, 0]) > 0])]
    return MrclamRaw(
        odometry=odometry,
        measurement=measurement,
        groundtruth=truth,
        barcode_to_subject=barcode_to_subject,
        landmark_ids=marks[:, 0].astype(np.int64),
        landmarks=marks[:, 1:3].copy(),
    )


def interpolate_pose(groundtruth: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Linear interpolation of ``groundtruth`` (G, 4) [s, m, m, rad] at times ``t`` (n,) [s].

    Returns ``(n, 3)`` [m, m, rad]; the heading is interpolated along the shorter arc. Times
    must lie inside the truth span (no extrapolation).
    """
    gt_t = groundtruth[:, 0]
    t = np.asarray(t, dtype=np.float64)
    if t.size and (t.min() < gt_t[0] or t.max() > gt_t[-1]):
        raise DatasetError(
            f"cannot interpolate ground truth at t in [{t.min()}, {t.max()}] s: "
            f"truth spans [{gt_t[0]}, {gt_t[-1]}] s"
        )
    i = np.clip(np.searchsorted(gt_t, t, side="right") - 1, 0, len(gt_t) - 2)
    frac = (t - gt_t[i]) / (gt_t[i + 1] - gt_t[i])
    a, b = groundtruth[i, 1:], groundtruth[i + 1, 1:]
    xy = a[:, :2] + frac[:, None] * (b[:, :2] - a[:, :2])
    heading = wrap_angle(a[:, 2] + frac * wrap_angle(b[:, 2] - a[:, 2]))
    return np.column_stack([xy, heading])


def _std_pair(name: str, value) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (2,) or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ConfigError(f"MRCLAM option '{name}' must be two positive std-devs, got {value!r}")
    return arr


@dataclass(frozen=True)
class MrclamOptions:
    """Which MRCLAM recording to load and how: the keyword defaults of :func:`load_mrclam`
    (written here once) plus where the dataset is.

    Attributes
    ----------
    path : a folder holding ``datasetN/`` folders, or a dataset folder itself (required to load)
    dataset : N of the ``datasetN`` folder under ``path`` (unused when ``path`` is one)
    robot : 1-5
    start_s, duration_s, hide_ids, odometry_std, observation_std, time_shift_s,
    gain_correction, split_at_measurements : see :func:`load_mrclam`
    """

    path: str | None = None
    dataset: int = 6
    robot: int = 1
    start_s: float = 0.0
    duration_s: float | None = None
    hide_ids: bool = False
    odometry_std: tuple[float, float] = ODOMETRY_STD
    observation_std: tuple[float, float] = OBSERVATION_STD
    time_shift_s: float = 0.0
    gain_correction: tuple[float, float] = (1.0, 1.0)
    split_at_measurements: bool = False

    def __post_init__(self):
        if isinstance(self.dataset, bool) or not isinstance(self.dataset, int):
            raise ConfigError(f"dataset.dataset must be a dataset number (1-9), "
                              f"got {self.dataset!r}")
        set_fields(self, robot=check_int("dataset", "robot", self.robot, lo=1,
                                         hi=max(ROBOT_SUBJECTS)))
        for name in ("odometry_std", "observation_std", "gain_correction"):
            value = getattr(self, name)
            if isinstance(value, list):  # what a YAML file or OmegaConf gives
                set_fields(self, **{name: tuple(value)})

    def load(self, invalid_readings: str = "error") -> Episode:
        """Find the dataset folder (:func:`locate_dataset`) and load :attr:`robot` from it;
        ``meta['world_name']`` names the recording (``mrclam-dataset6-robot1``) and
        ``meta['load_report']`` holds the :class:`LoadReport` as a dict. ``invalid_readings``
        (``error`` | ``drop``): :mod:`hybridslam.readings`."""
        if self.path in (None, ""):
            raise ConfigError("MRCLAM option 'path' is required: a folder holding dataset6/ "
                              "(etc.) or a dataset folder")
        folder = locate_dataset(os.path.expanduser(str(self.path)), self.dataset)
        window = {f.name: getattr(self, f.name) for f in fields(self)
                  if f.name not in ("path", "dataset", "robot")}
        episode, report = load_mrclam(folder, self.robot, **window,
                                      invalid_readings=invalid_readings)
        episode.meta["world_name"] = f"mrclam-{os.path.basename(folder)}-robot{self.robot}"
        episode.meta["load_report"] = report.as_dict()
        return episode


def _warn_unknown_barcodes(n_unknown: int, n_candidates: int, root: str, robot: int) -> None:
    if n_unknown >= UNKNOWN_WARN_MIN and n_unknown > UNKNOWN_WARN_SHARE * n_candidates:
        warnings.warn(
            f"MRCLAM robot {robot} in '{root}': {n_unknown} of the window's {n_candidates} "
            f"measurements of non-robots ({100 * n_unknown / n_candidates:.1f} %) carry a barcode "
            f"in no row of Barcodes.dat and are dropped; is Barcodes.dat this dataset's own?",
            DatasetWarning, stacklevel=3)


def _warn_short_window(start_s: float, duration_s: float | None, first_s: float, last_s: float,
                       data_end_s: float, odometry_end_s: float, truth_end_s: float, root: str,
                       robot: int) -> None:
    """Warn when the window reaches past the end of the data (odometry inside the truth span)
    and the episode is more than ``SHORT_WINDOW_WARN_S`` shorter than ``duration_s``: a window
    too late, or a file cut short by a download. All times are seconds from time zero."""
    if duration_s is None or start_s + duration_s <= data_end_s:
        return  # to the end of the data by request, or a window inside the data
    span = last_s - first_s
    if duration_s - span <= SHORT_WINDOW_WARN_S:
        return
    ends = (f"the odometry ends at {odometry_end_s:.1f} s" if odometry_end_s <= truth_end_s
            else f"the ground truth ends at {truth_end_s:.1f} s (the odometry at "
                 f"{odometry_end_s:.1f} s)")
    warnings.warn(
        f"MRCLAM robot {robot} in '{root}': the window start_s={start_s:g} s, "
        f"duration_s={duration_s:g} s asks for [{start_s:g}, {start_s + duration_s:g}] s but "
        f"{ends}: the episode spans [{first_s:.1f}, {last_s:.1f}] s, {span:.1f} s of the "
        f"{duration_s:g} s asked for (a window past the end of the recording, or a file cut "
        f"short?)", DatasetWarning, stacklevel=3)


def load_mrclam(
    dataset_dir: str | os.PathLike,
    robot: int,
    start_s: float = MrclamOptions.start_s,
    duration_s: float | None = MrclamOptions.duration_s,
    hide_ids: bool = MrclamOptions.hide_ids,
    odometry_std=MrclamOptions.odometry_std,
    observation_std=MrclamOptions.observation_std,
    time_shift_s: float = MrclamOptions.time_shift_s,
    gain_correction=MrclamOptions.gain_correction,
    split_at_measurements: bool = MrclamOptions.split_at_measurements,
    invalid_readings: str = "error",
) -> tuple[Episode, LoadReport]:
    """Load one robot of one MRCLAM dataset folder as an :class:`~hybridslam.episode.Episode`.

    Parameters
    ----------
    dataset_dir : folder holding ``Barcodes.dat`` and ``RobotN_*.dat`` (e.g. ``.../dataset6``)
    robot : 1-5
    start_s, duration_s : the window [s], from the first odometry row with ground truth;
        ``duration_s=None`` runs to the end of the truth span.
    hide_ids : set ``obs_id`` to -1 (unknown association); ``obs_true_id`` keeps the ids.
    invalid_readings : ``error`` | ``drop`` non-finite or implausible odometry and
        observations (:func:`hybridslam.episode.cleaned_episode`)
    odometry_std : ``(v, omega)`` [m/s, rad/s], nominal per-step std-dev (diagonal
        ``odometry_cov``); the default is sized for the command's correlated error.
    observation_std : ``(range, bearing)`` [m, rad] (diagonal ``observation_cov``).
    time_shift_s : [s] added to odometry times; about +0.18 undoes the command's lead.
    gain_correction : ``(v, omega)`` factors in (0, 10] applied to the odometry; about
        (0.94, 0.94) undoes the command's gains over seconds (measured true/command, see
        docs/datasets.md).
    split_at_measurements : False (the default): a measurement belongs to the last odometry
        step at or before its stamp, up to one odometry gap earlier (robot 1: 9 % of them more
        than 0.05 s, 1 % more than 0.45 s, where the log pauses for about 1 s). True: a step
        ends at every measurement stamp inside an odometry interval, the interval's held
        command split between its parts, so each measurement is made at its own time.

    Returns
    -------
    (Episode, LoadReport)
    """
    odo_std = _std_pair("odometry_std", odometry_std)
    obs_std = _std_pair("observation_std", observation_std)
    gains = np.asarray(gain_correction, dtype=np.float64)
    # a factor of 0 stops the robot and a negative one reverses it: no correction of a gain
    if gains.shape != (2,) or not np.all(np.isfinite(gains)) or np.any(gains <= 0) \
            or np.any(gains > 10):
        raise ConfigError(
            "MRCLAM option 'gain_correction' must be two factors in (0, 10] (true motion over "
            f"the command's, about 0.94), got {gain_correction!r}"
        )
    for name, value in (("start_s", start_s), ("time_shift_s", time_shift_s)):
        if not np.isfinite(value):
            raise ConfigError(f"MRCLAM option '{name}' must be finite [s], got {value!r}")
    if start_s < 0:
        raise ConfigError(f"MRCLAM option 'start_s' must be >= 0 [s], got {start_s!r}")
    if duration_s is not None and not (np.isfinite(duration_s) and duration_s > 0):
        raise ConfigError(f"MRCLAM option 'duration_s' must be > 0 [s] or None, got {duration_s!r}")

    raw = read_raw(dataset_dir, robot)
    root = os.fspath(dataset_dir)
    odo = raw.odometry.copy()
    odo[:, 0] += time_shift_s
    odo[:, 1:] *= gains
    gt_t0, gt_t1 = raw.groundtruth[0, 0], raw.groundtruth[-1, 0]
    in_truth = (odo[:, 0] >= gt_t0) & (odo[:, 0] <= gt_t1)
    if not np.any(in_truth):
        raise DatasetError(
            f"MRCLAM robot {robot} in '{root}': no odometry row lies inside the ground-truth "
            f"span [{gt_t0}, {gt_t1}] s"
        )
    truth_cut_start = max(0.0, float(gt_t0 - odo[0, 0]))
    truth_cut_end = max(0.0, float(odo[-1, 0] - gt_t1))
    odo = odo[in_truth]
    t_ref = float(odo[0, 0])
    rel = odo[:, 0] - t_ref
    t_stop = np.inf if duration_s is None else start_s + duration_s
    rows = odo[(rel >= start_s) & (rel <= t_stop)]
    if rows.shape[0] == 0:
        raise ConfigError(
            f"MRCLAM window start_s={start_s} s, duration_s={duration_s} s holds no odometry of "
            f"robot {robot} (truth span lasts {rel[-1]:.1f} s)"
        )
    _warn_short_window(start_s, duration_s, float(rows[0, 0] - t_ref),
                       float(rows[-1, 0] - t_ref), float(rel[-1]),
                       float(raw.odometry[-1, 0] + time_shift_s - t_ref), float(gt_t1 - t_ref),
                       root, robot)

    meas = raw.measurement
    inside = (meas[:, 0] >= rows[0, 0]) & (meas[:, 0] <= rows[-1, 0])
    subjects = np.array([raw.barcode_to_subject.get(int(b), -1) for b in meas[:, 1]], np.int64)
    is_robot = np.isin(subjects, ROBOT_SUBJECTS)
    is_landmark = np.isin(subjects, raw.landmark_ids)
    keep = inside & is_landmark
    _warn_unknown_barcodes(int(np.sum(inside & ~is_robot & ~is_landmark)),
                           int(np.sum(inside & ~is_robot)), root, robot)
    obs_t = meas[keep, 0]
    obs_true_id = subjects[keep]

    # zero-order hold: the step ending at t_abs[j] carries the command of the row before it
    if split_at_measurements:
        t_abs = np.union1d(rows[:, 0], obs_t)
        held = np.searchsorted(rows[:, 0], t_abs[:-1], side="right") - 1
        odometry = np.vstack([rows[:1, 1:], rows[held, 1:]])
    else:
        t_abs = rows[:, 0]
        odometry = np.vstack([rows[:1, 1:], rows[:-1, 1:]])
    control_dt = np.concatenate([[0.0], np.diff(t_abs)])
    truth_pose = interpolate_pose(raw.groundtruth, t_abs)
    obs_step = np.searchsorted(t_abs, obs_t, side="right") - 1

    episode = cleaned_episode(dict(
        control_t=t_abs - t_ref,
        control_dt=control_dt,
        odometry=odometry,
        obs_step=obs_step,
        obs_range=meas[keep, 2],
        obs_bearing=wrap_angle(meas[keep, 3]),
        obs_id=np.full_like(obs_true_id, -1) if hide_ids else obs_true_id.copy(),
        initial_pose=truth_pose[0],
        truth_pose=truth_pose,
        landmark_ids=raw.landmark_ids,
        landmarks=raw.landmarks,
        odometry_cov=np.diag(odo_std**2),
        observation_cov=np.diag(obs_std**2),
        obs_true_id=obs_true_id,
    ), {
            "source": "UTIAS MRCLAM",
            "dataset_dir": os.path.abspath(root),
            "dataset": os.path.basename(os.path.abspath(root)),
            "robot": int(robot),
            "start_s": float(start_s),
            "duration_s": None if duration_s is None else float(duration_s),
            "t_ref_unix": t_ref,
            "hide_ids": bool(hide_ids),
            "time_shift_s": float(time_shift_s),
            "gain_correction": gains.tolist(),
            "split_at_measurements": bool(split_at_measurements),
            "landmark_id": "MRCLAM subject number (6-20)",
    }, invalid_readings, where=f"MRCLAM dataset '{os.path.abspath(root)}' robot {robot}")
    report = LoadReport(
        dataset_dir=os.path.abspath(root),
        robot=int(robot),
        n_steps=episode.n_steps,
        n_zero_steps=int(np.sum(control_dt == 0)),
        max_dt_s=float(control_dt.max()),
        n_observations=episode.n_observations,
        n_dropped_robot=int(np.sum(inside & is_robot)),
        n_dropped_unknown=int(np.sum(inside & ~is_robot & ~is_landmark)),
        n_outside_window=int(np.sum(~inside)),
        t_ref_unix=t_ref,
        t_start_s=float(episode.control_t[0]),
        span_s=float(episode.control_t[-1] - episode.control_t[0]),
        truth_cut_start_s=truth_cut_start,
        truth_cut_end_s=truth_cut_end,
    )
    return episode, report
