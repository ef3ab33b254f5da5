"""The files a run writes into its output directory, each written atomically.

Every writer builds the whole file in a temporary sibling (``.name.tmp-XXXX``) and moves it into
place with :func:`os.replace`, so a crash or a full disk mid-write leaves any earlier version of
the file whole and never a truncated one.

==================  ===========================================================================
file                contents
==================  ===========================================================================
``metrics.json``    one flat JSON object (:func:`write_metrics`)
``trajectory.csv``  ``time_s``, true and estimated pose, the estimate's standard deviations
``landmarks.csv``   true and estimated landmarks by id, with the estimate's covariance
``groundtruth.tum`` TUM trajectory format ``timestamp tx ty tz qx qy qz qw`` (evo reads it)
``estimate.tum``    the same for the estimated pose
==================  ===========================================================================
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO

import numpy as np

from hybridslam.angles import wrap_angle

__all__ = [
    "atomic_writer",
    "write_atomic",
    "write_metrics",
    "write_trajectory_csv",
    "write_landmarks_csv",
    "write_tum",
    "yaw_to_quaternion",
    "read_tum",
]


def _read_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_UMASK = _read_umask()


@contextlib.contextmanager
def atomic_writer(path: str | os.PathLike, mode: str = "w"):
    """Open a temporary file beside ``path``; on a clean exit move it onto ``path``.

    On an exception the temporary file is removed and ``path`` is left as it was.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.tmp-")
    try:
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; give what open() would
        with os.fdopen(fd, mode) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_atomic(path: str | os.PathLike, write: Callable[[IO], None], mode: str = "w") -> Path:
    """Call ``write(fh)`` on a temporary file and move it onto ``path``."""
    with atomic_writer(path, mode) as fh:
        write(fh)
    return Path(path)


def _json_value(v):
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, np.ndarray):
        return [_json_value(x) for x in v.tolist()]
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {str(k): _json_value(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json_value(x) for x in v]
    return v


def write_metrics(path, metrics: dict) -> Path:
    """``metrics`` as indented JSON; numpy scalars become numbers, NaN and inf become null."""
    text = json.dumps(_json_value(metrics), indent=2, allow_nan=False) + "\n"
    return write_atomic(path, lambda fh: fh.write(text))


def _fmt(x) -> str:
    return "" if x is None or not np.isfinite(x) else repr(float(x))


def _write_csv(path, header: list[str], rows) -> Path:
    def write(fh):
        fh.write(",".join(header) + "\n")
        for row in rows:
            fh.write(",".join(_fmt(x) if not isinstance(x, str) else x for x in row) + "\n")

    return write_atomic(path, write)


def write_trajectory_csv(path, time_s, est_pose, est_cov, true_pose=None) -> Path:
    """One row per control step; empty cells where there is no truth.

    Parameters
    ----------
    time_s : (K,) [s]
    est_pose : (K, 3) [m, m, rad]; est_cov : (K, 3, 3)
    true_pose : (K, 3) [m, m, rad] or None
    """
    k = len(time_s)
    true_pose = np.full((k, 3), np.nan) if true_pose is None else np.asarray(true_pose)
    std = np.sqrt(np.clip(np.diagonal(np.asarray(est_cov), axis1=1, axis2=2), 0.0, None))
    header = ["time_s", "true_x_m", "true_y_m", "true_theta_rad", "est_x_m", "est_y_m",
              "est_theta_rad", "est_std_x_m", "est_std_y_m", "est_std_theta_rad"]
    table = np.column_stack([time_s, true_pose, est_pose, std])
    return _write_csv(path, header, table.tolist())


def write_landmarks_csv(path, true_ids, true_xy, est_ids, est_xy, est_cov) -> Path:
    """One row per landmark id that is true or estimated (or both), sorted by id.

    An estimate whose id is no true landmark (an unknown-association slot number, or no truth)
    has empty truth cells; a true landmark never mapped has empty estimate cells.
    """
    true_ids = np.zeros(0, int) if true_ids is None else np.asarray(true_ids)
    true_xy = np.zeros((0, 2)) if true_xy is None else np.asarray(true_xy)
    truth = {int(i): xy for i, xy in zip(true_ids, true_xy, strict=True)}
    est = {int(i): (xy, c) for i, xy, c in zip(np.asarray(est_ids), est_xy, est_cov,
                                                        strict=True)}
    nan2 = (np.nan, np.nan)
    rows = []
    for i in sorted(set(truth) | set(est)):
        t = truth.get(i, nan2)
        e, c = est.get(i, (nan2, np.full((2, 2), np.nan)))
        rows.append([str(i), t[0], t[1], e[0], e[1], c[0][0], c[0][1], c[1][1],
                     "1" if i in est else "0"])
    header = ["id", "true_x_m", "true_y_m", "est_x_m", "est_y_m", "est_cov_xx_m2",
              "est_cov_xy_m2", "est_cov_yy_m2", "mapped"]
    return _write_csv(path, header, rows)


def yaw_to_quaternion(yaw) -> np.ndarray:
    """(K, 4) ``[qx, qy, qz, qw]`` of rotations by ``yaw`` (K,) [rad] about z."""
    half = 0.5 * np.asarray(yaw, dtype=float)
    zero = np.zeros_like(half)
    return np.column_stack([zero, zero, np.sin(half), np.cos(half)])


def write_tum(path, time_s, pose) -> Path:
    """TUM RGB-D trajectory file: ``timestamp tx ty tz qx qy qz qw`` per line, z = 0.

    Parameters
    ----------
    time_s : (K,) [s]; pose : (K, 3) [m, m, rad]
    """
    pose = np.asarray(pose, dtype=float)
    quat = yaw_to_quaternion(pose[:, 2])
    table = np.column_stack([time_s, pose[:, :2], np.zeros(len(pose)), quat])

    def write(fh):
        fh.write("# timestamp tx ty tz qx qy qz qw\n")
        np.savetxt(fh, table, fmt="%.9f")

    return write_atomic(path, write)


def read_tum(path) -> tuple[np.ndarray, np.ndarray]:
    """Read a TUM file back: ``time_s`` (K,) and planar pose (K, 3) [m, m, rad]."""
    table = np.loadtxt(path, comments="#", ndmin=2)
    yaw = 2.0 * np.arctan2(table[:, 6], table[:, 7])
    return table[:, 0], np.column_stack([table[:, 1], table[:, 2], wrap_angle(yaw)])


def read_metrics(path) -> dict:
    """A ``metrics.json`` back as a dict."""
    return json.loads(Path(path).read_text())
