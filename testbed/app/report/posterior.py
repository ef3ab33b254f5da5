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
- ``equivalent CPU``: the curve's CPU time at that msd, ``(msd / a)^(1 / b)``, the curve
  refitted on the episodes the label shares with every curve point, with a 95 % bootstrap range
  (episodes resampled, label and curve together, so the pairing and the curve's own msd error
  both enter; the curve's CPU times stay at their means, which vary far less);
  ``worth = equivalent CPU / its own CPU``: above 1 the label reaches its accuracy for less
  compute than the curve, below 1 it pays more. Outside the curve's CPU range the
  equivalent is extrapolated and marked so (``range extrapolated`` where only the bootstrap
  range reaches outside); a label within the pool's own error (msd <= 0) has
  none.

The curve's labels are those whose label without the particle count (:func:`curve_key`) is
``--curve``: ``fastslam1``, ``fastslam1@300``, ``fastslam1 particles=300`` all join the curve
``fastslam1``, while ``fastslam1 particles=300 resample_threshold=0.5`` makes a curve of its
own. Runs are grouped and paired as in ``hybridslam-report`` (:mod:`.tables`). Curve points
with msd <= 0, a curve that does not fall with CPU time, and labels lacking the metric or the
CPU time on some runs are left out with a note under the table; a note also says when the
curve's CPU times come from more than one sweep folder, or a label's from a folder the curve's
do not (a shared machine's speed drifts between sweeps: only times within one sweep compare,
and ``worth`` is a ratio of times). With ``--out`` a figure for
each group with a curve, ``posterior_<group>.png``: rms against CPU time, the curve, its fit,
the other labels and one reference run's own error (the floor a single reference puts under
every distance to it).
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.stats import bootstrap

from hybridslam.errors import HybridSlamError
from hybridslam.stats import mean_margin

from .equal_compute import mixed_sweeps_note, sweeps
from .tables import Group, _per_episode, _value, load_groups

__all__ = ["Placement", "curve_fit", "curve_key", "main", "placements"]

METRIC = "msd_pose_post_m2"
BOOTSTRAP = 2000


def curve_key(label: str) -> str:
    """A label without its particle count: the configuration a curve runs at several counts."""
    return re.sub(r"(@\d+| particles=\S+)", "", label)


@dataclass
class Placement:
    """:func:`placements`' answer for one group: the curve's points, the other labels placed on
    it, the fit ``(a, b)`` over the curve's shared episodes (None without a curve) and notes on
    what was left out and why."""

    points: list = field(default_factory=list)
    placed: list = field(default_factory=list)
    fit: tuple | None = None
    notes: list = field(default_factory=list)


def _runs(g: Group, label: str, episodes):
    return [r for e in episodes for r in g.runs[label][e]]


def _complete(g: Group, label: str, episodes) -> bool:
    return all(math.isfinite(_value(r, METRIC))
               and math.isfinite(_value(r, "filter_cpu_us_per_step"))
               for r in _runs(g, label, episodes))


def _point(g: Group, label: str, episodes) -> dict:
    runs = _runs(g, label, episodes)
    per_episode, _ = _per_episode(g.runs[label], episodes, METRIC)
    mean, margin = mean_margin(per_episode)
    return {"label": label, "n": len(episodes), "msd": mean, "margin": margin,
            "per_episode": per_episode,
            "particles": float(np.median([_value(r, "particles") for r in runs])),
            "cpu": float(np.mean([_value(r, "filter_cpu_us_per_step") for r in runs])),
            "reference_mc": float(np.mean([_value(r, "reference_mc_pose_m") for r in runs])),
            "reference_runs": int(runs[0].metrics.get("reference_runs", 1))}


def curve_fit(cpu, msd) -> tuple[float, float]:
    """``(a, b)`` of ``msd = a * cpu^b``, least squares in logs (NaN where an msd is <= 0)."""
    msd = np.asarray(msd, dtype=float)
    if np.any(~(msd > 0)):
        return math.nan, math.nan
    b, log_a = np.polyfit(np.log(np.asarray(cpu, dtype=float)), np.log(msd), 1)
    return float(math.exp(log_a)), float(b)


def _equivalent(msd: float, a: float, b: float) -> float:
    return (msd / a) ** (1.0 / b) if msd > 0 and b < 0 else math.nan


def _curve_points(g: Group, curve: str, episodes, notes) -> list[dict]:
    members = [lab for lab in g.order if curve_key(lab) == curve]
    points = sorted((_point(g, lab, episodes) for lab in members
                     if _complete(g, lab, episodes)), key=lambda p: p["particles"])
    dropped = [lab for lab in members if not _complete(g, lab, episodes)]
    if dropped:
        notes.append(f"curve labels without {METRIC} or CPU time on every run: {dropped}")
    return points


def placements(g: Group, curve: str) -> Placement:
    """The curve ``curve`` (labels whose :func:`curve_key` it is) of group ``g`` and every
    other label placed on it, each refitted on the episodes that label shares with every curve
    point (module docstring)."""
    out = Placement()
    members = [lab for lab in g.order if curve_key(lab) == curve]
    if not members:
        return out
    shared = sorted(set.intersection(*(set(g.runs[lab]) for lab in members)))
    if not shared:
        out.notes.append(f"the {curve} curve's labels {members} share no episode")
        return out
    points = _curve_points(g, curve, shared, out.notes)
    bad = [p["label"] for p in points if not p["msd"] > 0]
    if bad:
        out.notes.append(f"curve points with msd <= 0 (within the pool's own error), left out: "
                         f"{bad}")
        points = [p for p in points if p["msd"] > 0]
    if len({p["particles"] for p in points}) < 2:
        out.notes.append(f"the {curve} curve has fewer than two particle counts with "
                         f"{METRIC} > 0: nothing to place on it")
        return out
    out.points = points
    out.fit = curve_fit([p["cpu"] for p in points], [p["msd"] for p in points])
    if not out.fit[1] < 0:
        out.notes.append(f"the {curve} curve does not fall with CPU time (msd ~ cpu^"
                         f"{out.fit[1]:.3f}): no label placed")
        return out
    lo, hi = min(p["cpu"] for p in points), max(p["cpu"] for p in points)
    for lab in g.order:
        if lab in members:
            continue
        episodes = [e for e in shared if e in g.runs[lab]]
        if not episodes or not _complete(g, lab, episodes):
            if any(math.isfinite(_value(r, METRIC)) for r in _runs(g, lab, episodes)):
                out.notes.append(f"{lab}: {METRIC} or CPU time missing on some runs, left out")
            continue
        kept = [q for q in _curve_points(g, curve, episodes, [])
                if q["label"] in {p["label"] for p in points}]
        out.placed.append(_place(g, lab, episodes, kept, (lo, hi)))
    out.notes += _sweep_notes(g, curve, [p["label"] for p in points], shared, out.placed)
    return out


def _sweep_notes(g: Group, curve: str, members, shared, placed) -> list[str]:
    """Notes on CPU times from different sweep folders: the curve's points among themselves,
    and each placed label against the curve (its worth is a ratio of the two's times)."""
    own = sweeps(g, members, shared)
    notes = [n for n in [mixed_sweeps_note(f"the {curve} curve", own)] if n]
    apart = [f"{p['label']} ({', '.join(other)})" for p in placed
             if (other := [f for f in sweeps(g, [p["label"]], shared) if f not in own])]
    if apart:
        notes.append("CPU times from sweep folders the curve's do not come from (a shared "
                     "machine's speed drifts between sweeps, and worth compares the two's "
                     "times): " + "; ".join(apart))
    return notes


def _place(g: Group, lab: str, episodes, points, cpu_range) -> dict:
    """The label on the curve refitted on its episodes; the 95 % range of its equivalent CPU
    from a bootstrap over those episodes (label and curve resampled together, so the pairing
    and the curve's own msd error both enter; its CPU times are held at their means)."""
    p = _point(g, lab, episodes)
    cpu = [q["cpu"] for q in points]
    a, b = curve_fit(cpu, [q["msd"] for q in points])
    p["equivalent_cpu"] = _equivalent(p["msd"], a, b)
    p["worth"] = p["equivalent_cpu"] / p["cpu"]
    p["extrapolated"] = (math.isfinite(p["equivalent_cpu"])
                         and not cpu_range[0] <= p["equivalent_cpu"] <= cpu_range[1])
    p["equivalent_range"] = (math.nan, math.nan)
    if len(episodes) > 1 and math.isfinite(p["equivalent_cpu"]):
        def statistic(own, *curve):
            if not np.mean(own) > 0:  # the label within the pool's error: unbounded above
                return math.inf
            # a curve point resampled to <= 0 is left out, as from the fit itself
            kept = [(c, np.mean(m)) for c, m in zip(cpu, curve, strict=True) if np.mean(m) > 0]
            if len(kept) < 2:
                return math.nan
            return _equivalent(float(np.mean(own)), *curve_fit(*zip(*kept, strict=True)))

        ci = bootstrap((p["per_episode"], *(q["per_episode"] for q in points)), statistic,
                       paired=True, vectorized=False, n_resamples=BOOTSTRAP,
                       method="percentile", random_state=np.random.default_rng(0)
                       ).confidence_interval
        p["equivalent_range"] = (float(ci.low), float(ci.high))
    p["range_extrapolated"] = (not p["extrapolated"] and any(
        math.isfinite(v) and not cpu_range[0] <= v <= cpu_range[1]
        for v in p["equivalent_range"]))
    return p


def _rms(msd: float) -> str:
    return f"{math.sqrt(msd):.2f}" if msd >= 0 else "< 0"


def _msd(p: dict) -> str:
    return (f"{p['msd']:.2f} ± {p['margin']:.2f}" if math.isfinite(p["margin"])
            else f"{p['msd']:.2f}")


def _equivalent_text(p: dict) -> str:
    if not p["msd"] > 0:
        return "within the pool's own error (msd <= 0)"
    if not math.isfinite(p["equivalent_cpu"]):
        return "n/a"
    lo, hi = p["equivalent_range"]
    rng = ("range n/a" if not math.isfinite(lo) else
           f"{lo:.0f}-{hi:.0f}" if math.isfinite(hi) else f"{lo:.0f}-unbounded")
    return f"{p['equivalent_cpu']:.0f} ({rng})" + (
        " extrapolated" if p["extrapolated"] else
        " range extrapolated" if p.get("range_extrapolated") else "")


def markdown(placed_groups, curve: str) -> str:
    """The tables of ``[(group, its Placement), ...]``."""
    lines = []
    for g, pl in placed_groups:
        if pl.fit is None or not pl.points:
            lines += [f"## {g.name}", "", *(f"- {n}" for n in pl.notes), ""] if pl.notes else []
            continue
        a, b = pl.fit
        mc = float(np.mean([p["reference_mc"] for p in pl.points]))
        runs = pl.points[0]["reference_runs"]
        lines += [f"## {g.name}", "",
                  f"Reference: {runs} runs pooled, one run's Monte Carlo error {mc:.2f} m "
                  f"(the pool's {mc / math.sqrt(runs):.2f} m). The {curve} curve on its "
                  f"{pl.points[0]['n']} shared episodes: msd = {a:.3g} * cpu^{b:.3f} (cpu in "
                  "us per step). Each other label's row refits it on the episodes that label "
                  "shares; the range is a 95 % bootstrap over those episodes.", "",
                  "| label | n | M | filter CPU [us/step] | msd [m^2] | rms [m] | "
                  "equivalent CPU [us/step] | worth |", "|---|---|---|---|---|---|---|---|"]
        for p in pl.points:
            lines.append(f"| {p['label']} (curve) | {p['n']} | {p['particles']:.0f} | "
                         f"{p['cpu']:.0f} | {_msd(p)} | {_rms(p['msd'])} | | |")
        for p in pl.placed:
            worth = f"{p['worth']:.2f}" if math.isfinite(p["worth"]) else "n/a"
            lines.append(f"| {p['label']} | {p['n']} | {p['particles']:.0f} | {p['cpu']:.0f} | "
                         f"{_msd(p)} | {_rms(p['msd'])} | {_equivalent_text(p)} | {worth} |")
        lines += ["", *(f"- {n}" for n in pl.notes), ""] if pl.notes else [""]
    return "\n".join(lines) or (f"no group with {METRIC} (reference_runs >= 2) and a {curve} "
                                "curve of two or more particle counts in these runs\n")


def figure(path: Path, g: Group, pl: Placement, curve: str) -> None:
    from .figures import _plain_log_ticks, _plt

    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    a, b = pl.fit
    x = np.array([p["cpu"] for p in pl.points])
    ax.errorbar(x, [math.sqrt(p["msd"]) for p in pl.points], fmt="o-", color="k", capsize=3,
                yerr=_root_err(pl.points), label=f"{curve} (curve)")
    shown = [p for p in pl.placed if p["msd"] > 0]
    xs = np.geomspace(min([*x, *(p["cpu"] for p in shown)]),
                      max([*x, *(p["cpu"] for p in shown)]), 50)
    ax.plot(xs, np.sqrt(a * xs ** b), "k:", lw=1, label=f"fit: msd ~ cpu^{b:.2f}")
    if shown:
        ax.errorbar([p["cpu"] for p in shown], [math.sqrt(p["msd"]) for p in shown],
                    yerr=_root_err(shown), fmt="s", color="tab:red", capsize=3,
                    label="other estimators")
        for p in shown:
            ax.annotate(p["label"], (p["cpu"], math.sqrt(p["msd"])), fontsize=7,
                        xytext=(3, 3), textcoords="offset points")
    mc = float(np.mean([p["reference_mc"] for p in pl.points]))
    ax.axhline(mc, color="0.5", ls="--", lw=1,
               label=f"one reference run's own error ({mc:.2f} m)")
    for p in pl.points:
        ax.annotate(f"M={p['particles']:.0f}", (p["cpu"], math.sqrt(p["msd"])), fontsize=7,
                    xytext=(3, -9), textcoords="offset points")
    ax.set_xscale("log")
    ax.set_yscale("log")
    # room on the right for the labels of the costliest points
    ax.set_xlim(right=xs.max() * 3)
    _plain_log_ticks(ax.xaxis)
    _plain_log_ticks(ax.yaxis)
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
                        help="the label, without its particle count, run at several counts "
                        "(default fastslam1; e.g. 'fastslam1 resample_threshold=0.5')")
    parser.add_argument("--out", type=Path, help="write posterior_<group>.png here")
    args = parser.parse_args(argv)
    if args.out is not None and args.out.exists() and not args.out.is_dir():
        parser.error(f"--out '{args.out}' exists and is not a directory")
    try:
        status, groups = load_groups(args.folders)
        print(status.line(limit=10) + "\n")
        placed = [(g, placements(g, args.curve)) for g in groups]
        print(markdown(placed, args.curve))
        if args.out is not None:
            from .figures import _slug

            args.out.mkdir(parents=True, exist_ok=True)
            for g, pl in placed:
                if pl.fit is not None and pl.points and pl.fit[1] < 0:
                    path = args.out / f"posterior_{_slug(g.name)}.png"
                    figure(path, g, pl, args.curve)
                    print(f"wrote {path}")
    except HybridSlamError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
