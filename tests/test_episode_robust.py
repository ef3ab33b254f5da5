"""Malformed episodes and episode files (issue 9, section 1): each ends in one EpisodeError that
names the field and, for files, the file."""

from __future__ import annotations

import json
import struct
import zipfile
from dataclasses import fields

import numpy as np
import pytest
from test_episode import _episode, _fields

from hybridslam.episode import Episode, load_episode, save_episode
from hybridslam.errors import EpisodeError


def _write_npz(path, **changes):
    kw = {**_fields(), **changes}
    np.savez(path, **{k: v for k, v in kw.items() if v is not None})
    return path


def test_zero_byte_file(tmp_path):
    path = tmp_path / "empty.npz"
    path.write_bytes(b"")
    with pytest.raises(EpisodeError, match=r"empty\.npz' is empty \(0 bytes\)"):
        load_episode(path)


def test_text_file_passed_as_episode(tmp_path):
    path = tmp_path / "notes.npz"
    path.write_text("time,v,omega\n0.1,1.0,0.0\n")
    with pytest.raises(EpisodeError, match=r"notes\.npz' is a text file, not an \.npz"):
        load_episode(path)


def test_binary_garbage_and_directory(tmp_path):
    path = tmp_path / "noise.npz"
    path.write_bytes(bytes(range(256)))
    with pytest.raises(EpisodeError, match="not a zip archive"):
        load_episode(path)
    with pytest.raises(EpisodeError, match="is a directory"):
        load_episode(tmp_path)


@pytest.mark.parametrize("meta, match", [
    ([1, 2], "'meta_json' must hold a JSON object, got a JSON list"),
    ("text", "'meta_json' must hold a JSON object, got a JSON str"),
    ({"config": "sim"}, "'config' must be an object of objects"),
    ({"config": {"sim": 3}}, "'config' must be an object of objects"),
])
def test_meta_json_of_the_wrong_kind(tmp_path, meta, match):
    path = _write_npz(tmp_path / "m.npz", meta_json=np.array(json.dumps(meta)))
    with pytest.raises(EpisodeError, match=match) as err:
        load_episode(path)
    assert "m.npz" in str(err.value)


def test_meta_must_be_a_dict_in_memory():
    with pytest.raises(EpisodeError, match="'meta' must be a JSON object"):
        _episode(meta=["a"])


def test_zero_steps(tmp_path):
    empty = dict(control_t=np.zeros(0), control_dt=np.zeros(0), odometry=np.zeros((0, 2)),
                 obs_step=np.zeros(0, int), obs_range=np.zeros(0), obs_bearing=np.zeros(0),
                 obs_id=np.zeros(0, int), initial_pose=np.zeros(3))
    with pytest.raises(EpisodeError, match="zero control steps"):
        Episode(**empty)
    np.savez(tmp_path / "z.npz", **empty)
    with pytest.raises(EpisodeError, match=r"z\.npz'.*zero control steps"):
        load_episode(tmp_path / "z.npz")


def test_obs_id_stored_as_bool(tmp_path):
    ids = _fields()["obs_id"] > 1
    with pytest.raises(EpisodeError, match="'obs_id' is boolean"):
        _episode(obs_id=ids)
    path = _write_npz(tmp_path / "b.npz", obs_id=ids)
    with pytest.raises(EpisodeError, match=r"b\.npz'.*'obs_id' is boolean"):
        load_episode(path)
    with pytest.raises(EpisodeError, match="'obs_range' is boolean"):
        _episode(obs_range=np.ones(9, dtype=bool))


def test_control_dt_inconsistent_with_control_t():
    dt = _fields()["control_dt"].copy()
    dt[7] = 1.0
    with pytest.raises(EpisodeError, match="'control_dt' and 'control_t' disagree at step 7"):
        _episode(control_dt=dt)


def test_all_timestamps_equal():
    dt = np.zeros(12)
    dt[0] = 0.1  # step 0's duration cannot be checked against control_t differences
    with pytest.raises(EpisodeError, match="all 12 timestamps are equal"):
        _episode(control_t=np.full(12, 3.0), control_dt=dt)
    # stamps that differ from the steps' durations are named at the first step
    with pytest.raises(EpisodeError, match="disagree at step 1"):
        _episode(control_t=np.full(12, 3.0), control_dt=np.full(12, 0.1))
    # a window of zero-length steps only (a real log's repeated stamp) is allowed
    assert _episode(control_t=np.full(12, 3.0), control_dt=np.zeros(12)).n_steps == 12


def test_real_clock_rounding_is_accepted():
    # MRCLAM-like: differences of large epoch times carry ~2e-7 s of rounding
    t_abs = 1.248e9 + np.cumsum(np.full(12, 0.0123))
    dt = np.concatenate([[0.0], np.diff(t_abs)])
    ep = _episode(control_t=t_abs - t_abs[0], control_dt=dt)
    assert ep.n_steps == 12


def test_duplicate_landmark_ids():
    with pytest.raises(EpisodeError, match=r"'landmark_ids' repeats id\(s\) \[2\]"):
        _episode(landmark_ids=np.array([0, 2, 2, 3]))


def test_range_of_exactly_zero():
    r = _fields()["obs_range"].copy()
    r[4] = 0.0
    with pytest.raises(EpisodeError, match="'obs_range' is 0 at row 4"):
        _episode(obs_range=r)


@pytest.mark.parametrize("name, row, col, value, match", [
    ("odometry", 3, 0, 1e300, "'odometry' column 0 is 1e\\+300 m/s at row 3"),
    ("odometry", 2, 1, -5e3, "'odometry' column 1 is -5000 rad/s at row 2"),
    ("obs_range", 5, None, 1e300, "'obs_range' is 1e\\+300 m at row 5"),
    ("obs_bearing", 1, None, 1e9, "'obs_bearing' is 1e\\+09 rad at row 1"),
    ("truth_pose", 0, 1, 1e12, "'truth_pose' column 1 is 1e\\+12 m at row 0"),
    ("landmarks", 2, 0, -1e30, "'landmarks' column 0"),
])
def test_physically_implausible_values(tmp_path, name, row, col, value, match):
    arr = _fields()[name].copy()
    if col is None:
        arr[row] = value
    else:
        arr[row, col] = value
    with pytest.raises(EpisodeError, match=match + ".*outside the physical range"):
        _episode(**{name: arr})
    path = _write_npz(tmp_path / "big.npz", **{name: arr})
    # readings (odometry, range, bearing) go through hybridslam.readings on load
    if name in ("odometry", "obs_range", "obs_bearing"):
        field = "odometry" if name == "odometry" else "obs_range/obs_bearing"
        file_match = f"'{field}' holds 1 invalid reading.*at (step|row) {row}"
    else:
        file_match = match
    with pytest.raises(EpisodeError, match=r"big\.npz'.*" + file_match):
        load_episode(path)


def test_covariance_with_implausible_variance():
    with pytest.raises(EpisodeError, match="'odometry_cov' has variances.*physical bounds"):
        _episode(odometry_cov=np.diag([1e300, 1.0]))


def test_a_valid_file_still_round_trips(tmp_path):
    ep = _episode(meta={"config": {"sim": {"steer_by": "truth"}}, "seed": 3})
    save_episode(ep, tmp_path / "ok.npz")
    back = load_episode(tmp_path / "ok.npz")
    assert back.meta == ep.meta
    np.testing.assert_array_equal(back.obs_range, ep.obs_range)


def _saved(tmp_path):
    """A valid episode file and its bytes."""
    path = tmp_path / "ep.npz"
    save_episode(_episode(meta={"seed": 1}), path)
    return path, path.read_bytes()


def _write_damaged(tmp_path, raw, offset, name="damaged.npz"):
    damaged = bytearray(raw)
    damaged[offset] ^= 0xFF
    path = tmp_path / name
    path.write_bytes(bytes(damaged))
    return path


def _central_entry(raw, member):
    """Offset of ``member``'s central-directory entry in the zip bytes ``raw``."""
    end = raw.rfind(b"PK\x05\x06")
    at = struct.unpack("<I", raw[end + 16:end + 20])[0]
    while raw[at:at + 4] == b"PK\x01\x02":
        n, m, k = struct.unpack("<HHH", raw[at + 28:at + 34])
        if raw[at + 46:at + 46 + n].decode() == member:
            return at
        at += 46 + n + m + k
    raise AssertionError(member)


def test_damaged_compressed_data_names_the_file(tmp_path):
    """A flipped byte at the start of a member's deflate stream raised zlib.error (a traceback
    and exit 1 in the app) instead of an EpisodeError."""
    path, raw = _saved(tmp_path)
    at = zipfile.ZipFile(path).getinfo("control_t.npy").header_offset  # its local header
    n, m = struct.unpack("<HH", raw[at + 26:at + 30])  # name and extra-field lengths
    data_at = at + 30 + n + m
    bad = _write_damaged(tmp_path, raw, data_at)
    with pytest.raises(EpisodeError, match=r"damaged\.npz' is not a readable \.npz archive"):
        load_episode(bad)


def test_damaged_zip_version_field_names_the_file(tmp_path):
    """A flipped 'version needed' byte in the zip directory raised NotImplementedError."""
    path, raw = _saved(tmp_path)
    bad = _write_damaged(tmp_path, raw, _central_entry(raw, "odometry.npy") + 6)
    with pytest.raises(EpisodeError, match=r"damaged\.npz' is not a readable \.npz archive"):
        load_episode(bad)


def test_damaged_zip_directory_does_not_drop_fields_silently(tmp_path):
    """A flipped comment length in one directory entry hid the entries after it: the episode
    loaded without landmarks, obs_true_id and meta, and without a word."""
    path, raw = _saved(tmp_path)
    bad = _write_damaged(tmp_path, raw, _central_entry(raw, "truth_pose.npy") + 33)
    with pytest.raises(EpisodeError, match=r"damaged\.npz' is damaged: its zip directory lists "
                                           r"9 of the 15 members"):
        load_episode(bad)


def test_one_flipped_byte_anywhere_is_refused_or_harmless(tmp_path):
    """Every 5th byte flipped in turn: each load either refuses with an EpisodeError naming the
    file or gives the very same episode (a byte zipfile never reads: a local header's sizes or
    dates, the archive comment's length)."""
    path, raw = _saved(tmp_path)
    ref = load_episode(path)
    refused = harmless = 0
    for offset in range(0, len(raw), 5):
        bad = _write_damaged(tmp_path, raw, offset)
        try:
            ep = load_episode(bad)
        except EpisodeError as err:
            assert "damaged.npz" in str(err)
            refused += 1
            continue
        for f in fields(Episode):
            want, got = getattr(ref, f.name), getattr(ep, f.name)
            if f.name == "meta":
                assert got == want, offset
            else:
                np.testing.assert_array_equal(got, want, err_msg=f"offset {offset}: {f.name}")
        harmless += 1
    assert refused > harmless > 0
