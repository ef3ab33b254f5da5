"""The episode contract: construction, validation, save/load without pickle, windows."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest

from hybridslam.episode import Episode, load_episode, save_episode
from hybridslam.errors import EpisodeError, HybridSlamError


def _fields(k=12, j=9, with_truth=True):
    rng = np.random.default_rng(0)
    obs_step = np.sort(rng.integers(0, k, j))
    kw = dict(
        control_t=0.1 * np.arange(1, k + 1),
        control_dt=np.full(k, 0.1),
        odometry=np.column_stack([np.full(k, 1.0), rng.normal(0, 0.1, k)]),
        obs_step=obs_step,
        obs_range=rng.uniform(1, 10, j),
        obs_bearing=rng.uniform(-np.pi, np.pi, j),
        obs_id=rng.integers(0, 4, j),
        initial_pose=np.array([0.5, -0.5, 0.1]),
    )
    if with_truth:
        kw.update(
            truth_pose=np.column_stack([np.arange(k) * 0.1, np.zeros(k), np.zeros(k)]),
            landmark_ids=np.array([0, 1, 2, 3]),
            landmarks=rng.uniform(-5, 5, (4, 2)),
            odometry_cov=np.diag([0.01, 0.002]),
            observation_cov=np.array([[0.01, 0.001], [0.001, 0.0003]]),
            obs_true_id=rng.integers(0, 4, j),
        )
    return kw


def _episode(**changes):
    kw = _fields()
    kw.update(changes)
    return Episode(**kw)


def test_construction_converts_types():
    kw = _fields()
    kw["obs_step"] = kw["obs_step"].astype(float)  # integral floats are accepted
    kw["odometry"] = kw["odometry"].tolist()
    ep = Episode(**kw)
    assert ep.obs_step.dtype == np.int64 and ep.obs_id.dtype == np.int64
    assert ep.odometry.dtype == np.float64 and ep.odometry.shape == (12, 2)
    assert ep.n_steps == 12 and ep.n_observations == 9
    assert ep.has_truth and ep.has_landmark_truth


def test_save_load_roundtrip_is_exact(tmp_path):
    meta = {"world": "square", "seed": 7, "noise": [0.3, 0.05], "nested": {"a": 1.5, "b": None}}
    ep = Episode(**_fields(), meta=meta)
    path = tmp_path / "ep.npz"
    save_episode(ep, path)
    back = load_episode(path)
    for name in ep.arrays():
        a, b = getattr(ep, name), getattr(back, name)
        assert b is not None, name
        assert a.dtype == b.dtype, name
        assert np.array_equal(a, b), name
    assert back.meta == meta
    assert set(back.arrays()) == set(ep.arrays())
    # no temporary file is left beside it
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ep.npz"]


def test_roundtrip_without_optional_fields_and_observations(tmp_path):
    kw = _fields(with_truth=False)
    for name in ("obs_step", "obs_range", "obs_bearing", "obs_id"):
        kw[name] = kw[name][:0]
    ep = Episode(**kw)
    save_episode(ep, tmp_path / "e.npz")
    back = load_episode(tmp_path / "e.npz")
    assert back.truth_pose is None and back.landmarks is None and back.odometry_cov is None
    assert back.n_observations == 0 and back.meta == {}
    assert np.array_equal(back.odometry, ep.odometry)


def test_file_holds_no_object_arrays(tmp_path):
    save_episode(_episode(), tmp_path / "ep.npz")
    with np.load(tmp_path / "ep.npz", allow_pickle=False) as data:
        for name in data.files:
            assert data[name].dtype != object, name
        assert json.loads(str(data["meta_json"])) == {}
    with zipfile.ZipFile(tmp_path / "ep.npz") as zf:
        assert all(info.compress_type == zipfile.ZIP_DEFLATED for info in zf.infolist())


@pytest.mark.parametrize(
    "changes, field",
    [
        ({"odometry": np.ones((12, 3))}, "odometry"),
        ({"initial_pose": np.zeros(2)}, "initial_pose"),
        ({"truth_pose": np.zeros((12, 2))}, "truth_pose"),
        ({"observation_cov": np.eye(3)}, "observation_cov"),
        ({"control_t": np.ones((12, 1))}, "control_t"),
    ],
)
def test_wrong_shape_names_the_field(changes, field):
    with pytest.raises(EpisodeError, match=f"'{field}'.*shape"):
        _episode(**changes)


def test_nan_row_is_named():
    odo = _fields()["odometry"].copy()
    odo[5, 1] = np.nan
    with pytest.raises(EpisodeError, match=r"'odometry'.*non-finite.*row 5"):
        _episode(odometry=odo)
    truth = _fields()["truth_pose"].copy()
    truth[3, 2] = np.inf
    with pytest.raises(EpisodeError, match=r"'truth_pose'.*row 3"):
        _episode(truth_pose=truth)
    rng_ = _fields()["obs_range"].copy()
    rng_[2] = np.nan
    with pytest.raises(EpisodeError, match=r"'obs_range'.*row 2"):
        _episode(obs_range=rng_)


def test_integer_fields_reject_nan_and_fractions():
    steps = _fields()["obs_step"].astype(float)
    steps[0] = np.nan
    with pytest.raises(EpisodeError, match="'obs_step'.*integers"):
        _episode(obs_step=steps)
    with pytest.raises(EpisodeError, match="'obs_id'.*integers"):
        _episode(obs_id=_fields()["obs_id"] + 0.5)


def test_integer_fields_reject_values_beyond_int64_and_complex_numbers():
    ids = _fields()["obs_id"].astype(np.uint64)
    ids[0] = np.iinfo(np.uint64).max  # the cast would make it -1: "unknown association"
    with pytest.raises(EpisodeError, match="'obs_id'.*int64"):
        _episode(obs_id=ids)
    with pytest.raises(EpisodeError, match="'obs_id'.*int64"):
        _episode(obs_id=np.where(np.arange(9) == 0, 1e20, _fields()["obs_id"]))
    with pytest.raises(EpisodeError, match="'odometry' is complex"):
        _episode(odometry=_fields()["odometry"] + 1j)
    assert _episode(obs_id=_fields()["obs_id"].astype(np.uint32)).obs_id.dtype == np.int64


def test_unsorted_obs_step():
    steps = _fields()["obs_step"].copy()
    steps[[0, -1]] = steps[[-1, 0]]
    with pytest.raises(EpisodeError, match="'obs_step'.*sorted"):
        _episode(obs_step=steps)


@pytest.mark.parametrize("bad", [-1, 12, 100])
def test_obs_step_out_of_range(bad):
    steps = _fields()["obs_step"].copy()
    if bad < 0:
        steps[0] = bad
    else:
        steps[-1] = bad
    with pytest.raises(EpisodeError, match=r"'obs_step'.*\[0, 12\)"):
        _episode(obs_step=steps)


@pytest.mark.parametrize(
    "field, rows", [("control_dt", 11), ("odometry", 13), ("truth_pose", 5)]
)
def test_mismatched_control_lengths(field, rows):
    value = _fields()[field]
    value = np.resize(value, (rows,) + value.shape[1:])
    with pytest.raises(EpisodeError, match=f"'{field}' has {rows} rows.*control_t has 12"):
        _episode(**{field: value})


@pytest.mark.parametrize("field", ["obs_range", "obs_bearing", "obs_id", "obs_true_id"])
def test_mismatched_observation_lengths(field):
    value = _fields()[field][:-1]
    with pytest.raises(EpisodeError, match=f"'{field}' has 8 rows.*obs_step has 9"):
        _episode(**{field: value})


def test_landmark_fields_agree():
    with pytest.raises(EpisodeError, match="'landmarks'.*3 rows.*'landmark_ids' has 4"):
        _episode(landmarks=np.zeros((3, 2)))
    with pytest.raises(EpisodeError, match="'landmarks' and 'landmark_ids'"):
        _episode(landmark_ids=None)


def test_negative_values():
    dt = _fields()["control_dt"].copy()
    dt[4] = -0.1
    with pytest.raises(EpisodeError, match="'control_dt' is negative at step 4"):
        _episode(control_dt=dt)
    t = _fields()["control_t"].copy()
    t[6] = 0.0
    with pytest.raises(EpisodeError, match="'control_t' decreases at step 6"):
        _episode(control_t=t)
    r = _fields()["obs_range"].copy()
    r[3] = -1.0
    with pytest.raises(EpisodeError, match="'obs_range' is negative at row 3"):
        _episode(obs_range=r)
    ids = _fields()["obs_id"].copy()
    ids[1] = -2
    with pytest.raises(EpisodeError, match="'obs_id'"):
        _episode(obs_id=ids)


def test_zero_length_steps_are_allowed():
    dt = _fields()["control_dt"].copy()
    dt[[0, 5]] = 0.0
    # control_t is the time at the end of each step, so it repeats over a zero-length step
    assert _episode(control_dt=dt, control_t=np.cumsum(dt)).control_dt[5] == 0.0


@pytest.mark.parametrize(
    "cov",
    [np.diag([0.1, -0.1]), np.zeros((2, 2)), np.array([[1.0, 0.5], [0.0, 1.0]]),
     np.array([[1.0, 2.0], [2.0, 1.0]])],
)
@pytest.mark.parametrize("field", ["odometry_cov", "observation_cov"])
def test_non_pd_covariance(field, cov):
    with pytest.raises(EpisodeError, match=f"'{field}'.*positive definite"):
        _episode(**{field: cov})


def test_errors_are_project_errors():
    with pytest.raises(HybridSlamError):
        _episode(odometry=np.ones((12, 3)))
    with pytest.raises(ValueError):
        _episode(odometry=np.ones((12, 3)))


# --- files ----------------------------------------------------------------------------------
def test_missing_required_field_in_file(tmp_path):
    arrays = _episode().arrays()
    del arrays["obs_bearing"]
    path = tmp_path / "partial.npz"
    np.savez(path, **arrays)
    with pytest.raises(EpisodeError, match=r"partial\.npz.*obs_bearing"):
        load_episode(path)


def test_unknown_field_in_file_is_named(tmp_path):
    arrays = _episode().arrays()
    arrays["truth_poses"] = arrays.pop("truth_pose")  # misspelt: the run would lose its truth
    path = tmp_path / "typo.npz"
    np.savez(path, **arrays)
    with pytest.raises(EpisodeError, match=r"typo\.npz.*unknown field\(s\) truth_poses"):
        load_episode(path)


def test_invalid_field_in_file_names_file_and_field(tmp_path):
    arrays = _episode().arrays()
    arrays["obs_step"] = arrays["obs_step"][::-1].copy()
    path = tmp_path / "unsorted.npz"
    np.savez(path, **arrays)
    with pytest.raises(EpisodeError, match=r"unsorted\.npz.*'obs_step'"):
        load_episode(path)


def test_bad_meta_json(tmp_path):
    arrays = _episode().arrays()
    path = tmp_path / "meta.npz"
    np.savez(path, **arrays, meta_json=np.array("{not json"))
    with pytest.raises(EpisodeError, match=r"meta\.npz.*meta_json"):
        load_episode(path)


def test_non_npz_files(tmp_path):
    text = tmp_path / "text.npz"
    text.write_text("this is not an archive\n")
    with pytest.raises(EpisodeError, match=r"text\.npz"):
        load_episode(text)
    single = tmp_path / "single.npy"
    np.save(single, np.zeros(3))
    with pytest.raises(EpisodeError, match=r"single\.npy"):
        load_episode(single)
    disguised = tmp_path / "disguised.npz"
    disguised.write_bytes(single.read_bytes())
    with pytest.raises(EpisodeError, match=r"disguised\.npz"):
        load_episode(disguised)
    with pytest.raises(EpisodeError, match="not_there.npz.*does not exist"):
        load_episode(tmp_path / "not_there.npz")
    with pytest.raises(EpisodeError, match=str(tmp_path)):
        load_episode(tmp_path)


def test_pickled_arrays_are_refused(tmp_path):
    arrays = _episode().arrays()
    arrays["obs_id"] = np.array([{"evil": 1}] * len(arrays["obs_id"]), dtype=object)
    path = tmp_path / "pickled.npz"
    np.savez(path, **arrays)
    with pytest.raises(EpisodeError, match=r"pickled\.npz"):
        load_episode(path)


def test_save_requires_npz_suffix(tmp_path):
    with pytest.raises(EpisodeError, match=r"ep\.npy.*\.npz"):
        save_episode(_episode(), tmp_path / "ep.npy")


def test_save_replaces_an_existing_file(tmp_path):
    path = tmp_path / "ep.npz"
    save_episode(_episode(), path)
    ep2 = _episode(initial_pose=np.array([9.0, 8.0, 0.5]))
    save_episode(ep2, path)
    assert np.array_equal(load_episode(path).initial_pose, [9.0, 8.0, 0.5])


# --- windows --------------------------------------------------------------------------------
def test_window_slices_steps_and_observations():
    ep = _episode(meta={"source": "test"})
    w = ep.window(4, 10)
    assert w.n_steps == 6
    np.testing.assert_array_equal(w.control_t, ep.control_t[4:10])
    np.testing.assert_array_equal(w.control_dt, ep.control_dt[4:10])
    np.testing.assert_array_equal(w.odometry, ep.odometry[4:10])
    np.testing.assert_array_equal(w.truth_pose, ep.truth_pose[4:10])
    np.testing.assert_array_equal(w.initial_pose, ep.truth_pose[3])
    sel = (ep.obs_step >= 4) & (ep.obs_step < 10)
    assert sel.any() and not sel.all()
    np.testing.assert_array_equal(w.obs_step, ep.obs_step[sel] - 4)
    for name in ("obs_range", "obs_bearing", "obs_id", "obs_true_id"):
        np.testing.assert_array_equal(getattr(w, name), getattr(ep, name)[sel])
    for name in ("landmarks", "landmark_ids", "odometry_cov", "observation_cov"):
        np.testing.assert_array_equal(getattr(w, name), getattr(ep, name))
    assert w.meta == ep.meta and w.meta is not ep.meta
    # the window owns its arrays
    w.odometry[0, 0] = 99.0
    assert ep.odometry[4, 0] != 99.0


def test_window_from_start_and_whole():
    ep = _episode()
    w = ep.window(0, ep.n_steps)
    for name, value in ep.arrays().items():
        np.testing.assert_array_equal(getattr(w, name), value)
    w0 = ep.window(0, 3)
    np.testing.assert_array_equal(w0.initial_pose, ep.initial_pose)
    assert np.all(w0.obs_step < 3)


def test_window_renumbers_the_bridged_steps_odometry_factors():
    # load_episode(invalid_readings="drop") records [[step, factor], ...]; a window keeps the
    # steps inside it, numbered from its first step, so the filter inflates the same readings
    from hybridslam.readings import episode_cov_scale

    ep = _episode(meta={"odometry_cov_scale": [[2, 2.0], [6, 3.0], [11, 4.0]]})
    w = ep.window(4, 10)
    assert w.meta["odometry_cov_scale"] == [[2, 3.0]]
    np.testing.assert_array_equal(episode_cov_scale(w), episode_cov_scale(ep)[4:10])
    assert ep.meta["odometry_cov_scale"] == [[2, 2.0], [6, 3.0], [11, 4.0]]
    assert episode_cov_scale(ep.window(7, 11)) is None


@pytest.mark.parametrize("start, stop", [(-1, 4), (4, 4), (5, 3), (0, 13)])
def test_window_bounds(start, stop):
    with pytest.raises(EpisodeError, match="window"):
        _episode().window(start, stop)


def test_window_without_truth_must_start_at_zero():
    ep = Episode(**_fields(with_truth=False))
    assert ep.window(0, 5).n_steps == 5
    with pytest.raises(EpisodeError, match="truth_pose"):
        ep.window(2, 5)
