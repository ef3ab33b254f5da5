"""The report's figures, one function per figure, each over one group (matplotlib, Agg).

- ``rmse``: mean RMSE per variant with its 95 % t margin as error bars (the thesis's margin
  analysis), one panel per RMSE metric;
- ``paired``: per-episode differences ``variant - baseline`` of the robot RMSE (each dot an
  episode, the bar its mean; left of zero: better than the baseline);
- ``nees``: the pose NEES averaged (ANEES) at each time bin's centre, one value per run
  (:func:`anees_at`), over an episode's filter seeds and then over the episodes
  (:func:`episode_anees_at`), with the 95 % band of an average of that many episodes
  (:func:`hybridslam.metrics.nees_band`), log scale;
- ``study``: for a parameter study (labels ``VARIANT key=value`` with one numeric key), each
  RMSE against the parameter with error bars;
- ``runs``: how the mean and its margin settle as episodes are added (in seed order);
- ``pareto``: truth (and reference) robot RMSE against filter time per step, the Pareto front
  (no other variant both faster and more accurate) joined by a line.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from hybridslam.metrics import nees_band
from hybridslam.stats import mean_margin

from .tables import episode_values, paired_episodes

__all__ = ["write_figures"]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _plain_log_ticks(axis) -> None:
    """Plain numbers on a log axis, with the minor ticks at 2 and 5 labelled: matplotlib's
    default labels every minor tick of an axis spanning under two decades as ``2 x 10^2``,
    and they run into each other."""
    from matplotlib.ticker import FuncFormatter

    def minor(v, _):
        lead = round(v / 10 ** np.floor(np.log10(v))) if v > 0 else 0
        return f"{v:g}" if lead in (2, 5) else ""

    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(FuncFormatter(minor))


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", name).strip("_").lower() or "group"


def _rows(rows, metric):
    return [r for r in rows if r["metric"] == metric and np.isfinite(r["mean"])]


def fig_rmse(path, g, rows):
    metrics = [m for m in ("rmse_pose_m", "rmse_landmarks_m", "rmse_pose_ref_m",
                           "rmse_landmarks_ref_m") if _rows(rows, m)]
    if not metrics:
        return False
    plt = _plt()
    fig, axes = plt.subplots(1, len(metrics), figsize=(4.2 * len(metrics), 0.45 * len(g.order)
                                                       + 1.6), squeeze=False)
    for ax, metric in zip(axes[0], metrics, strict=True):
        rs = _rows(rows, metric)
        y = np.arange(len(rs))
        ax.barh(y, [r["mean"] for r in rs], xerr=[np.nan_to_num(r["margin"]) for r in rs],
                color="#8fb3d9", ecolor="k", capsize=3)
        ax.set_yticks(y, [r["variant"] for r in rs], fontsize=8)
        ax.invert_yaxis()
        ax.set_xlabel(f"{metric} (mean ± 95 % t margin)")
    axes[0][0].set_title(f"{g.name}: {rows[0]['n_episodes']} episodes", loc="left", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def fig_paired(path, g, baseline):
    episodes, unpaired = paired_episodes(g, baseline)
    others = [lab for lab in g.order if lab != baseline and lab not in unpaired]
    if not episodes or not others:
        return False
    base = episode_values(g, baseline, episodes, "rmse_pose_m")
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 0.45 * len(others) + 1.6))
    rng = np.random.default_rng(0)  # jitter only
    for i, lab in enumerate(others):
        d = episode_values(g, lab, episodes, "rmse_pose_m") - base
        ax.scatter(d, i + rng.uniform(-0.15, 0.15, d.size), s=12, alpha=0.7)
        ax.plot([np.mean(d)] * 2, [i - 0.3, i + 0.3], "k-", lw=2)
    ax.axvline(0.0, color="grey", lw=1)
    ax.set_yticks(range(len(others)), others, fontsize=8)
    ax.invert_yaxis()
    ax.set_xlabel(f"rmse_pose_m - {baseline} [m], per episode (bar: mean)")
    ax.set_title(f"{g.name}: paired differences on {len(episodes)} episodes", loc="left",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def _nees_series(run):
    """``(t, nees_pose)`` of the run, None without a nees.csv (read and checked once,
    :attr:`~.runs.Run.nees`)."""
    return run.nees


def anees_at(series, times) -> np.ndarray:
    """The average NEES over runs (ANEES) at each of ``times`` [s]: from each run its row
    nearest that time (one value per run, so that the mean of R consistent runs is chi2_3 / R
    distributed and :func:`~hybridslam.metrics.nees_band` ``(3, R)`` applies; averaging all a
    run's rows inside a time bin would need a narrower band), the runs' non-finite values and
    times past a run's end left out. ``series``: ``[(t, nees), ...]``, one pair per run."""
    times = np.asarray(times, dtype=float)
    sums, counts = np.zeros(times.size), np.zeros(times.size)
    for t, nees in series:
        hi = np.clip(np.searchsorted(t, times), 1, t.size - 1) if t.size > 1 else np.zeros(
            times.size, dtype=np.int64)
        lo = np.maximum(hi - 1, 0)
        idx = np.where(np.abs(t[lo] - times) <= np.abs(t[hi] - times), lo, hi)
        v = nees[idx]
        ok = np.isfinite(v) & (times <= t[-1])
        sums[ok] += v[ok]
        counts[ok] += 1
    with np.errstate(invalid="ignore"):
        return sums / counts


def episode_anees_at(episodes, times) -> tuple[np.ndarray, np.ndarray]:
    """``(anees, n)`` at each of ``times``: the mean over episodes of each episode's ANEES over
    its filter seeds (:func:`anees_at`), and ``n`` the episodes with a value there. The seeds
    of one episode share its noise and their NEES are correlated, so the band of an average
    applies to the ``n`` independent episodes, not to the runs (an episode's mean over seeds
    varies no more than one run's NEES, which keeps ``nees_band(3, n)`` conservative).
    ``episodes``: a list of per-episode ``[(t, nees), ...]``."""
    per = np.array([anees_at(runs, times) for runs in episodes], dtype=float).reshape(
        len(episodes), np.size(times))
    n = np.sum(np.isfinite(per), axis=0)
    with np.errstate(invalid="ignore"):
        return np.nansum(per, axis=0) / n, n


def fig_nees(path, g, bins: int = 60):
    series = {lab: [v for rs in g.runs[lab].values()
                    if (v := [s for r in rs if (s := _nees_series(r)) is not None])]
              for lab in g.order}
    series = {k: v for k, v in series.items() if v}
    if not series:
        return False
    t_max = max(float(t[-1]) for v in series.values() for runs in v for t, _ in runs)
    edges = np.linspace(0.0, t_max, bins + 1)
    centres = 0.5 * (edges[:-1] + edges[1:])
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4))
    bands = {}
    for lab, v in series.items():
        anees, n = episode_anees_at(v, centres)
        ax.plot(centres, anees, lw=1.2,
                label=f"{lab} ({len(v)} episodes, {sum(map(len, v))} runs)")
        bands.setdefault(tuple(n), lab)
    # the 95 % band of an average over the episodes that reach each time (usually one band)
    for i, n in enumerate(bands):
        counts = np.array(n)
        lo, hi = (np.array(b) for b in zip(*(nees_band(3, int(c)) if c else (np.nan, np.nan)
                                             for c in counts), strict=True))
        ax.fill_between(centres, lo, hi, color="green", alpha=0.15 / (1 + i), lw=0,
                        label=f"95 % band, {max(counts)} episodes")
    ax.set_yscale("log")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("pose NEES, mean over episodes (ANEES)")
    ax.legend(fontsize=7, ncol=2)
    ax.set_title(f"{g.name}: NEES over time", loc="left", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def _study(rows):
    """{variant: [(x, row)]} when every label is ``VARIANT key=value`` with one numeric key."""
    out, keys = {}, set()
    for r in rows:
        parts = r["variant"].split(" ")
        if len(parts) != 2 or "=" not in parts[1]:
            return None, None
        key, value = parts[1].split("=", 1)
        try:
            x = float(value)
        except ValueError:
            return None, None
        keys.add(key)
        out.setdefault(parts[0], []).append((x, r))
    return (out, keys.pop()) if len(keys) == 1 else (None, None)


def fig_study(path, g, rows):
    # truth error, distance to the posterior reference and consistency, where the report has them
    metrics = [m for m in ("rmse_pose_m", "rmse_landmarks_m", "rmse_pose_ref_m",
                           "nees_pose_median") if _rows(rows, m)]
    study, key = _study(_rows(rows, metrics[0])) if metrics else (None, None)
    if study is None:
        return False
    plt = _plt()
    fig, axes = plt.subplots(1, len(metrics), figsize=(4.2 * len(metrics), 3.6), squeeze=False)
    for ax, metric in zip(axes[0], metrics, strict=True):
        study, _ = _study(_rows(rows, metric))
        for variant, pts in sorted(study.items()):
            pts.sort(key=lambda p: p[0])
            ax.errorbar([p[0] for p in pts], [p[1]["mean"] for p in pts],
                        yerr=[np.nan_to_num(p[1]["margin"]) for p in pts], marker="o",
                        capsize=3, label=variant)
        ax.set_xlabel(key)
        ax.set_ylabel(f"{metric} (mean ± 95 % t margin)")
        if key == "particles":
            ax.set_xscale("log")
            _plain_log_ticks(ax.xaxis)
        if metric.startswith("nees"):
            ax.set_yscale("log")
        ax.legend(fontsize=8)
    axes[0][0].set_title(f"{g.name}: {key} study", loc="left", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def fig_runs(path, g, baseline):
    episodes, unpaired = paired_episodes(g, baseline)
    if len(episodes) < 3:
        return False
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4))
    n = np.arange(2, len(episodes) + 1)
    for lab in g.order:
        if lab in unpaired:
            continue
        v = episode_values(g, lab, episodes, "rmse_pose_m")
        if not np.all(np.isfinite(v)):
            continue
        mm = np.array([mean_margin(v[:k]) for k in n])
        line, = ax.plot(n, mm[:, 0], label=lab)
        ax.fill_between(n, mm[:, 0] - mm[:, 1], mm[:, 0] + mm[:, 1], alpha=0.15,
                        color=line.get_color())
    ax.set_xlabel("episodes (in seed order)")
    ax.set_ylabel("rmse_pose_m: mean ± 95 % t margin")
    ax.legend(fontsize=7)
    ax.set_title(f"{g.name}: how the mean settles as runs are added", loc="left", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def _front(x, y):
    order = np.argsort(x)
    best, keep = np.inf, []
    for i in order:
        if y[i] < best:
            best = y[i]
            keep.append(i)
    return keep


def fig_pareto(path, g, rows):
    metrics = [m for m in ("rmse_pose_m", "rmse_pose_ref_m") if _rows(rows, m)]
    # CPU time where every run recorded it (robust to other jobs' load), else wall time
    cost = "cpu_us_per_step" if all(np.isfinite(r["cpu_us_per_step"]) for r in rows) \
        else "us_per_step"
    pts = {m: [r for r in _rows(rows, m) if np.isfinite(r[cost]) and r[cost] > 0]
           for m in metrics}
    metrics = [m for m in metrics if len(pts[m]) >= 2]
    if not metrics:
        return False
    plt = _plt()
    fig, axes = plt.subplots(1, len(metrics), figsize=(5.5 * len(metrics), 4), squeeze=False)
    for ax, metric in zip(axes[0], metrics, strict=True):
        rs = pts[metric]
        x = np.array([r[cost] for r in rs])
        y = np.array([r["mean"] for r in rs])
        ax.errorbar(x, y, yerr=[np.nan_to_num(r["margin"]) for r in rs], fmt="o", capsize=3)
        for xi, yi, r in zip(x, y, rs, strict=True):
            ax.annotate(r["variant"], (xi, yi), fontsize=7, xytext=(3, 3),
                        textcoords="offset points")
        keep = _front(x, y)
        ax.plot(x[keep], y[keep], "r-", lw=1, label="Pareto front")
        ax.set_xscale("log")
        _plain_log_ticks(ax.xaxis)
        ax.set_xlabel(f"filter {'CPU' if cost.startswith('cpu') else 'wall'} time per control "
                      "step [us]")
        ax.set_ylabel(f"{metric} (mean ± 95 % t margin)")
        ax.legend(fontsize=8)
    axes[0][0].set_title(f"{g.name}: accuracy against cost", loc="left", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def write_figures(out: Path, g, rows, baseline) -> list[Path]:
    """Every figure that applies to group ``g`` into ``out``; the paths written."""
    out.mkdir(parents=True, exist_ok=True)
    slug = _slug(g.name)
    written = []
    for kind, make in (("rmse", lambda p: fig_rmse(p, g, rows)),
                       ("paired", lambda p: fig_paired(p, g, baseline)),
                       ("nees", lambda p: fig_nees(p, g)),
                       ("study", lambda p: fig_study(p, g, rows)),
                       ("runs", lambda p: fig_runs(p, g, baseline)),
                       ("pareto", lambda p: fig_pareto(p, g, rows))):
        path = out / f"{slug}_{kind}.png"
        if make(path):
            written.append(path)
    return written
