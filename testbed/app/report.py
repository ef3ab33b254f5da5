"""``hybridslam-report DIR``: one paired comparison table from the runs of a sweep.

A Hydra multirun such as::

    hybridslam-run -m seed=0,1,2,3,4 variant=fastslam1,fastslam2,ga_pso_fastslam

leaves one ``metrics.json`` per run below ``multirun/DATE/TIME/``. This tool reads them all,
groups the runs by variant (and particle count, where a sweep varies it), pairs them by
``(world, seed)`` (the runs of one seed replay the same noise, so the comparison is paired),
keeps the pairs every group has, and prints per group and metric the mean with its 95 %
Student-t margin, the percentage error against the baseline, ``(baseline - variant) /
baseline * 100`` (positive: lower error than the baseline), and the two-sided paired Wilcoxon
p-value, plus the median of the runs' median pose NEES and the filter time per control step.
Formulas: ``docs/metrics.md``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from hybridslam.errors import HybridSlamError
from hybridslam.stats import summarize

from . import outputs, sweep_status

DEFAULT_METRICS = ("rmse_pose_m", "rmse_landmarks_m", "rmse_pose_aligned_m",
                   "rmse_landmarks_aligned_m")


class ReportError(HybridSlamError):
    """A sweep folder holds no usable runs, or a metrics file is malformed."""


def load_runs(folder: Path) -> list[dict]:
    """Every ``metrics.json`` below ``folder`` (each with its ``path``)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ReportError(f"'{folder}' is not a directory")
    runs = []
    for path in sorted(folder.rglob("metrics.json")):
        try:
            m = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError) as err:
            raise ReportError(f"'{path}' is not readable JSON: {err}") from err
        sweep_status.validate_metrics(path, m, (*DEFAULT_METRICS, "nees_pose_median",
                                                "filter_us_per_step"))
        missing = [k for k in ("variant", "seed", "particles") if k not in m]
        if missing:
            raise ReportError(f"'{path}' lacks the key(s) {', '.join(missing)}")
        m["path"] = str(path)
        runs.append(m)
    if not runs:
        raise ReportError(f"no metrics.json below '{folder}': is it a hybridslam-run output?")
    return runs


def group_runs(runs: list[dict]) -> dict[str, dict[tuple, dict]]:
    """``{group label: {(world, seed): metrics}}``; the label adds ``@M`` particles where a
    variant ran with several particle counts."""
    counts: dict[str, set] = {}
    for m in runs:
        counts.setdefault(m["variant"], set()).add(m["particles"])
    groups: dict[str, dict[tuple, dict]] = {}
    for m in runs:
        label = m["variant"]
        if len(counts[label]) > 1:
            label = f"{label}@{m['particles']}"
        key = (m.get("world"), m["seed"])
        if key in groups.setdefault(label, {}):
            raise ReportError(
                f"two runs of {label} on world {key[0]} with seed {key[1]}: "
                f"'{groups[label][key]['path']}' and '{m['path']}'"
            )
        groups[label][key] = m
    return groups


def _value(m: dict, metric: str) -> float:
    v = m.get(metric)
    return float("nan") if v is None else float(v)


def compare(groups: dict, baseline: str, metrics=DEFAULT_METRICS) -> dict:
    """The paired comparison; see the module docstring. Returns ``{"pairs", "dropped",
    "rows": {metric: [summary rows]}, "nees": {label: median}, "us_per_step": {...}}``."""
    if baseline not in groups:
        raise ReportError(f"baseline {baseline!r} is not among the variants "
                          f"{', '.join(sorted(groups))} (set --baseline)")
    common = set.intersection(*(set(g) for g in groups.values()))
    if not common:
        raise ReportError("no (world, seed) was run by every variant: nothing to pair")
    pairs = sorted(common, key=lambda k: (str(k[0]), k[1]))
    dropped = {label: len(g) - len(pairs) for label, g in groups.items() if len(g) > len(pairs)}
    order = [baseline] + sorted(label for label in groups if label != baseline)
    rows = {}
    for metric in metrics:
        values = {label: np.array([_value(groups[label][k], metric) for k in pairs])
                  for label in order}
        if any(np.isnan(v).any() for v in values.values()):
            rows[metric] = None  # some run could not compute it (no truth, no landmarks)
            continue
        rows[metric] = summarize(values, baseline)
    nees = {label: float(np.nanmedian([_value(groups[label][k], "nees_pose_median")
                                       for k in pairs])) for label in order}
    cost = {label: float(np.nanmean([_value(groups[label][k], "filter_us_per_step")
                                     for k in pairs])) for label in order}
    return {"pairs": pairs, "dropped": dropped, "order": order, "rows": rows, "nees": nees,
            "us_per_step": cost}


def _f(x, fmt="{:.3f}"):
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else fmt.format(x)


def markdown(result: dict, baseline: str) -> str:
    lines = [f"{len(result['pairs'])} paired runs per variant (world, seed); baseline "
             f"{baseline}; mean ± 95 % t margin; % = (baseline - variant) / baseline * 100; "
             "p = paired two-sided Wilcoxon", ""]
    for metric, rows in result["rows"].items():
        lines += [f"### {metric}", ""]
        if rows is None:
            lines += ["not available in every run", ""]
            continue
        lines += ["| variant | mean | vs baseline | p | median NEES | us/step |",
                  "|---|---|---|---|---|---|"]
        for r in rows:
            label = r["variant"]
            lines.append(
                f"| {label} | {_f(r['mean'])} ± {_f(r['margin'])} | "
                f"{_f(r['percent_vs_baseline'], '{:+.1f} %')} | {_f(r['wilcoxon_p'])} | "
                f"{_f(result['nees'][label], '{:.3g}')} | "
                f"{_f(result['us_per_step'][label], '{:.0f}')} |"
            )
        lines.append("")
    if result["dropped"]:
        lines.append("unpaired runs left out: " + ", ".join(
            f"{k} {v}" for k, v in sorted(result["dropped"].items())))
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="hybridslam-report", description=__doc__.split("\n")[0])
    parser.add_argument("folder", type=Path, help="a multirun (or any) folder of runs")
    parser.add_argument("--baseline", default="fastslam1", help="variant to compare against")
    parser.add_argument("--metric", action="append", dest="metrics",
                        help=f"metric key (repeatable; default {', '.join(DEFAULT_METRICS)})")
    parser.add_argument("--out", type=Path, help="also write the table to this markdown file")
    parser.add_argument("--strict", action="store_true",
                        help="exit 1 when a job of the sweep is missing, failed, killed or "
                             "incomplete")
    args = parser.parse_args(argv)
    try:
        # what did not finish comes first (testbed.app.sweep_status), then the tables
        problems = sweep_status.problem_lines(sweep_status.sweep_jobs(args.folder))
        runs, left = sweep_status.usable(load_runs(args.folder))
        if left:
            problems.append(f"left out of the means ({len(left)} run(s) not complete):")
            problems += [f"  {m['path']}: {m.get('status')} "
                         f"{'; '.join(m.get('incomplete_reasons') or [])}" for m in left]
        if problems:
            sys.stdout.write("\n".join(problems) + "\n\n")
        if not runs:
            raise ReportError(f"no complete run below '{args.folder}'")
        conditions = sweep_status.by_condition(runs)
        parts = []
        for label, subset in conditions.items():
            result = compare(group_runs(subset), args.baseline,
                             tuple(args.metrics or DEFAULT_METRICS))
            head = f"## {label}\n\n" if len(conditions) > 1 else ""
            parts.append(head + markdown(result, args.baseline))
        text = "\n".join(parts)
        if args.out is not None:
            outputs.write_atomic(args.out, lambda fh: fh.write(text))
    except HybridSlamError as err:
        print(f"hybridslam-report: {' '.join(str(err).split())}", file=sys.stderr)
        return 2
    sys.stdout.write(text)
    return 1 if args.strict and problems else 0


if __name__ == "__main__":
    sys.exit(main())
