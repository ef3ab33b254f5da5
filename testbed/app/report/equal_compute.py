"""Equal compute, method by method: each method against FastSLAM 1.0 and 2.0 given its filter
time, on the same episodes (docs/results.md's equal-compute tables).

    python -m testbed.app.report.equal_compute SWEEP_DIR [SWEEP_DIR ...] [--target smoothing]

A *method* is a variant with an equal-compute partner: ``fastslam1_eq_S`` / ``fastslam2_eq_S``
(optionally with a source suffix such as ``_dense``) is FastSLAM at the particle count whose
filter CPU time matched the method's (``benchmarks/equal_compute.py``), where ``S`` is the
method's short name (:data:`SHORT`). Runs are grouped and paired as in ``hybridslam-report``
(:mod:`.tables`: one condition per group, pairing on ``episode_sha256`` only, filter seeds
averaged within an episode first), and every comparison uses the episodes the method and its
partner share.

For each method and metric (truth pose RMSE, the pose and landmark distances to the posterior
reference where the runs have them, and the squared distance to the posterior mean where the
reference pooled several runs: ``reference_runs``, docs/metrics.md) the table gives the
method's mean with its 95 % t margin, each partner's, the paired two-sided Wilcoxon p of
partner against method and the partner's filter CPU time as a multiple of the method's in these
runs (above 1: the partner got more time than the method, and the row errs in its favour; a
note under the table says when the two labels' CPU times come from different sweep folders,
which compare two periods of a machine whose speed drifts: only the ratio within one sweep
counts); a second table gives what each got: particles, filter CPU time per step, median NEES
(median over runs of the runs' medians), final surviving ancestors. With ``--target LABEL``
(e.g. the smoothing optimum on recorded data) every row also gives the ratio of its truth RMSE
mean to the target's.

With ``--calibrate`` it prints instead, for each partner, the particle count whose filter CPU
time in *these* runs would have matched its method's: interpolated (:func:`count_at_time`)
between the CPU times of the sweep's own FastSLAM runs (the plain filter at M = 100 and every
partner). Timing only: no accuracy enters it. The counts hold for a rerun of the whole sweep
(methods and partners interleaved again), not for the partners rerun alone: a shared machine's
speed moves by the hour, so a partners-only rerun compares the times of two periods
(docs/benchmarks.md, "Calibrating on a sweep's own times").
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from hybridslam.errors import HybridSlamError
from hybridslam.stats import mean_margin, paired_wilcoxon

from .runs import ReportError
from .tables import Group, _per_episode, _value, load_groups

# the short names of the methods in their equal-compute partners' names
SHORT = {"ga_fastslam": "ga", "pso_fastslam": "pso", "ga_pso_fastslam": "gapso",
         "ga_pso_fastslam_c": "gapso_c", "fastslam1_rm": "rm", "fastslam1_rm_is": "rm_is",
         "ga_pso_fastslam_rm": "gapso_rm"}
SUFFIXES = ("", "_dense", "_mrclam")
METRICS = {"rmse_pose_m": "truth", "rmse_pose_ref_m": "reference",
           "rmse_landmarks_ref_m": "landmarks to reference",
           # with reference_runs >= 2: the pooled reference's own variance removed; the
           # squares, whose mean is unbiased (their roots are clipped at 0)
           "msd_pose_post_m2": "posterior mean, squared [m^2]",
           "msd_landmarks_post_m2": "landmarks to posterior, squared [m^2]"}


def partners(g: Group, method: str) -> dict[str, str]:
    """``{"fastslam1": label, "fastslam2": label}`` of the method's partners in the group."""
    out = {}
    for fs in ("fastslam1", "fastslam2"):
        found = [f"{fs}_eq_{SHORT[method]}{s}" for s in SUFFIXES
                 if f"{fs}_eq_{SHORT[method]}{s}" in g.runs]
        if len(found) > 1:
            raise ReportError(f"{g.name}: {method} has several {fs} partners {found}; report "
                              "one source at a time")
        if found:
            out[fs] = found[0]
    return out


def _runs(g: Group, label: str, episodes=None):
    """The label's runs, on ``episodes`` (episode keys) only when given."""
    return [r for ep, rs in g.runs[label].items() if episodes is None or ep in episodes
            for r in rs]


def _median(runs, key) -> float:
    vals = [_value(r, key) for r in runs]
    vals = [v for v in vals if math.isfinite(v)]
    return float(np.median(vals)) if vals else math.nan


def _cpu(g: Group, label: str, episodes=None) -> float:
    """The label's mean filter CPU time per control step [us] over its runs (on ``episodes``
    only when given; NaN where a run lacks it)."""
    return float(np.mean([_value(r, "filter_cpu_us_per_step")
                          for r in _runs(g, label, episodes)]))


def sweeps(g: Group, labels, episodes=None) -> list[str]:
    """The sweep folders (:attr:`~.runs.Run.sweep`) of the labels' runs (on ``episodes`` only
    when given), sorted: where their CPU times were measured."""
    return sorted({str(r.sweep) for lab in labels for r in _runs(g, lab, episodes)})


def mixed_sweeps_note(what: str, folders) -> str | None:
    """A note when ``what``'s CPU times come from more than one sweep folder, else None."""
    if len(folders) < 2:
        return None
    return (f"{what}: CPU times from {len(folders)} sweep folders ({', '.join(folders)}); a "
            "shared machine's speed drifts between sweeps, so only CPU times within one "
            "sweep compare")


def comparisons(g: Group, target: str | None = None, notes: list | None = None
                ) -> tuple[list[dict], list[dict]]:
    """(one row per method, metric and partner; one row per label: what it got). A metric
    that some of a comparison's runs lack leaves its row out, with a line in ``notes``; a
    method and partner whose CPU times come from different sweep folders keep their rows,
    with a line in ``notes`` saying so."""
    rows, costs, seen = [], [], []
    tgt = target if target in g.runs else None
    for method in (lab for lab in g.order if lab in SHORT):
        pair = partners(g, method)
        for partner in pair.values():
            # accuracy and time on the episodes both ran, so that one ratio fits one row
            episodes = sorted(set(g.runs[method]) & set(g.runs[partner]))
            note = mixed_sweeps_note(f"{method} against {partner}",
                                     sweeps(g, (method, partner), episodes))
            if note and notes is not None:
                notes.append(note)
            for metric, name in METRICS.items():
                runs = [r for lab in (method, partner) for r in _runs(g, lab, episodes)]
                lacking = sum(not math.isfinite(_value(r, metric)) for r in runs)
                if not episodes or lacking:
                    if episodes and lacking < len(runs) and notes is not None:
                        notes.append(f"{method} against {partner}: {metric} left out, "
                                     f"{lacking} of their {len(runs)} runs lack it")
                    continue
                a, _ = _per_episode(g.runs[method], episodes, metric)
                b, _ = _per_episode(g.runs[partner], episodes, metric)
                rows.append({"group": g.name, "method": method, "partner": partner,
                             "metric": name, "n": len(episodes),
                             "method_mean": mean_margin(a), "partner_mean": mean_margin(b),
                             "better_on": int(np.sum(a < b)), "p": paired_wilcoxon(b, a),
                             "cpu_ratio": (_cpu(g, partner, episodes)
                                           / _cpu(g, method, episodes))})
        if pair:
            seen += [lab for lab in (method, *pair.values()) if lab not in seen]
    def truth(lab):
        return float(np.mean([_value(r, "rmse_pose_m") for r in _runs(g, lab)]))

    base = [lab for lab in g.order if lab not in seen and lab in ("fastslam1", "fastslam2")]
    for lab in dict.fromkeys(([tgt] if tgt else []) + base + seen):  # the target once
        runs = _runs(g, lab)
        costs.append({"group": g.name, "label": lab, "runs": len(runs),
                      "particles": _median(runs, "particles"),
                      "cpu_us": _cpu(g, lab),
                      "nees_median": _median(runs, "nees_pose_median"),
                      "ancestors": float(np.mean([_value(r, "ancestors_final") for r in runs])),
                      "truth": truth(lab),
                      "vs_target": truth(lab) / truth(tgt) if tgt else math.nan})
    return rows, costs


def count_at_time(counts, times, t: float) -> tuple[float, bool]:
    """The particle count whose filter time is ``t``, and whether ``t`` lies within ``times``.

    Piecewise linear in log M and log time between the measured ``(counts, times)``, the times
    made non-decreasing in M first (noise can make a larger M look faster); beyond them, along
    the end segment's line; with a single count, time proportional to M.
    """
    order = np.argsort(counts)
    lm = np.log(np.asarray(counts, float)[order])
    lt = np.maximum.accumulate(np.log(np.asarray(times, float)[order]))
    x = math.log(t)
    inside = bool(lt[0] <= x <= lt[-1])
    if len(lm) == 1:
        return float(np.exp(lm[0] + x - lt[0])), inside
    if inside:
        return float(np.exp(np.interp(x, lt, lm))), inside
    i = 0 if x < lt[0] else len(lm) - 2
    rise = lt[i + 1] - lt[i]
    if rise <= 0:  # a flat end segment: no slope to follow, keep its end count
        return float(np.exp(lm[0] if i == 0 else lm[-1])), inside
    return float(np.exp(lm[i] + (x - lt[i]) * (lm[i + 1] - lm[i]) / rise)), inside


def calibration(g: Group) -> list[dict]:
    """One row per partner: its count, its CPU time over the method's, and the count that
    these runs' own FastSLAM CPU times put at the method's time."""
    rows = []
    for method in (lab for lab in g.order if lab in SHORT):
        for fs, partner in partners(g, method).items():
            labels = [lab for lab in g.runs if lab == fs or lab.startswith(f"{fs}_eq_")]
            points: dict[float, list[float]] = {}
            for lab in labels:
                m, cpu = _median(_runs(g, lab), "particles"), _cpu(g, lab)
                if math.isfinite(m) and math.isfinite(cpu) and m > 0 and cpu > 0:
                    points.setdefault(m, []).append(cpu)
            target = _cpu(g, method)
            if not points or not math.isfinite(target):
                continue
            counts = sorted(points)
            m_new, inside = count_at_time(counts, [np.mean(points[m]) for m in counts], target)
            rows.append({"group": g.name, "method": method, "partner": partner,
                         "particles": _median(_runs(g, partner), "particles"),
                         "cpu_ratio": _cpu(g, partner) / target,
                         "suggested": max(1, int(round(m_new))), "inside": inside,
                         "points": len(counts), "sweeps": sweeps(g, [method, *labels])})
    return rows


def calibration_markdown(groups) -> str:
    lines = []
    for g in groups:
        rows = calibration(g)
        if not rows:
            continue
        lines += [f"## {g.name}", "", "| partner | method | M | its CPU / method's | "
                  "M at the method's CPU | FastSLAM counts it used |", "|---|---|---|---|---|---|"]
        for r in rows:
            note = "" if r["inside"] else " (extrapolated)"
            lines.append(f"| {r['partner']} | {r['method']} | {r['particles']:.0f} | "
                         f"{r['cpu_ratio']:.2f} | {r['suggested']}{note} | {r['points']} |")
        notes = [n for r in rows if (n := mixed_sweeps_note(
            f"{r['partner']} for {r['method']}", r["sweeps"]))]
        lines += ["", *(f"- {n}" for n in notes), *([""] if notes else [])]
    if not lines:
        return "no method with an equal-compute partner in these runs\n"
    lines.append("Timing only: log M interpolated against log filter CPU time between these "
                 "runs' FastSLAM counts. To apply one, set `particles` in "
                 "conf/variant/PARTNER.yaml (say why there) and rerun the whole sweep, its "
                 "methods beside their partners: a partners-only rerun compares the times of "
                 "two periods of a machine whose speed drifts.")
    return "\n".join(lines) + "\n"


def _mm(x) -> str:
    return f"{x[0]:.2f} ± {x[1]:.2f}" if math.isfinite(x[1]) else f"{x[0]:.2f}"


def markdown(groups, target=None) -> str:
    lines = []
    for g in groups:
        notes = []
        rows, costs = comparisons(g, target, notes)
        if not rows:
            lines += [f"- {g.name}: {n}" for n in notes]
            continue
        lines += [f"## {g.name}", "", "| method (M = 100) | metric [m] | n | method | "
                  "FastSLAM at its time | | method better on | p | its CPU / method's |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for r in rows:
            p = f"{r['p']:.3g}" if r["n"] > 1 else "n/a"  # no paired test on one episode
            lines.append(f"| {r['method']} | {r['metric']} | {r['n']} | {_mm(r['method_mean'])}"
                         f" | {_mm(r['partner_mean'])} | {r['partner']} | {r['better_on']}/"
                         f"{r['n']} | {p} | {r['cpu_ratio']:.2f} |")
        lines += ["", "| label | runs | M | filter CPU [us/step] | median NEES | ancestors "
                  "(final) | truth RMSE [m] |" + (f" / {target} |" if target else ""),
                  "|---|---|---|---|---|---|---|" + ("---|" if target else "")]
        for c in costs:
            m = f"{c['particles']:.0f}" if math.isfinite(c["particles"]) else "-"
            lines.append(f"| {c['label']} | {c['runs']} | {m} | "
                         f"{c['cpu_us']:.0f} | {c['nees_median']:.3g} | {c['ancestors']:.1f} | "
                         f"{c['truth']:.2f} |" + (f" {c['vs_target']:.2f} |" if target else ""))
        lines += ["", *(f"- {n}" for n in notes), *([""] if notes else [])]
    return "\n".join(lines) or "no method with an equal-compute partner in these runs\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m testbed.app.report.equal_compute",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("folders", type=Path, nargs="+", metavar="SWEEP_DIR")
    parser.add_argument("--target", help="a label whose truth RMSE each row is divided by "
                        "(e.g. smoothing)")
    parser.add_argument("--calibrate", action="store_true",
                        help="print each partner's particle count at its method's CPU time in "
                        "these runs instead of the comparison")
    args = parser.parse_args(argv)
    try:
        status, groups = load_groups(args.folders)
        if args.target is not None and not any(args.target in g.runs for g in groups):
            labels = sorted({lab for g in groups for lab in g.order})
            raise ReportError(f"--target {args.target!r} is no label of these runs; their "
                              f"labels: {', '.join(labels)}")
        print(status.line(limit=10) + "\n")
        print(calibration_markdown(groups) if args.calibrate else markdown(groups, args.target))
    except HybridSlamError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
