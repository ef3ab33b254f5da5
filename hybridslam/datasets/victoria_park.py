"""Loader of the Victoria Park file that ships with gtsam (``gtsam/Data/victoria_park.txt``).

The Victoria Park dataset (J. Guivant and E. Nebot, University of Sydney) is a car driven
through a park whose tree trunks are the landmarks; gtsam's copy is preprocessed into odometry
increments and landmark sightings with ids already associated. There is no ground truth, so
maps are compared with the smoothing solution (``benchmarks/victoria_park.py``).

The contract: ``load_victoria_park(path) -> Episode`` (:class:`VictoriaParkOptions` holds the
one option, for the app's ``dataset=victoria_park``). Lines (whitespace separated)::

    ODOMETRY i j dx dy dtheta c_xx c_xy c_xt c_yy c_yt c_tt
    LANDMARK i l lx ly v_xx v_xy v_yy

``ODOMETRY`` moves from pose ``i`` to pose ``j`` by ``(dx, dy, dtheta)`` in the frame of ``i``
[m, m, rad], with covariance ``c`` (upper triangle, row by row); each starts at the pose the
previous one ended at (the first at pose 0). ``LANDMARK`` sees landmark ``l`` from pose ``i``
(the current pose) at ``(lx, ly)`` in the robot's frame [m]. Pose and landmark ids share one
counter.

How the episode is built:

* one control step per ``ODOMETRY`` line, of nominal length ``control_dt = 1`` s (the file has
  no times), with ``v = hypot(dx, dy)``, negative when ``dx < 0``, and ``omega = dtheta``:
  the filters' midpoint model then moves by the same distance and turn; its chord points
  ``dtheta / 2`` off the heading where the file's points ``atan2(dy, dx)`` off, a lateral
  difference of at most 5 mm per step in this file;
* ``LANDMARK`` lines become ``obs_range = hypot(lx, ly)``, ``obs_bearing = atan2(ly, lx)``,
  ``obs_id = l``, after the step that ended at pose ``i`` (sightings from pose 0, before any
  step, get a zero-length step 0 with zero odometry);
* ``initial_pose = (0, 0, 0)``; no truth fields;
* ``odometry_cov = diag(mean c_xx, mean c_tt)`` [(m/s)^2, (rad/s)^2] per 1 s step;
* ``observation_cov`` follows what gtsam's code does with these lines (``dataset.cpp``):
  ``range std = sqrt(v_xx)`` and ``bearing std = sqrt(v_xx / 10)`` (here 0.63 m and 0.2 rad),
  from the mean ``v_xx``. gtsam's comment there reads ``v_xx`` as the uncertainty at a range of
  10 m, which would rather give ``sqrt(v_xx) / 10`` (0.063 rad, 3.2x tighter); the code's
  figure is kept so that the smoothing reference is gtsam's own, and a run can override it
  (``'variant.observation_cov=[...]'``).

Each line is checked as it is read (:class:`~hybridslam.errors.DatasetError` naming the file
and the line): the tag and the number of values, numbers that parse and are finite, the pose a
line starts from, positive variances, a landmark id >= 0 (-1 would mean "unknown" to the
filters) and a sighting away from the sensor (``(lx, ly) != (0, 0)``).
"""

from __future__ import annotations

import importlib.util
import math
import os
from dataclasses import dataclass

import numpy as np

from ..episode import Episode, cleaned_episode
from ..errors import DatasetError
from .paths import resolved_note

__all__ = ["VictoriaParkOptions", "gtsam_data_file", "load_victoria_park"]

_FIELDS = {"ODOMETRY": 12, "LANDMARK": 8}


def gtsam_data_file(name: str = "victoria_park.txt") -> str | None:
    """The path of a file in the installed gtsam wheel's ``Data`` folder, or None (gtsam not
    installed, or no such file). gtsam itself is not imported."""
    spec = importlib.util.find_spec("gtsam")
    if spec is None or not spec.submodule_search_locations:
        return None
    for folder in spec.submodule_search_locations:
        path = os.path.join(folder, "Data", name)
        if os.path.isfile(path):
            return path
    return None


def _parse(path: str):
    odometry, odo_cov, sightings, pose_of_step = [], [], [], [0]
    with open(path, encoding="utf-8", errors="replace") as fh:
        for lineno, line in enumerate(fh, start=1):
            fields = line.split()
            if not fields or fields[0].startswith("#"):
                continue
            tag = fields[0]
            where = f"Victoria Park file '{path}', line {lineno}"
            if tag not in _FIELDS:
                raise DatasetError(f"{where}: unknown tag {tag!r} (expected ODOMETRY or "
                                   f"LANDMARK): {line.rstrip()!r}")
            if len(fields) != _FIELDS[tag]:
                raise DatasetError(f"{where}: {tag} has {len(fields) - 1} values, expected "
                                   f"{_FIELDS[tag] - 1}: {line.rstrip()!r}")
            try:
                a, b = int(fields[1]), int(fields[2])
                values = [float(f) for f in fields[3:]]
            except ValueError as err:
                raise DatasetError(f"{where}: non-numeric value: {line.rstrip()!r}") from err
            if not all(math.isfinite(v) for v in values):
                raise DatasetError(f"{where}: non-finite value: {line.rstrip()!r}")
            if a != pose_of_step[-1]:
                raise DatasetError(
                    f"{where}: {tag} from pose {a}, but the current pose is {pose_of_step[-1]} "
                    "(lines must follow the robot's path)"
                )
            if tag == "ODOMETRY":
                if values[3] <= 0 or values[8] <= 0:
                    raise DatasetError(f"{where}: ODOMETRY variances c_xx and c_tt must be "
                                       f"positive: {line.rstrip()!r}")
                pose_of_step.append(b)
                odometry.append(values[:3])
                odo_cov.append((values[3], values[8]))
            else:
                if b < 0:
                    raise DatasetError(f"{where}: LANDMARK id {b} must be >= 0: "
                                       f"{line.rstrip()!r}")
                if values[0] == 0 and values[1] == 0:
                    raise DatasetError(f"{where}: LANDMARK seen at the sensor itself (lx = ly "
                                       f"= 0 has no bearing): {line.rstrip()!r}")
                if values[2] <= 0:
                    raise DatasetError(f"{where}: LANDMARK variance v_xx must be positive: "
                                       f"{line.rstrip()!r}")
                steps_done = len(pose_of_step) - 1
                sightings.append((steps_done, b, values[0], values[1], values[2], values[4]))
    return odometry, odo_cov, sightings


def load_victoria_park(path: str | os.PathLike | None = None,
                       invalid_readings: str = "error") -> Episode:
    """Read gtsam's ``victoria_park.txt`` (or a file in its format) into an Episode.

    Parameters
    ----------
    path : the file; None finds it in the installed gtsam wheel (:func:`gtsam_data_file`).
    invalid_readings : ``error`` | ``drop`` (:func:`hybridslam.episode.cleaned_episode`)

    Raises :class:`DatasetError` naming the file, and for a malformed line its number.
    """
    if path is None:
        path = gtsam_data_file()
        if path is None:
            raise DatasetError(
                "victoria_park.txt ships inside the gtsam wheel, which is not installed: "
                "pip install hybridslam[smoothing], or pass the file's path"
            )
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise DatasetError(f"Victoria Park file '{path}' does not exist{resolved_note(path)}")
    odometry, odo_cov, sightings = _parse(path)
    if not odometry:
        raise DatasetError(f"Victoria Park file '{path}' holds no ODOMETRY line")
    odo = np.asarray(odometry, dtype=float)
    v = np.where(odo[:, 0] < 0, -1.0, 1.0) * np.hypot(odo[:, 0], odo[:, 1])
    controls = np.column_stack([v, odo[:, 2]])
    dt = np.ones(len(controls))
    # columns: steps done when seen (step index + 1), landmark id, lx, ly, v_xx, v_yy
    obs = np.asarray(sightings, dtype=float).reshape(-1, 6)
    step = obs[:, 0].astype(np.int64) - 1
    if np.any(step < 0):
        controls = np.vstack([[0.0, 0.0], controls])
        dt = np.concatenate([[0.0], dt])
        step = step + 1
    if len(obs) and not np.all(np.isclose(obs[:, 4], obs[:, 5])):
        raise DatasetError(f"Victoria Park file '{path}': LANDMARK covariances that are not "
                           "isotropic (v_xx != v_yy) have no range-bearing reading")
    cov = np.asarray(odo_cov, dtype=float)
    if np.any(cov <= 0):
        raise DatasetError(f"Victoria Park file '{path}': ODOMETRY variances must be positive")
    v_xx = float(np.mean(obs[:, 4])) if len(obs) else 1.0
    return cleaned_episode(dict(
        control_t=np.cumsum(dt),
        control_dt=dt,
        odometry=controls,
        obs_step=step,
        obs_range=np.hypot(obs[:, 2], obs[:, 3]),
        obs_bearing=np.arctan2(obs[:, 3], obs[:, 2]),
        obs_id=obs[:, 1].astype(np.int64),
        initial_pose=np.zeros(3),
        odometry_cov=np.diag(cov.mean(axis=0)),
        observation_cov=np.diag([v_xx, v_xx / 10.0]),
    ), {
        "source": "Victoria Park (gtsam/Data/victoria_park.txt)",
        "path": os.path.abspath(path),
        "control_dt": "nominal 1 s per ODOMETRY line; the file has no times",
        "landmark_id": "the file's landmark id",
    }, invalid_readings, where=f"Victoria Park file '{path}'")


@dataclass(frozen=True)
class VictoriaParkOptions:
    """Which Victoria Park file to load.

    Attributes
    ----------
    path : the file; None (or empty) finds it in the installed gtsam wheel
    """

    path: str | None = None

    def load(self, invalid_readings: str = "error") -> Episode:
        """The episode; ``meta['world_name']`` is ``victoria_park``."""
        path = None if self.path in (None, "") else os.path.expanduser(self.path)
        episode = load_victoria_park(path, invalid_readings)
        episode.meta["world_name"] = "victoria_park"
        return episode
