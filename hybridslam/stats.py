"""Statistics over repeated runs: means with t margins, percentage error, paired tests.

Every variant is run on the same R episodes (same seeds, same noise), so comparisons are paired:
run r of the variant is compared with run r of the baseline. Conventions (``docs/metrics.md``):

- ``mean_margin``: ``mean +- t_{(1+c)/2, n-1} s / sqrt(n)``, the Student t confidence interval.
- ``percentage_error``: ``(baseline - variant) / baseline * 100``; positive means the variant's
  error is lower (better) than the baseline's.
- ``paired_wilcoxon``: two-sided Wilcoxon signed-rank p-value of the paired differences.

NaN in, NaN out: a failed run should be dropped (or counted) by the caller, never averaged.
"""

from __future__ import annotations

import numpy as np
from scipy import stats as sps

from .errors import ConfigError

__all__ = ["mean_margin", "paired_wilcoxon", "percentage_error", "summarize"]


def _sample(name, values) -> np.ndarray:
    arr = np.asarray(values, dtype=np.float64)
    if arr.ndim != 1 or arr.size == 0:
        raise ConfigError(f"{name} must be a non-empty 1-D array of runs, got shape {arr.shape}")
    return arr


def mean_margin(values, confidence: float = 0.95) -> tuple[float, float]:
    """Sample mean and the half-width of its Student t confidence interval.

    ``margin = t.ppf((1 + confidence) / 2, n - 1) * s / sqrt(n)`` with ``s`` the sample standard
    deviation (ddof = 1). With a single value the spread is unknown and the margin is NaN.

    Parameters
    ----------
    values : (n,) one number per run, n >= 1
    confidence : float in (0, 1)

    Returns
    -------
    (mean, margin) in the unit of ``values``.
    """
    x = _sample("values", values)
    if not 0.0 < confidence < 1.0:
        raise ConfigError(f"confidence must lie in (0, 1), got {confidence!r}")
    mean = float(np.mean(x))
    n = x.size
    if n == 1:
        return mean, float("nan")
    s = float(np.std(x, ddof=1))
    return mean, float(sps.t.ppf(0.5 * (1.0 + confidence), n - 1) * s / np.sqrt(n))


def percentage_error(baseline, variant):
    """``(baseline - variant) / baseline * 100`` [%], elementwise.

    Positive: the variant's error is that many percent below the baseline's. A baseline that
    is not positive gives NaN: at zero the ratio is undefined, and below zero (an unbiased
    squared distance such as ``msd_pose_post_m2`` can come out negative) its sign would turn
    over, a farther variant reading as better. A table should show that rather than fail.

    Parameters
    ----------
    baseline, variant : scalars or broadcastable arrays, same unit

    Returns
    -------
    float for scalar inputs, else ndarray of the broadcast shape.
    """
    b = np.asarray(baseline, dtype=np.float64)
    v = np.asarray(variant, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(b > 0.0, (b - v) / np.where(b > 0.0, b, 1.0) * 100.0, np.nan)
    return float(out) if out.ndim == 0 else out


def paired_wilcoxon(baseline, variant) -> float:
    """Two-sided p-value of the Wilcoxon signed-rank test on the paired ``baseline - variant``.

    Uses :func:`scipy.stats.wilcoxon` (zero differences dropped). Its ``auto`` method (scipy >=
    1.15) takes the exact null distribution for up to 50 distinct nonzero differences; with
    ties or zeros, where that distribution no longer holds, all sign flips for up to 13
    differences and the tie-corrected normal approximation beyond (scipy before 1.15 used the
    exact distribution anyway, hence the floor in ``pyproject.toml``). All differences zero
    gives p = 1.0 (no evidence of a difference); a NaN in either array gives NaN.

    Parameters
    ----------
    baseline, variant : (R,) one number per run, paired by run
    """
    b = _sample("baseline", baseline)
    v = _sample("variant", variant)
    if b.shape != v.shape:
        raise ConfigError(
            f"paired test needs as many variant runs as baseline runs, got {v.size} and {b.size}"
        )
    diff = b - v
    if np.isnan(diff).any():
        return float("nan")
    if np.all(diff == 0.0):
        return 1.0
    return float(sps.wilcoxon(b, v, alternative="two-sided").pvalue)


def summarize(values_by_variant: dict, baseline: str, confidence: float = 0.95) -> list[dict]:
    """One row per variant, in the dict's order, comparing each with ``baseline``.

    Parameters
    ----------
    values_by_variant : {variant name: (R,) one metric value per run}, runs paired by index
    baseline : the key of the reference variant
    confidence : for the t margin

    Returns
    -------
    list of dicts with ``variant``, ``n``, ``mean``, ``margin``, ``percent_vs_baseline``
    (``percentage_error`` of the baseline mean against this variant's mean; 0 for the baseline
    itself) and ``wilcoxon_p`` (paired against the baseline; NaN on the baseline row, which is
    not a comparison).
    """
    if baseline not in values_by_variant:
        raise ConfigError(
            f"baseline {baseline!r} is not among the variants {list(values_by_variant)}"
        )
    base = _sample(f"values of {baseline!r}", values_by_variant[baseline])
    base_mean, _ = mean_margin(base, confidence)
    rows = []
    for name, values in values_by_variant.items():
        x = _sample(f"values of {name!r}", values)
        if x.size != base.size:
            raise ConfigError(
                f"variant {name!r} has {x.size} runs but baseline {baseline!r} has {base.size}; "
                "paired statistics need the same runs"
            )
        mean, margin = mean_margin(x, confidence)
        is_base = name == baseline
        rows.append(
            {
                "variant": name,
                "n": int(x.size),
                "mean": mean,
                "margin": margin,
                "percent_vs_baseline": 0.0 if is_base else percentage_error(base_mean, mean),
                "wilcoxon_p": float("nan") if is_base else paired_wilcoxon(base, x),
            }
        )
    return rows
