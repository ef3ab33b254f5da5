"""What each estimator is worth in FastSLAM 1.0 compute: squared distance to the posterior mean
against filter CPU time (docs/metrics.md, ``reference_runs`` >= 2; docs/results.md).

    python -m testbed.app.report.posterior SWEEP_DIR [SWEEP_DIR ...] [--curve fastslam1] [--out DIR]

On a simulated episode whose noise is the filter's model, a consistent estimator can only win
by coming closer to the posterior mean per unit of compute. The *curve* is one variant
(``--curve``, default ``fastslam1``) run at several particle counts on the same episodes (e.g.
``variant.particles=300,1000,4000``); its squared distance to the posterior mean
``msd_pose_post_m2`` is fitted as a power law of its filter CPU time per step,
``msd = a * cpu^b``, by least squares in logs over the curve's points (their episode means).
Every other label on those episodes is then placed on it:

- ``msd``: its mean over episodes (filter seeds averaged within an episode first) with the 95 %
  t margin, and ``rms = sqrt(msd)`` [m] (the mean of the unbiased squares, then the root);
- ``equivalent CPU``: the curve's CPU time at that msd, ``(msd / a)^(1 / b)``, with the range
  the margin gives; ``worth = equivalent CPU / its own CPU``: above 1 the label reaches its
  accuracy for less compute than the curve, below 1 it pays more. Outside the curve's CPU range
  the equivalent is extrapolated and marked so.

Runs are grouped and paired as in ``hybridslam-report`` (:mod:`.tables`); only episodes every
curve point and the label share enter a row. With ``--out`` a figure per group,
``posterior_<group>.png``: rms against CPU time, the curve, its fit and the other labels.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from hybridslam.errors import HybridSlamError
from hybridslam.stats import mean_margin

from .runs import ReportError, job_status, load_runs
from .tables import Group, _per_episode, _value, build_groups

__all__ = ["curve_fit", "main", "placements"]

METRIC = "msd_pose_post_m2"


def _runs(g: Group, label: str, episodes):
    return [r for e in episodes for r in g.runs[label][e]]


def _has_metric(g: Group, label: str) -> bool:
    return all(math.isfinite(_value(r, METRIC)) for rs in g.runs[label].values() for r in rs)


def _point(g: Group, label: str, episodes) -> dict:
    runs = _runs(g, label, episodes)
    per_episode, _ = _per_episode(g.runs[label], episodes, METRIC)
    mean, margin = mean_margin(per_episode)
    return {"label": label, "n": len(episodes), "msd": mean, "margin": margin,
            "particles": float(np.median([_value(r, "particles") for r in runs])),
            "cpu": float(np.mean([_value(r, "filter_cpu_us_per_step") for r in runs])),
            "reference_mc": float(np.mean([_value(r, "reference_mc_pose_m") for r in runs])),
            "reference_runs": int(runs[0].metrics.get("reference_runs", 1))}


def curve_fit(points: list[dict]) -> tuple[float, float]:
    """``(a, b)`` of ``msd = a * cpu^b``, least squares in logs over the points."""
    x = np.log([p["cpu"] for p in points])
    y = np.log([p["msd"] for p in points])
    b, log_a = np.polyfit(x, y, 1)
    return float(math.exp(log_a)), float(b)


def _equivalent(msd: float, a: float, b: float) -> float:
    return (msd / a) ** (1.0 / b) if msd > 0 and b < 0 else math.nan


def placements(g: Group, curve: str) -> tuple[list[dict], list[dict], tuple | None]:
    """(the curve's points, every other label placed on it, the fit ``(a, b)``) for group
    ``g``; empty lists and None where the group has no curve of two or more counts."""
    labels = [lab for lab in g.order if _has_metric(g, lab)]
    on_curve = [lab for lab in labels
                if all(r.metrics.get("variant") == curve
                       for rs in g.runs[lab].values() for r in rs)]
    if len({_value(r, "particles") for lab in on_curve
            for rs in g.runs[lab].values() for r in rs}) < 2:
        return [], [], None
    shared = set.intersection(*(set(g.runs[lab]) for lab in on_curve))
    points = sorted((_point(g, lab, sorted(shared)) for lab in on_curve),
                    key=lambda p: p["particles"])
    if any(not p["msd"] > 0 or not p["cpu"] > 0 for p in points):
        raise ReportError(f"{g.name}: a point of the {curve} curve has msd <= 0 or no CPU time "
                          f"({[(p['label'], p['msd'], p['cpu']) for p in points]}): no power "
                          "law through it")
    a, b = curve_fit(points)
    lo, hi = min(p["cpu"] for p in points), max(p["cpu"] for p in points)
    placed = []
    for lab in labels:
        if lab in on_curve:
            continue
        episodes = sorted(shared & set(g.runs[lab]))
        if not episodes:
            continue
        p = _point(g, lab, episodes)
        p["equivalent_cpu"] = _equivalent(p["msd"], a, b)
        margin = p["margin"] if math.isfinite(p["margin"]) else 0.0
        # a larger msd is worth less compute: the range swaps ends
        p["equivalent_range"] = (_equivalent(p["msd"] + margin, a, b),
                                 _equivalent(p["msd"] - margin, a, b))
        p["worth"] = p["equivalent_cpu"] / p["cpu"] if p["cpu"] > 0 else math.nan
        p["extrapolated"] = not lo <= p["equivalent_cpu"] <= hi
        placed.append(p)
    return points, placed, (a, b)


def _rms(msd: float) -> str:
    return f"{math.sqrt(msd):.2f}" if msd >= 0 else "< 0"


def _msd(p: dict) -> str:
    return (f"{p['msd']:.2f} ± {p['margin']:.2f}" if math.isfinite(p["margin"])
            else f"{p['msd']:.2f}")


def markdown(groups, curve: str) -> str:
    lines = []
    for g in groups:
        points, placed, fit = placements(g, curve)
        if fit is None:
            continue
        a, b = fit
        mc = float(np.mean([p["reference_mc"] for p in points]))
        runs = points[0]["reference_runs"]
        lines += [f"## {g.name}", "",
                  f"Reference: {runs} runs pooled, one run's Monte Carlo error {mc:.2f} m "
                  f"(the pool's {mc / math.sqrt(runs):.2f} m). The {curve} curve: msd = "
                  f"{a:.3g} * cpu^{b:.3f} (cpu in us per step; msd proportional to "
                  f"M^{b:.2f} where the cost grows as M).", "",
                  "| label | n | M | filter CPU [us/step] | msd [m^2] | rms [m] | "
                  "equivalent CPU [us/step] | worth |", "|---|---|---|---|---|---|---|---|"]
        for p in points:
            lines.append(f"| {p['label']} (curve) | {p['n']} | {p['particles']:.0f} | "
                         f"{p['cpu']:.0f} | {_msd(p)} | {_rms(p['msd'])} | | |")
        for p in placed:
            lo_, hi_ = p["equivalent_range"]
            rng = (f" ({lo_:.0f}-{hi_:.0f})" if math.isfinite(lo_) and math.isfinite(hi_)
                   else " (range unbounded)")
            eq = (f"{p['equivalent_cpu']:.0f}{rng}" + (" extrapolated" if p["extrapolated"]
                                                         else "")
                  if math.isfinite(p["equivalent_cpu"]) else "n/a")
            lines.append(f"| {p['label']} | {p['n']} | {p['particles']:.0f} | {p['cpu']:.0f} | "
                         f"{_msd(p)} | {_rms(p['msd'])} | {eq} | {p['worth']:.2f} |")
        lines.append("")
    return "\n".join(lines) or (f"no group with {METRIC} (reference_runs >= 2) and a {curve} "
                                "curve of two or more particle counts in these runs\n")


def figure(path: Path, g: Group, points, placed, fit) -> None:
    from .figures import _plain_log_ticks, _plt

    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    a, b = fit
    x = np.array([p["cpu"] for p in points])
    ax.errorbar(x, [math.sqrt(p["msd"]) for p in points], fmt="o-", color="k", capsize=3,
                yerr=_root_err(points), label=f"{points[0]['label'].split()[0]} (curve)")
    xs = np.geomspace(min(x.min(), *(p["cpu"] for p in placed)) if placed else x.min(),
                      max(x.max(), *(p["cpu"] for p in placed)) if placed else x.max(), 50)
    ax.plot(xs, np.sqrt(a * xs ** b), "k:", lw=1, label=f"fit: msd ~ cpu^{b:.2f}")
    if placed:
        ax.errorbar([p["cpu"] for p in placed], [math.sqrt(max(p["msd"], 0)) for p in placed],
                    yerr=_root_err(placed), fmt="s", color="tab:red", capsize=3,
                    label="other estimators")
        for p in placed:
            ax.annotate(p["label"], (p["cpu"], math.sqrt(max(p["msd"], 0))), fontsize=7,
                        xytext=(3, 3), textcoords="offset points")
    for p in points:
        ax.annotate(f"M={p['particles']:.0f}", (p["cpu"], math.sqrt(p["msd"])), fontsize=7,
                    xytext=(3, -9), textcoords="offset points")
    ax.set_xscale("log")
    ax.set_yscale("log")
    _plain_log_ticks(ax.xaxis)
    ax.set_xlabel("filter CPU time per control step [us]")
    ax.set_ylabel("distance to the posterior mean, sqrt(mean msd) [m]")
    ax.set_title(f"{g.name}: accuracy bought per unit of compute", loc="left", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _root_err(points):
    """Asymmetric error bars of sqrt(msd) from msd's margin (the lower end clipped at 0)."""
    lo, hi = [], []
    for p in points:
        m = p["margin"] if math.isfinite(p["margin"]) else 0.0
        root = math.sqrt(max(p["msd"], 0.0))
        lo.append(root - math.sqrt(max(p["msd"] - m, 0.0)))
        hi.append(math.sqrt(max(p["msd"] + m, 0.0)) - root)
    return [lo, hi]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m testbed.app.report.posterior",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("folders", type=Path, nargs="+", metavar="SWEEP_DIR")
    parser.add_argument("--curve", default="fastslam1",
                        help="the variant run at several particle counts (default fastslam1)")
    parser.add_argument("--out", type=Path, help="write posterior_<group>.png here")
    args = parser.parse_args(argv)
    try:
        status = job_status(args.folders)
        groups = build_groups(load_runs(args.folders, status))
        print(status.line(limit=10) + "\n")
        print(markdown(groups, args.curve))
        if args.out is not None:
            from .figures import _slug

            args.out.mkdir(parents=True, exist_ok=True)
            for g in groups:
                points, placed, fit = placements(g, args.curve)
                if fit is not None:
                    path = args.out / f"posterior_{_slug(g.name)}.png"
                    figure(path, g, points, placed, fit)
                    print(f"wrote {path}")
    except HybridSlamError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
