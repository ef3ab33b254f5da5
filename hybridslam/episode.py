"""The episode: one run's data, the only thing estimators read.

An episode joins the simulator (or a dataset loader) to the estimators. One recording can be
replayed through every variant, so that comparisons are paired on identical noise.

The array names are a public contract: external tools write them.

==================  ========  =====================================================================
field               shape     meaning
==================  ========  =====================================================================
``control_t``       (K,)      time at the end of control step k [s]
``control_dt``      (K,)      duration of control step k [s] (zero-length steps are allowed)
``odometry``        (K, 2)    measured ``[v, omega]`` during step k [m/s, rad/s]
``obs_step``        (J,)      index k of the control step after which observation j was taken
``obs_range``       (J,)      measured range [m]
``obs_bearing``     (J,)      measured bearing, counter-clockwise from the robot's x axis [rad]
``obs_id``          (J,)      landmark id, ``-1`` where the association is unknown
``initial_pose``    (3,)      ``[x, y, theta]`` before step 0 [m, m, rad]
==================  ========  =====================================================================

Optional fields:

==================  ========  =====================================================================
``truth_pose``      (K, 3)    true pose after each control step [m, m, rad]
``landmark_ids``    (N,)      ids of the true landmarks
``landmarks``       (N, 2)    true landmark positions [m]
``odometry_cov``    (2, 2)    nominal per-step covariance of the odometry ``[v, omega]``
                              [(m/s)^2, (rad/s)^2]
``observation_cov`` (2, 2)    nominal covariance of ``[range, bearing]`` [m^2, rad^2]
``obs_true_id``     (J,)      the true landmark id of each observation, also where ``obs_id`` is
                              hidden (-1); used to score data association
``meta_json``       ()        a JSON string of free-form provenance (world, seed, source file)
==================  ========  =====================================================================

Files are compressed ``.npz`` archives written and read without pickle.

Validation (:func:`validate`, run on construction) checks shapes, row counts, dtypes (a boolean
array is never an id or a number), finiteness, order, and these physical bounds, far beyond any
ground robot but small enough that no product in the filter overflows:

==============================  =================================================
``odometry``                    ``|v| <= 1e3`` m/s, ``|omega| <= 1e3`` rad/s
``obs_range``                   ``0 < range <= 1e6`` m (a range of exactly 0 has no bearing)
``obs_bearing``                 ``|bearing| <= 1e3`` rad (unwrapped values are allowed)
``control_dt``                  ``0 <= dt <= 1e6`` s
positions and poses             ``|x|, |y| <= 1e7`` m, ``|theta| <= 1e3`` rad
``odometry_cov``                standard deviations ``<= 1e3`` m/s, rad/s
``observation_cov``             standard deviations ``<= 1e6`` m, ``1e3`` rad
==============================  =================================================

and consistency: ``control_t[k] - control_t[k-1] == control_dt[k]`` (to 1e-5 s + 1e-6
relative), at least one step, time that advances when the steps have a duration, distinct
``landmark_ids``, ``meta`` a JSON object whose ``config`` (if any) is an object.
"""

from __future__ import annotations

import json
import os
import struct
from collections.abc import Mapping
from dataclasses import dataclass, field, fields

import numpy as np

from .errors import EpisodeError
from .readings import (  # noqa: F401  (bounds of the readings, re-exported)
    MAX_ANGLE,
    MAX_COORD,
    MAX_DT,
    MAX_RANGE,
    MAX_SPEED,
    MAX_TURN_RATE,
)

__all__ = ["Episode", "load_episode", "save_episode"]

_REQUIRED = {
    "control_t": ((None,), np.floating),
    "control_dt": ((None,), np.floating),
    "odometry": ((None, 2), np.floating),
    "obs_step": ((None,), np.integer),
    "obs_range": ((None,), np.floating),
    "obs_bearing": ((None,), np.floating),
    "obs_id": ((None,), np.integer),
    "initial_pose": ((3,), np.floating),
}
#: physical bounds per field, per column: (lower, upper, unit); see the module docstring

_POSE_BOUNDS = [(-MAX_COORD, MAX_COORD, "m"), (-MAX_COORD, MAX_COORD, "m"),
                (-MAX_ANGLE, MAX_ANGLE, "rad")]
_BOUNDS = {
    "odometry": [(-MAX_SPEED, MAX_SPEED, "m/s"), (-MAX_TURN_RATE, MAX_TURN_RATE, "rad/s")],
    "obs_range": [(-np.inf, MAX_RANGE, "m")],  # negatives and 0 have their own messages
    "obs_bearing": [(-MAX_ANGLE, MAX_ANGLE, "rad")],
    "control_dt": [(0.0, MAX_DT, "s")],
    "initial_pose": _POSE_BOUNDS,
    "truth_pose": _POSE_BOUNDS,
    "landmarks": _POSE_BOUNDS[:2],
}
#: largest standard deviation on each diagonal entry of the nominal covariances
_STD_BOUNDS = {"odometry_cov": (MAX_SPEED, MAX_TURN_RATE),
               "observation_cov": (MAX_RANGE, MAX_ANGLE)}
#: control_t differences must match control_dt to within this (absolute [s], relative)
DT_ATOL, DT_RTOL = 1e-5, 1e-6

_OPTIONAL = {
    "truth_pose": ((None, 3), np.floating),
    "landmark_ids": ((None,), np.integer),
    "landmarks": ((None, 2), np.floating),
    "odometry_cov": ((2, 2), np.floating),
    "observation_cov": ((2, 2), np.floating),
    "obs_true_id": ((None,), np.integer),
}


@dataclass
class Episode:
    """One run's odometry, observations and (optionally) ground truth. See the module docstring."""

    control_t: np.ndarray
    control_dt: np.ndarray
    odometry: np.ndarray
    obs_step: np.ndarray
    obs_range: np.ndarray
    obs_bearing: np.ndarray
    obs_id: np.ndarray
    initial_pose: np.ndarray
    truth_pose: np.ndarray | None = None
    landmark_ids: np.ndarray | None = None
    landmarks: np.ndarray | None = None
    odometry_cov: np.ndarray | None = None
    observation_cov: np.ndarray | None = None
    obs_true_id: np.ndarray | None = None
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        for name, (_, kind) in {**_REQUIRED, **_OPTIONAL}.items():
            value = getattr(self, name)
            if value is None:
                continue
            arr = np.asarray(value)
            if arr.dtype == np.bool_:
                # True/False would silently become ids or readings 1/0
                want = "integers" if np.issubdtype(kind, np.integer) else "numbers"
                raise EpisodeError(f"episode field '{name}' is boolean; it must hold {want}")
            if np.iscomplexobj(arr):  # the cast would drop the imaginary part
                raise EpisodeError(f"episode field '{name}' is complex ({arr.dtype}); it must "
                                   "hold real numbers")
            if np.issubdtype(kind, np.integer) and arr.size and not np.issubdtype(
                arr.dtype, np.integer
            ):
                if not np.all(np.isfinite(arr)) or np.any(arr != np.round(arr)):
                    raise EpisodeError(
                        f"episode field '{name}' must hold integers, got {arr.dtype}"
                    )
            # beyond int64 the cast wraps (2**64 - 1 would become -1, "unknown association")
            if np.issubdtype(kind, np.integer) and arr.size and arr.dtype.kind in "uf" and (
                    arr.max() > np.iinfo(np.int64).max or arr.min() < np.iinfo(np.int64).min):
                raise EpisodeError(f"episode field '{name}' holds integers beyond the int64 "
                                   f"range (up to {arr.max():g})")
            dtype = np.int64 if np.issubdtype(kind, np.integer) else np.float64
            try:
                setattr(self, name, np.array(arr, dtype=dtype))
            except (TypeError, ValueError) as err:
                raise EpisodeError(f"episode field '{name}' is not numeric: {err}") from err
        if not isinstance(self.meta, dict):
            raise EpisodeError(f"episode field 'meta' must be a JSON object (a dict), got "
                               f"{type(self.meta).__name__}")
        config = self.meta.get("config")
        if config is not None and not (isinstance(config, dict) and all(
                isinstance(v, dict) for v in config.values())):
            raise EpisodeError("episode field 'meta': 'config' must be an object of objects "
                               f"(robot, sensor, sim, ...), got {config!r:.60}")
        validate(self)

    # --- convenience -----------------------------------------------------------------------
    @property
    def n_steps(self) -> int:
        """K, the number of control steps."""
        return int(self.control_t.shape[0])

    @property
    def n_observations(self) -> int:
        """J, the number of range-bearing observations."""
        return int(self.obs_step.shape[0])

    @property
    def has_truth(self) -> bool:
        return self.truth_pose is not None

    @property
    def has_landmark_truth(self) -> bool:
        return self.landmarks is not None

    def arrays(self) -> dict[str, np.ndarray]:
        """All array fields that are set, by their contract names."""
        out = {}
        for f in fields(self):
            if f.name == "meta":
                continue
            value = getattr(self, f.name)
            if value is not None:
                out[f.name] = value
        return out

    def window(self, start_step: int, stop_step: int) -> Episode:
        """The steps ``[start_step, stop_step)`` as a new episode starting from the true pose there.

        The initial pose is the true pose before ``start_step`` where truth exists, else the
        episode's own initial pose (only valid for ``start_step == 0``).
        """
        if not 0 <= start_step < stop_step <= self.n_steps:
            raise EpisodeError(
                f"window [{start_step}, {stop_step}) is outside the episode's {self.n_steps} steps"
            )
        if start_step > 0 and self.truth_pose is None:
            raise EpisodeError("a window that does not start at step 0 needs truth_pose")
        sel = (self.obs_step >= start_step) & (self.obs_step < stop_step)
        init = self.initial_pose if start_step == 0 else self.truth_pose[start_step - 1]
        kw = self.arrays()
        for name in ("control_t", "control_dt", "odometry", "truth_pose"):
            if name in kw:
                kw[name] = kw[name][start_step:stop_step]
        for name in ("obs_range", "obs_bearing", "obs_id", "obs_true_id"):
            if name in kw:
                kw[name] = kw[name][sel]
        kw["obs_step"] = self.obs_step[sel] - start_step
        kw["initial_pose"] = init
        return Episode(**kw, meta=_window_meta(self.meta, start_step, stop_step))


def _window_meta(meta: dict, start_step: int, stop_step: int) -> dict:
    """``meta`` of a window: the bridged steps' odometry variance factors
    (``odometry_cov_scale``, ``[[step, factor], ...]``) kept inside the window and renumbered
    from its first step; anything else as it is (a malformed table is left for
    :func:`hybridslam.readings.episode_cov_scale` to name)."""
    out = dict(meta)
    entries = out.get("odometry_cov_scale")
    if isinstance(entries, list) and all(isinstance(e, (list, tuple)) and len(e) == 2
                                         for e in entries):
        out["odometry_cov_scale"] = [[e[0] - start_step, e[1]] for e in entries
                                     if start_step <= e[0] < stop_step]
    return out


def _check_shape(name: str, arr: np.ndarray, shape: tuple) -> None:
    if arr.ndim != len(shape) or any(
        s is not None and s != a for s, a in zip(shape, arr.shape, strict=True)
    ):
        want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
        raise EpisodeError(f"episode field '{name}' has shape {arr.shape}, expected {want}")


def validate(ep: Episode) -> None:
    """Check the episode contract; raise :class:`EpisodeError` naming the first broken field."""
    for name, (shape, _) in _REQUIRED.items():
        _check_shape(name, getattr(ep, name), shape)
    for name, (shape, _) in _OPTIONAL.items():
        if getattr(ep, name) is not None:
            _check_shape(name, getattr(ep, name), shape)
    k = ep.control_t.shape[0]
    j = ep.obs_step.shape[0]
    for name in ("control_dt", "odometry"):
        if getattr(ep, name).shape[0] != k:
            raise EpisodeError(
                f"episode field '{name}' has {getattr(ep, name).shape[0]} rows, "
                f"but control_t has {k}"
            )
    for name in ("obs_range", "obs_bearing", "obs_id", "obs_true_id"):
        value = getattr(ep, name)
        if value is not None and value.shape[0] != j:
            raise EpisodeError(
                f"episode field '{name}' has {value.shape[0]} rows, but obs_step has {j}"
            )
    for name, value in ep.arrays().items():
        if np.issubdtype(value.dtype, np.floating) and not np.all(np.isfinite(value)):
            finite = np.isfinite(value).reshape(value.shape[0], -1) if value.ndim else [[False]]
            bad = int(np.flatnonzero(~np.all(finite, axis=1))[0])
            raise EpisodeError(f"episode field '{name}' holds a non-finite value (row {bad})")
    if k == 0:
        raise EpisodeError("episode has zero control steps (field 'control_t' is empty)")
    if k and np.any(ep.control_dt < 0):
        raise EpisodeError(
            f"episode field 'control_dt' is negative at step {int(np.argmax(ep.control_dt < 0))}"
        )
    if k > 1 and np.any(np.diff(ep.control_t) < 0):
        step = int(np.argmax(np.diff(ep.control_t) < 0)) + 1
        raise EpisodeError(f"episode field 'control_t' decreases at step {step}")
    if k > 1:
        gap = np.diff(ep.control_t)
        bad = ~np.isclose(gap, ep.control_dt[1:], rtol=DT_RTOL, atol=DT_ATOL)
        if np.any(bad):
            s = int(np.argmax(bad)) + 1
            raise EpisodeError(
                f"episode fields 'control_dt' and 'control_t' disagree at step {s}: control_dt "
                f"is {ep.control_dt[s]:.6g} s but control_t advances {gap[s - 1]:.6g} s")
        if ep.control_t[-1] == ep.control_t[0] and np.any(ep.control_dt > 0):
            # steps that claim a duration while the clock stands still (a window of only
            # zero-length steps is allowed: nothing moves)
            raise EpisodeError(f"episode field 'control_t': all {k} timestamps are equal "
                               f"({ep.control_t[0]:g} s) but control_dt sums to "
                               f"{ep.control_dt.sum():g} s; the episode spans no time")
    _check_bounds(ep)
    if j:
        if ep.obs_step.min() < 0 or ep.obs_step.max() >= k:
            raise EpisodeError(f"episode field 'obs_step' must lie in [0, {k}), got "
                               f"[{ep.obs_step.min()}, {ep.obs_step.max()}]")
        if np.any(np.diff(ep.obs_step) < 0):
            raise EpisodeError("episode field 'obs_step' must be sorted (non-decreasing)")
        if np.any(ep.obs_range < 0):
            raise EpisodeError(
                f"episode field 'obs_range' is negative at row {int(np.argmax(ep.obs_range < 0))}"
            )
        if np.any(ep.obs_range == 0):
            raise EpisodeError(
                f"episode field 'obs_range' is 0 at row {int(np.argmax(ep.obs_range == 0))}; "
                "a landmark at the sensor has no bearing (drop the reading)")
        if ep.obs_id.min() < -1:
            raise EpisodeError("episode field 'obs_id' must be a landmark id >= 0 or -1 (unknown)")
    if (ep.landmarks is None) != (ep.landmark_ids is None):
        raise EpisodeError("episode fields 'landmarks' and 'landmark_ids' must be given together")
    if ep.landmarks is not None and ep.landmarks.shape[0] != ep.landmark_ids.shape[0]:
        raise EpisodeError(
            f"episode field 'landmarks' has {ep.landmarks.shape[0]} rows, "
            f"but 'landmark_ids' has {ep.landmark_ids.shape[0]}"
        )
    if ep.landmark_ids is not None:
        uniq, counts = np.unique(ep.landmark_ids, return_counts=True)
        if np.any(counts > 1):
            raise EpisodeError(f"episode field 'landmark_ids' repeats id(s) "
                               f"{uniq[counts > 1][:5].tolist()}; ids must be distinct")
    if ep.truth_pose is not None and ep.truth_pose.shape[0] != k:
        raise EpisodeError(
            f"episode field 'truth_pose' has {ep.truth_pose.shape[0]} rows, but control_t has {k}"
        )
    for name in ("odometry_cov", "observation_cov"):
        cov = getattr(ep, name)
        if cov is not None:
            if not np.allclose(cov, cov.T) or np.any(np.linalg.eigvalsh(cov) <= 0):
                raise EpisodeError(f"episode field '{name}' must be symmetric positive definite")
            top = np.asarray(_STD_BOUNDS[name]) ** 2
            if np.any(np.diag(cov) > top):
                raise EpisodeError(f"episode field '{name}' has variances {np.diag(cov)} above "
                                   f"the physical bounds {top} (standard deviations "
                                   f"{_STD_BOUNDS[name]})")


def _check_bounds(ep: Episode) -> None:
    """Every value of the bounded fields within its physical range (see the module docstring)."""
    for name, bounds in _BOUNDS.items():
        value = getattr(ep, name)
        if value is None or value.size == 0:
            continue
        # one row per record: (n,) -> (n, 1); initial_pose (3,) -> (1, 3)
        cols = value.reshape(1, 3) if name == "initial_pose" else value.reshape(value.shape[0], -1)
        for c, (lo, hi, unit) in enumerate(bounds):
            col = cols[:, c]
            bad = (col < lo) | (col > hi)
            if np.any(bad):
                row = int(np.argmax(bad))
                what = f"column {c} " if len(bounds) > 1 else ""
                raise EpisodeError(
                    f"episode field '{name}' {what}is {col[row]:.6g} {unit} at row {row}, "
                    f"outside the physical range [{lo:g}, {hi:g}] {unit}")


def save_episode(ep: Episode, path: str | os.PathLike) -> None:
    """Write ``ep`` to a compressed ``.npz`` (no pickle). Written to a temporary file first, so
    that an existing file is never left half-written."""
    path = os.fspath(path)
    if not path.endswith(".npz"):
        raise EpisodeError(f"episode file '{path}' must end in .npz")
    arrays = ep.arrays()
    arrays["meta_json"] = np.array(json.dumps(ep.meta, default=str))
    tmp = path + ".tmp.npz"
    try:
        np.savez_compressed(tmp, **arrays)
        os.replace(tmp, path)
    except BaseException:  # an error or a signal: no half-written file stays behind
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


_ZIP_MAGIC = (b"PK\x03\x04", b"PK\x05\x06")
_EOCD_SIZE = 22  # bytes of the zip end-of-central-directory record, without its comment


def _sniff(path: str) -> None:
    """Name what the file is when it cannot be an ``.npz``: missing, empty, text, ``.npy``."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(512)
    except FileNotFoundError as err:
        raise EpisodeError(f"episode file '{path}' does not exist") from err
    except IsADirectoryError as err:
        raise EpisodeError(f"episode file '{path}' is a directory, not an .npz archive") from err
    except OSError as err:
        raise EpisodeError(f"episode file '{path}' cannot be read: {err}") from err
    if not head:
        raise EpisodeError(f"episode file '{path}' is empty (0 bytes), not an .npz archive")
    if head.startswith(b"\x93NUMPY"):
        raise EpisodeError(f"episode file '{path}' holds one array (.npy), not an .npz archive")
    if not head.startswith(_ZIP_MAGIC):
        kind = "a text file" if _is_text(head) else "not a zip archive"
        raise EpisodeError(f"episode file '{path}' is {kind}, not an .npz archive "
                           f"(starts with {head[:16]!r})")


def _check_member_count(path: str, found: int) -> None:
    """Refuse an archive whose central directory lists fewer members than its end record counts.

    Python's zipfile stops reading the central directory where its recorded size ends, so one
    damaged length field there drops the members after it without an error: optional fields
    (``truth_pose``, ``landmarks``, ``meta_json``) would vanish from the episode. Each member's
    bytes are guarded by its CRC-32, but a missing member has none to check."""
    with open(path, "rb") as fh:
        fh.seek(0, os.SEEK_END)
        size = fh.tell()
        fh.seek(max(0, size - _EOCD_SIZE - 0xFFFF))
        tail = fh.read()
    at = tail.rfind(b"PK\x05\x06")
    if at < 0 or len(tail) - at < _EOCD_SIZE:
        return  # zipfile found a directory, so this cannot happen; let it be the judge
    total = struct.unpack("<H", tail[at + 10:at + 12])[0]
    if total == 0xFFFF:
        return  # a Zip64 archive keeps the count elsewhere; save_episode never writes one
    if found != total:
        raise EpisodeError(f"episode file '{path}' is damaged: its zip directory lists {found} "
                           f"of the {total} members it counts")


def _is_text(head: bytes) -> bool:
    try:
        head.decode("utf-8")
    except UnicodeDecodeError:
        return False
    return b"\x00" not in head


def load_episode(path: str | os.PathLike, *, invalid_readings: str = "error") -> Episode:
    """Read and validate an episode file; errors name the file and the field.

    ``invalid_readings``: what to do with non-finite or implausible odometry and observations
    (``error`` or ``drop``; see :mod:`hybridslam.readings`). With ``drop`` the episode's
    ``meta["invalid_readings"]`` holds the counts (:class:`hybridslam.readings.ReadingsReport`)
    and ``meta["odometry_cov_scale"]`` the variance factor of each bridged step (a list of
    ``[step, factor]``), which a filter should apply to that step's odometry covariance.
    """

    path = os.fspath(path)
    _sniff(path)
    try:
        data = np.load(path, allow_pickle=False)
        if not isinstance(data, np.lib.npyio.NpzFile):
            # a single .npy array loads as an ndarray, which has no fields
            raise EpisodeError(f"episode file '{path}' holds one array, not an .npz archive")
        with data:
            _check_member_count(path, len(data.zip.infolist()))
            contents = {name: data[name] for name in data.files}
    except EpisodeError:
        raise
    except FileNotFoundError as err:
        raise EpisodeError(f"episode file '{path}' does not exist") from err
    except Exception as err:
        # Damaged bytes surface as whatever the layer they hit raises: zipfile.BadZipFile (a bad
        # CRC-32), zlib.error, EOFError, NotImplementedError or RuntimeError (a flipped version or
        # flag field), tokenize.TokenError or ValueError (a damaged .npy header), OSError... Every
        # one of them means the same thing here, and none is a bug of the caller's.
        kind = type(err)
        kind = kind.__qualname__ if kind.__module__ == "builtins" else \
            f"{kind.__module__}.{kind.__qualname__}"
        raise EpisodeError(f"episode file '{path}' is not a readable .npz archive (damaged?): "
                           f"{kind}: {err}") from err
    missing = [name for name in _REQUIRED if name not in contents]
    if missing:
        raise EpisodeError(f"episode file '{path}' lacks required field(s) {', '.join(missing)}")
    meta = {}
    if "meta_json" in contents:
        try:
            meta = json.loads(str(contents.pop("meta_json")))
        except json.JSONDecodeError as err:
            raise EpisodeError(f"episode file '{path}': field 'meta_json' is not JSON") from err
        if not isinstance(meta, dict):
            raise EpisodeError(f"episode file '{path}': field 'meta_json' must hold a JSON "
                               f"object, got a JSON {type(meta).__name__}")
    known = set(_REQUIRED) | set(_OPTIONAL)
    unknown = sorted(set(contents) - known)
    if unknown:  # a misspelt optional field would be dropped without a word (truth_poses)
        raise EpisodeError(f"episode file '{path}' holds unknown field(s) {', '.join(unknown)}; "
                           f"the fields are {', '.join(sorted(known))} and meta_json")
    kw = dict(contents)
    return cleaned_episode(kw, meta, invalid_readings, where=f"episode file '{path}'")


def cleaned_episode(arrays: Mapping[str, np.ndarray], meta: dict | None = None,
                    policy: str = "error", *, where: str = "episode"):
    """An :class:`~hybridslam.episode.Episode` of the raw fields ``arrays`` after
    :func:`clean_readings` with ``policy``: with ``drop`` its ``meta["invalid_readings"]`` holds
    the :class:`ReadingsReport` and ``meta["odometry_cov_scale"]`` the ``[step, factor]`` of
    every bridged step (a clean episode that already carries them, written after an earlier
    drop, keeps its own). Episode errors are prefixed with ``where``."""
    from .readings import clean_readings

    meta = dict(meta or {})
    kw, scale, report = clean_readings(arrays, policy, where=where)
    cleaned = report.observations_dropped or report.odometry_bridged
    if policy != "error" and (cleaned or "invalid_readings" not in meta):
        meta["invalid_readings"] = report.as_dict()
        meta["odometry_cov_scale"] = [[int(k), float(scale[k])]
                                      for k in np.flatnonzero(scale != 1.0)]
    try:
        return Episode(**kw, meta=meta)
    except EpisodeError as err:
        raise EpisodeError(f"{where}: {err}") from err
