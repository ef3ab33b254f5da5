"""Run statistics: t margins, percentage error sign, paired Wilcoxon, summary rows."""

import numpy as np
import pytest
from scipy import stats as sps

from hybridslam.errors import ConfigError
from hybridslam.stats import mean_margin, paired_wilcoxon, percentage_error, summarize


@pytest.mark.parametrize("confidence", [0.9, 0.95, 0.99])
def test_t_margin_matches_scipy_interval(confidence):
    x = np.random.default_rng(0).normal(3.0, 2.0, size=12)
    mean, margin = mean_margin(x, confidence)
    lo, hi = sps.t.interval(confidence, x.size - 1, loc=x.mean(), scale=sps.sem(x))
    assert mean == pytest.approx(x.mean())
    assert mean - margin == pytest.approx(lo) and mean + margin == pytest.approx(hi)


def test_t_margin_known_value_and_edge_cases():
    mean, margin = mean_margin([1.0, 2.0, 3.0])  # s = 1, t_{0.975, 2} = 4.302653
    assert mean == 2.0 and margin == pytest.approx(4.302653 / np.sqrt(3.0), rel=1e-6)
    mean, margin = mean_margin([4.2])
    assert mean == 4.2 and np.isnan(margin)
    with pytest.raises(ConfigError):
        mean_margin([])
    for bad in (0.0, 1.0, 1.5):
        with pytest.raises(ConfigError, match="confidence"):
            mean_margin([1.0, 2.0], bad)


def test_percentage_error_sign_convention():
    assert percentage_error(2.0, 1.0) == pytest.approx(50.0)  # variant better: positive
    assert percentage_error(2.0, 3.0) == pytest.approx(-50.0)  # variant worse: negative
    assert isinstance(percentage_error(2.0, 1.0), float)
    out = percentage_error(np.array([4.0, 0.0, 1.0]), np.array([1.0, 1.0, 1.0]))
    np.testing.assert_allclose(out[[0, 2]], [75.0, 0.0])
    assert np.isnan(out[1])
    assert np.isnan(percentage_error(0.0, 0.0))
    # a negative baseline (an unbiased squared distance) would turn the sign over: +250 %
    assert np.isnan(percentage_error(-0.2, 0.3))


def test_paired_wilcoxon():
    rng = np.random.default_rng(1)
    base = rng.uniform(1.0, 2.0, size=20)
    assert paired_wilcoxon(base, base) == 1.0
    better = base - rng.uniform(0.1, 0.2, size=20)
    p = paired_wilcoxon(base, better)
    assert p == pytest.approx(2.0 / 2**20)  # exact: every difference has the same sign
    noisy = base + rng.normal(scale=0.3, size=20)
    assert paired_wilcoxon(base, noisy) == pytest.approx(sps.wilcoxon(base, noisy).pvalue)
    assert paired_wilcoxon(base, noisy) > 0.01
    assert np.isnan(paired_wilcoxon([1.0, np.nan], [2.0, 3.0]))
    with pytest.raises(ConfigError, match="runs"):
        paired_wilcoxon(base, base[:10])


def test_paired_wilcoxon_with_ties_leaves_the_exact_distribution():
    # RMSEs rounded in a table, or runs that collapse to one answer, tie; the exact signed-rank
    # distribution then no longer holds (it gave p = 0.00048 here against 0.0011)
    d = np.array([1, 1, 1, 2, 2, -1, 3, 3, 3, 4, 4, -2, 5, 5, 6, 6, -3, 7, 7, 8.0])
    n = d.size
    ranks = sps.rankdata(np.abs(d))
    t_plus = ranks[d > 0].sum()
    _, counts = np.unique(np.abs(d), return_counts=True)
    var = n * (n + 1) * (2 * n + 1) / 24 - (counts**3 - counts).sum() / 48
    z = (t_plus - n * (n + 1) / 4) / np.sqrt(var)
    assert paired_wilcoxon(d, np.zeros(n)) == pytest.approx(2 * sps.norm.sf(abs(z)), rel=1e-9)


def test_summarize_rows():
    rng = np.random.default_rng(2)
    base = rng.uniform(1.0, 2.0, size=15)
    values = {"fastslam1": base, "fastslam2": base * 0.8, "ga": base + 0.01 * rng.normal(size=15)}
    rows = summarize(values, baseline="fastslam1")
    assert [r["variant"] for r in rows] == ["fastslam1", "fastslam2", "ga"]
    b, f2 = rows[0], rows[1]
    assert b["percent_vs_baseline"] == 0.0 and np.isnan(b["wilcoxon_p"])
    assert f2["n"] == 15
    assert f2["mean"] == pytest.approx(0.8 * base.mean())
    assert f2["margin"] == pytest.approx(mean_margin(base * 0.8)[1])
    assert f2["percent_vs_baseline"] == pytest.approx(20.0)
    assert f2["wilcoxon_p"] < 1e-3
    assert rows[2]["wilcoxon_p"] == pytest.approx(paired_wilcoxon(base, values["ga"]))


def test_summarize_rejects_unknown_baseline_and_unpaired_runs():
    with pytest.raises(ConfigError, match="fastslam1"):
        summarize({"fastslam1": [1.0, 2.0]}, baseline="pso")
    with pytest.raises(ConfigError, match="same runs"):
        summarize({"fastslam1": [1.0, 2.0], "pso": [1.0]}, baseline="fastslam1")
