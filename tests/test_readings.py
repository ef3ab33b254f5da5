"""Invalid readings in recorded data (issue 9, section 4): drop and bridge, or refuse; and
property-based runs of every variant over random small episodes (hypothesis)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_episode import _fields

from hybridslam.episode import Episode, load_episode
from hybridslam.errors import HybridSlamError
from hybridslam.evaluation import evaluate
from hybridslam.readings import InvalidReadingError, bridge_inflation, clean_readings
from hybridslam.variants import run_variant
from testbed.app.config import variant_spec

VARIANT_DIR = Path(__file__).resolve().parents[1] / "conf" / "variant"
VARIANTS = {p.stem: variant_spec(p.stem) for p in sorted(VARIANT_DIR.glob("*.yaml"))}


def _dirty():
    kw = _fields()
    kw["odometry"][[3, 4, 5], 0] = [np.nan, np.inf, 1e300]
    kw["odometry"][0, 1] = np.nan  # a leading gap
    kw["obs_range"][[1, 6]] = [np.nan, 0.0]
    kw["obs_bearing"][2] = -np.inf
    return kw


def test_error_policy_names_the_field_and_first_row():
    with pytest.raises(InvalidReadingError, match=r"'odometry' holds 4 invalid.*step 0"):
        clean_readings(_dirty(), "error")
    kw = _fields()
    kw["obs_range"][4] = np.nan
    with pytest.raises(InvalidReadingError, match=r"'obs_range/obs_bearing' holds 1.*row 4"):
        clean_readings(kw, "error")


def test_drop_policy_drops_observations_and_bridges_odometry():
    raw = _dirty()
    out, scale, report = clean_readings(raw, "drop")
    assert report.as_dict() == {"policy": "drop", "observations_dropped": 3,
                                "odometry_bridged": 4, "longest_bridge": 3,
                                "odometry_cov_scale_max": 4.0}
    keep = np.setdiff1d(np.arange(9), [1, 2, 6])
    for name in ("obs_step", "obs_range", "obs_bearing", "obs_id", "obs_true_id"):
        np.testing.assert_array_equal(out[name], raw[name][keep])
    # held: steps 3-5 take step 2's reading; the leading step 0 takes step 1's
    np.testing.assert_array_equal(out["odometry"][3:6], np.repeat(raw["odometry"][2:3], 3, 0))
    np.testing.assert_array_equal(out["odometry"][0], raw["odometry"][1])
    np.testing.assert_array_equal(scale, [2, 1, 1, 2, 3, 4, 1, 1, 1, 1, 1, 1])
    ep = Episode(**out)  # now a valid episode
    assert np.all(np.isfinite(ep.odometry)) and ep.n_observations == 6


def test_bridge_inflation_grows_with_the_gap():
    assert bridge_inflation(np.array([True, False, True, True, True, False])).tolist() == [
        2.0, 1.0, 2.0, 3.0, 4.0, 1.0]


def test_no_valid_odometry_is_an_error():
    kw = _fields()
    kw["odometry"][:] = np.nan
    with pytest.raises(InvalidReadingError, match="no valid reading in 12 steps"):
        clean_readings(kw, "drop")


def test_unknown_policy():
    with pytest.raises(HybridSlamError, match="invalid_readings='skip' is not one of"):
        clean_readings(_fields(), "skip")


def test_load_episode_with_either_policy(tmp_path):
    path = tmp_path / "dirty.npz"
    np.savez(path, **_dirty())
    with pytest.raises(InvalidReadingError, match=r"dirty\.npz'.*'odometry' holds 4"):
        load_episode(path)
    ep = load_episode(path, invalid_readings="drop")
    assert ep.meta["invalid_readings"]["odometry_bridged"] == 4
    assert ep.meta["odometry_cov_scale"] == [[0, 2.0], [3, 2.0], [4, 3.0], [5, 4.0]]
    result = run_variant(ep, {**VARIANTS["fastslam1"], "particles": 10}, seed=0)
    assert np.all(np.isfinite(result.pose_mean)) and np.all(np.isfinite(result.pose_cov))


# --- property-based: every variant runs or raises the project's error; outputs are finite ----

def _finite_metrics(metrics: dict) -> bool:
    for value in metrics.values():
        if isinstance(value, bool) or value is None or isinstance(value, str):
            continue
        if isinstance(value, int | float) and not math.isfinite(value):
            return False
    return True


@st.composite
def episodes(draw):
    k = draw(st.integers(1, 30))
    n = draw(st.integers(0, 5))
    j = draw(st.integers(0, 25)) if k else 0
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    dt = rng.choice([0.0, 0.05, 0.1, 1.0], size=k, p=[0.1, 0.4, 0.4, 0.1])
    odo = np.column_stack([rng.normal(1.0, draw(st.sampled_from([0.1, 5.0])), k),
                           rng.normal(0.0, draw(st.sampled_from([0.1, 3.0])), k)])
    landmarks = rng.uniform(-20, 20, (n, 2))
    ids = rng.integers(0, n, j) if n else np.zeros(j, dtype=np.int64)
    unknown = draw(st.booleans()) or n == 0
    kw = dict(
        control_t=np.cumsum(dt) + 1.0, control_dt=dt, odometry=odo,
        obs_step=np.sort(rng.integers(0, k, j)),
        obs_range=rng.uniform(0.05, 40, j) * draw(st.sampled_from([1.0, 1e-3, 1e3])),
        obs_bearing=rng.uniform(-np.pi, np.pi, j),
        obs_id=np.full(j, -1) if unknown else ids,
        initial_pose=rng.normal(0, 1, 3),
        truth_pose=np.cumsum(rng.normal(0, 0.1, (k, 3)), axis=0),
        odometry_cov=np.diag([0.05, 0.01]), observation_cov=np.diag([0.1, 0.01]),
    )
    if n:
        kw.update(landmarks=landmarks, landmark_ids=np.arange(n), obs_true_id=ids)
    # inject invalid readings in a share of the rows
    share = draw(st.sampled_from([0.0, 0.1, 0.5]))
    for name, bad in (("odometry", [np.nan, np.inf, -np.inf, 1e300]),
                      ("obs_range", [np.nan, 0.0, np.inf]), ("obs_bearing", [np.nan])):
        arr = kw[name]
        mask = rng.random(arr.shape[0]) < share
        arr[mask] = rng.choice(bad, size=(int(mask.sum()),) + arr.shape[1:])
    if dt.sum() == 0 and k > 1:
        kw["control_dt"][-1] = 0.1
        kw["control_t"] = np.cumsum(kw["control_dt"]) + 1.0
    return kw, unknown


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=episodes(), variant=st.sampled_from(sorted(VARIANTS)),
       particles=st.sampled_from([1, 2, 7]), seed=st.integers(0, 1000),
       resampler=st.sampled_from(["systematic", "multinomial", "residual", "stratified"]))
def test_every_variant_runs_or_raises_the_project_error(data, variant, particles, seed,
                                                        resampler):
    raw, unknown = data
    spec = dict(VARIANTS[variant])
    if spec.get("kind") in (None, "particle_filter"):
        spec.update(particles=particles, resampler=resampler)
    if unknown:
        spec["association"] = "unknown"
    try:
        arrays, _, report = clean_readings(raw, "drop")
        episode = Episode(**arrays)
        result = run_variant(episode, spec, seed=seed)
        metrics = evaluate(result, episode)
    except HybridSlamError:
        return
    assert report.observations_dropped + episode.n_observations == raw["obs_range"].shape[0]
    # covariances are undefined (NaN) only where the estimator says so: the smoothing
    # reference when gtsam finds the graph indeterminate (its estimate stands)
    undefined = str(result.extras.get("covariances", "")).startswith("failed")
    for name in ("pose_mean", "pose_cov", "landmark_mean", "landmark_cov"):
        values = getattr(result, name)
        if undefined and name.endswith("_cov"):
            assert np.all(np.isnan(values)), name
        else:
            assert np.all(np.isfinite(values)), name
    assert result.pose_mean.shape == (episode.n_steps, 3)
    assert _finite_metrics(metrics), metrics


def test_a_leading_gap_is_worth_less_the_farther_it_is_from_its_reading():
    # a leading gap holds the first valid reading backwards: step 0 is the farthest from it
    kw = _fields()
    kw["odometry"][[0, 1, 2], 0] = np.nan
    kw["odometry"][[6, 7], 0] = np.nan
    out, scale, _ = clean_readings(kw, "drop")
    np.testing.assert_array_equal(out["odometry"][:3], np.repeat(kw["odometry"][3:4], 3, 0))
    np.testing.assert_array_equal(scale, [4, 3, 2, 1, 1, 1, 2, 3, 1, 1, 1, 1])
