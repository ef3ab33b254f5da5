"""The posterior report on hand-written runs: the curve's power law recovered, each label's
equivalent compute, its bootstrap range and worth, and what it leaves out and says so."""

from __future__ import annotations

import json

import numpy as np
import pytest
from test_report import _write

from testbed.app.report.posterior import curve_key, main, placements
from testbed.app.report.runs import load_runs
from testbed.app.report.tables import build_groups

CURVE = ((100, 80.0), (400, 320.0), (1600, 1280.0))     # (M, CPU us per step)
COMMON = {"reference_mc_pose_m": 1.1, "reference_runs": 8}


def _sweep(root, curve=CURVE, others=(), scale=900.0, seed=5, episodes=8, difficulty=None,
           tag="fastslam1"):
    """Curve points msd = scale * d_e * cpu^-0.5 (1 % noise), episodes x 2 filter seeds, d_e
    the episode's difficulty (default 1); each other label ``(name, cpu, msd at d = 1,
    episodes)`` at msd * d_e."""
    rng = np.random.default_rng(seed)
    d = np.ones(episodes) if difficulty is None else np.asarray(difficulty, float)
    for m, cpu in curve:
        for ep in range(episodes):
            for fs in range(2):
                msd = scale * d[ep] * cpu ** -0.5 * (1 + 0.01 * rng.normal())
                _write(root / f"{tag}-m{m}", "fastslam1", ep, 1.0, filter_seed=fs,
                       particles=m, msd_pose_post_m2=msd, filter_cpu_us_per_step=cpu, **COMMON)
    for name, cpu, msd, eps in others:
        for ep in eps:
            for fs in range(2):
                _write(root / name, name, ep, 1.0, filter_seed=fs, msd_pose_post_m2=msd * d[ep],
                       filter_cpu_us_per_step=cpu, **COMMON)
    return root


def _placed(root, curve="fastslam1"):
    return placements(build_groups(load_runs([root]))[0], curve)


def test_the_curve_is_fitted_and_each_label_gets_the_compute_it_is_worth(tmp_path, capsys):
    root = _sweep(tmp_path / "runs", others=(("hybrid", 400.0, 900 * 160.0 ** -0.5, range(8)),
                                             ("cheap", 40.0, 900 * 320.0 ** -0.5, range(8))))
    pl = _placed(root)
    a, b = pl.fit
    assert [p["particles"] for p in pl.points] == [100, 400, 1600]
    assert b == pytest.approx(-0.5, abs=0.02) and a == pytest.approx(900, rel=0.1)
    by = {p["label"]: p for p in pl.placed}
    # the hybrid is as close as the curve at 160 us, for 400 us: worth 0.4 of its cost
    assert by["hybrid"]["equivalent_cpu"] == pytest.approx(160, rel=0.05)
    assert by["hybrid"]["worth"] == pytest.approx(0.4, rel=0.05)
    lo, hi = by["hybrid"]["equivalent_range"]
    assert lo < by["hybrid"]["equivalent_cpu"] < hi and hi / lo < 1.2      # 1 % noise: narrow
    assert not by["hybrid"]["extrapolated"]
    assert by["cheap"]["worth"] == pytest.approx(8.0, rel=0.05)             # better than the curve
    assert main([str(root), "--out", str(tmp_path / "fig")]) == 0
    out = capsys.readouterr().out
    assert "msd = " in out and "| hybrid | 8 | 100 | 400 |" in out
    assert "one run's Monte Carlo error 1.10 m (the pool's 0.39 m)" in out
    assert (tmp_path / "fig" / "posterior_webmap.png").stat().st_size > 0


def test_a_label_on_some_episodes_meets_the_curve_refitted_on_those(tmp_path):
    """Episodes 0-3 ten times harder than 4-7; a label exactly on the curve at 320 us, run on
    0-3 only, is worth 0.8 of its 400 us, and its range is narrow (paired bootstrap)."""
    hard = [10.0] * 4 + [1.0] * 4
    root = _sweep(tmp_path / "runs", difficulty=hard,
                  others=(("hybrid", 400.0, 900 * 320.0 ** -0.5, range(4)),))
    p = _placed(root).placed[0]
    assert p["n"] == 4 and p["worth"] == pytest.approx(0.8, rel=0.05)
    lo, hi = p["equivalent_range"]
    assert lo < p["equivalent_cpu"] < hi and hi / lo < 1.3


def test_curves_of_other_settings_never_mix(tmp_path):
    assert curve_key("fastslam1@300") == curve_key("fastslam1 particles=300") == "fastslam1"
    assert curve_key("fastslam1 particles=300 resample_threshold=0.5") == \
        "fastslam1 resample_threshold=0.5"
    _sweep(tmp_path / "runs", others=(("hybrid", 400.0, 900 * 160.0 ** -0.5, range(8)),))
    # the same variant at another setting, four times farther: another curve's labels
    for m, cpu in CURVE:
        for ep in range(8):
            for fs in range(2):
                d = tmp_path / "runs" / f"t-m{m}" / f"fastslam1-{ep}-{fs}-c1"
                d.mkdir(parents=True)
                m_ = {"variant": "fastslam1", "seed": ep, "filter_seed": fs, "particles": m,
                      "world": "webmap", "episode_sha256": f"c1-episode-{ep}",
                      "condition_key": "c1", "rmse_pose_m": 1.0,
                      "msd_pose_post_m2": 3600 * cpu ** -0.5, "filter_cpu_us_per_step": cpu,
                      **COMMON}
                (d / "metrics.json").write_text(json.dumps(m_))
                (d / ".hydra").mkdir()
                (d / ".hydra" / "overrides.yaml").write_text(
                    f"- variant.particles={m}\n- variant.resample_threshold=0.5\n")
    pl = _placed(tmp_path / "runs")
    assert len(pl.points) == 3 and pl.fit[0] == pytest.approx(900, rel=0.1)
    other = _placed(tmp_path / "runs", "fastslam1 resample_threshold=0.5")
    assert other.fit[0] == pytest.approx(3600, rel=1e-6)


def test_what_is_left_out_is_said_and_the_rest_still_reported(tmp_path, capsys):
    # one episode: no range; extrapolated beyond the curve
    one = _sweep(tmp_path / "one", episodes=1,
                 others=(("far", 100.0, 900 * 10000.0 ** -0.5, range(1)),))
    p = _placed(one).placed[0]
    assert p["extrapolated"] and np.isnan(p["equivalent_range"][0])
    assert main([str(one)]) == 0
    assert "range n/a) extrapolated" in capsys.readouterr().out
    # a curve point within the pool's error is dropped with a note; the others still fit
    bad = _sweep(tmp_path / "bad", curve=(*CURVE, (6400, 5120.0)),
                 others=(("hybrid", 400.0, 900 * 160.0 ** -0.5, range(8)),))
    for f in (tmp_path / "bad" / "fastslam1-m6400").glob("*/metrics.json"):
        m = json.loads(f.read_text())
        f.write_text(json.dumps({**m, "msd_pose_post_m2": -0.1}))
    pl = _placed(bad)
    assert len(pl.points) == 3 and "fastslam1@6400" in pl.notes[0]
    assert pl.placed[0]["worth"] == pytest.approx(0.4, rel=0.05)
    # a curve that does not fall: nothing placed, said
    flat = _sweep(tmp_path / "flat", others=(("hybrid", 400.0, 1.0, range(8)),))
    for f in (tmp_path / "flat" / "fastslam1-m1600").glob("*/metrics.json"):
        m = json.loads(f.read_text())
        f.write_text(json.dumps({**m, "msd_pose_post_m2": 1000.0}))
    assert main([str(flat)]) == 0
    out = capsys.readouterr().out
    assert "does not fall with CPU time" in out and "| hybrid |" not in out
    # no curve at all
    assert main([str(_sweep(tmp_path / "single", curve=((100, 80.0),)))]) == 0
    assert "fewer than two particle counts" in capsys.readouterr().out
    (tmp_path / "file").write_text("x")
    with pytest.raises(SystemExit):
        main([str(one), "--out", str(tmp_path / "file")])
    assert "is not a directory" in capsys.readouterr().err


def test_a_range_reaching_past_the_curve_is_marked():
    from testbed.app.report.posterior import _equivalent_text

    p = {"msd": 2.0, "equivalent_cpu": 50.0, "equivalent_range": (30.0, 80.0),
         "extrapolated": False, "range_extrapolated": True}
    assert _equivalent_text(p) == "50 (30-80) range extrapolated"
    assert _equivalent_text(dict(p, range_extrapolated=False)) == "50 (30-80)"
    assert _equivalent_text(dict(p, extrapolated=True)) == "50 (30-80) extrapolated"


def test_cpu_times_from_other_sweep_folders_than_the_curves_are_noted(tmp_path, capsys):
    # _sweep writes each curve point and each label into a folder of its own; gathered into
    # one sweep folder nothing is noted
    root = _sweep(tmp_path / "runs", others=(("hybrid", 400.0, 900 * 160.0 ** -0.5, range(8)),))
    sweep = tmp_path / "runs" / "sweep"
    sweep.mkdir()
    for job in list(root.glob("*/*-*-*-*")):
        job.rename(sweep / f"{job.parent.name}-{job.name}")
    assert not [n for n in _placed(root).notes if "sweep folders" in n]
    # the hybrid from a later sweep: its worth compares the times of two sweeps
    later = tmp_path / "runs" / "later"
    later.mkdir()
    for job in list(sweep.glob("hybrid-*")):
        job.rename(later / job.name)
    assert [n for n in _placed(root).notes if "sweep folders" in n] == [
        "CPU times from sweep folders the curve's do not come from (a shared machine's speed "
        f"drifts between sweeps, and worth compares the two's times): hybrid ({later})"]
    # one curve point from a later sweep too: the curve itself is noted
    for job in list(sweep.glob("fastslam1-*")):
        if json.loads((job / "metrics.json").read_text())["particles"] == 1600:
            job.rename(later / job.name)
    assert main([str(root)]) == 0
    out = capsys.readouterr().out
    assert (f"- the fastslam1 curve: CPU times from 2 sweep folders ({later}, {sweep}); a shared "
            "machine's speed drifts between sweeps, so only CPU times within one sweep compare"
            in out)
