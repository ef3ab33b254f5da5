"""The posterior report on hand-written runs: the curve's power law recovered, each label's
equivalent compute and worth, and what it refuses."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_report import _write

from testbed.app.report.posterior import main, placements
from testbed.app.report.runs import ReportError, load_runs
from testbed.app.report.tables import build_groups

CURVE = ((100, 80.0), (400, 320.0), (1600, 1280.0))     # (M, CPU us per step)


def _sweep(root, curve=CURVE, others=(("hybrid", 400.0, 9.0),), scale=900.0, seed=5):
    """Curve points msd = scale * cpu^-0.5 (1 % noise), 8 episodes x 2 filter seeds; each
    other label at its ``cpu`` with msd ``msd`` exactly."""
    rng = np.random.default_rng(seed)
    common = {"reference_mc_pose_m": 1.1, "reference_runs": 8}
    for m, cpu in curve:
        for ep in range(8):
            for fs in range(2):
                msd = scale * cpu ** -0.5 * (1 + 0.01 * rng.normal())
                _write(root / f"m{m}", "fastslam1", ep, 1.0, filter_seed=fs, particles=m,
                       msd_pose_post_m2=msd, filter_cpu_us_per_step=cpu, **common)
    for name, cpu, msd in others:
        for ep in range(8):
            for fs in range(2):
                _write(root / name, name, ep, 1.0, filter_seed=fs, msd_pose_post_m2=msd,
                       filter_cpu_us_per_step=cpu, **common)
    return root


def test_the_curve_is_fitted_and_each_label_gets_the_compute_it_is_worth(tmp_path, capsys):
    root = _sweep(tmp_path / "runs", others=(("hybrid", 400.0, 900 * 160.0 ** -0.5),
                                            ("cheap", 40.0, 900 * 320.0 ** -0.5)))
    g = build_groups(load_runs([root]))[0]
    points, placed, (a, b) = placements(g, "fastslam1")
    assert [p["particles"] for p in points] == [100, 400, 1600]
    assert b == pytest.approx(-0.5, abs=0.02) and a == pytest.approx(900, rel=0.1)
    by = {p["label"]: p for p in placed}
    # the hybrid is as close as the curve at 160 us, for 400 us: worth 0.4 of its cost
    assert by["hybrid"]["equivalent_cpu"] == pytest.approx(160, rel=0.05)
    assert by["hybrid"]["worth"] == pytest.approx(0.4, rel=0.05)
    assert not by["hybrid"]["extrapolated"]
    # a label better than the curve: worth 8x its cost
    assert by["cheap"]["worth"] == pytest.approx(8.0, rel=0.05)
    assert by["hybrid"]["n"] == 8 and math.isnan(by["hybrid"]["margin"]) is False
    assert main([str(root), "--out", str(tmp_path / "fig")]) == 0
    out = capsys.readouterr().out
    assert "msd = " in out and "| hybrid | 8 | 100 | 400 |" in out
    assert "one run's Monte Carlo error 1.10 m (the pool's 0.39 m)" in out
    assert (tmp_path / "fig" / "posterior_webmap.png").stat().st_size > 0


def test_extrapolation_is_marked_and_a_label_off_the_curves_episodes_is_left_out(tmp_path,
                                                                                 capsys):
    root = _sweep(tmp_path / "runs", others=(("far", 100.0, 900 * 10000.0 ** -0.5),))
    _write(root / "elsewhere", "other", 99, 1.0, msd_pose_post_m2=1.0,
           filter_cpu_us_per_step=50.0, reference_mc_pose_m=1.1, reference_runs=8)
    g = build_groups(load_runs([root]))[0]
    _, placed, _ = placements(g, "fastslam1")
    assert [p["label"] for p in placed] == ["far"] and placed[0]["extrapolated"]
    assert main([str(root)]) == 0
    assert "extrapolated" in capsys.readouterr().out


def test_no_curve_and_a_curve_through_zero_are_said_plainly(tmp_path, capsys):
    root = _sweep(tmp_path / "one", curve=((100, 80.0),))
    assert main([str(root)]) == 0
    assert "no group with msd_pose_post_m2" in capsys.readouterr().out
    # a curve point within the pool's own error (msd <= 0): no power law through it
    bad = _sweep(tmp_path / "bad", scale=-1.0)
    with pytest.raises(ReportError, match="msd <= 0"):
        placements(build_groups(load_runs([bad]))[0], "fastslam1")
    assert main([str(bad)]) == 2
    assert "no power law" in capsys.readouterr().err
