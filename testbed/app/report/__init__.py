"""``hybridslam-report SWEEP_DIR [SWEEP_DIR...]``: the tables and figures of one or more sweeps.

    hybridslam-run -m +experiment=comparison hydra/launcher=joblib
    hybridslam-report multirun/comparison/DATE/TIME            # --strict: exit 1 if incomplete

Reads every run below the folders (:mod:`.runs`), checks the sweeps' jobs against their
``multirun.yaml`` and says on the **first line** which are missing or failed, groups the runs
by condition and pairs them on ``episode_sha256`` only, averaging a variant's filter seeds
within an episode first (:mod:`.tables`), and writes into ``--out`` (default: the first folder)

- ``summary.csv``: one row per group, variant and metric: n, mean, 95 % t margin, % vs the
  baseline, paired Wilcoxon p, within-episode (filter seed) SD, NEES mean / median / share in
  the chi-square band, ESS, final ancestors, filter wall and CPU time per step;
- ``summary.md``: the same as tables (also printed), with the job line first;
- ``figures/GROUP_KIND.png`` (:mod:`.figures`).

Exit status: 0; 1 with ``--strict`` when jobs are missing or failed; 2 on a bad input (a
folder without runs, a metrics file that is not an object, a non-numeric metric, ...).
Formulas: ``docs/metrics.md``.
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import sys
from pathlib import Path

from hybridslam.errors import HybridSlamError

from .. import outputs
from .runs import JobStatus, ReportError, Run
from .tables import DEFAULT_METRICS, choose_baseline, load_groups, paired_episodes, summary_rows

__all__ = ["CSV_COLUMNS", "ReportError", "Run", "JobStatus", "main", "report"]

CSV_COLUMNS = ("group", "condition_key", "variant", "baseline", "paired", "metric",
               "n_episodes", "n_runs", "mean", "margin", "percent_vs_baseline", "wilcoxon_p",
               "filter_seed_sd", "nees_mean", "nees_median", "nees_in_band", "neff_mean",
               "ancestors_final", "us_per_step", "cpu_us_per_step")


def _f(x, fmt="{:.3f}"):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    return fmt.format(x)


def markdown(status: JobStatus, groups, rows_by_group, figures) -> str:
    lines = [status.line(), "",
             "mean ± 95 % t margin over episodes (a variant's filter seeds averaged within each "
             "episode first; fs sd: their pooled spread); % = (baseline - variant) / baseline "
             "* 100; p = paired two-sided Wilcoxon over episodes; pairs on episode_sha256 "
             "only (closed loop: on episode_key, the set-up); NEES band: share of steps in the "
             "95 % chi-square(3) band", ""]
    for g in groups:
        rows = rows_by_group[g.name]
        baseline = rows[0]["baseline"] if rows else ""
        episodes, unpaired = paired_episodes(g, baseline)
        lines += [f"## {g.name}", "", f"condition: {g.description} (condition_key "
                  f"{(g.condition or 'none')[:16]}); baseline {baseline}; "
                  f"{len(episodes)} paired episodes", ""]
        if unpaired:
            lines += ["UNPAIRED (no episode in common with the baseline, never compared): "
                      + ", ".join(unpaired), ""]
        for metric in dict.fromkeys(r["metric"] for r in rows):
            lines += [f"### {metric}", "",
                      "| variant | n | mean | vs baseline | p | fs sd | NEES mean / median | "
                      "NEES band | ESS | ancestors | us/step (CPU) |",
                      "|---|---|---|---|---|---|---|---|---|---|---|"]
            for r in rows:
                if r["metric"] != metric:
                    continue
                lines.append(
                    f"| {r['variant']}{'' if r['paired'] else ' (unpaired)'} | "
                    f"{r['n_episodes']} ({r['n_runs']}) | {_f(r['mean'])} ± {_f(r['margin'])} "
                    f"| {_f(r['percent_vs_baseline'], '{:+.1f} %')} | {_f(r['wilcoxon_p'])} | "
                    f"{_f(r['filter_seed_sd'])} | {_f(r['nees_mean'], '{:.3g}')} / "
                    f"{_f(r['nees_median'], '{:.3g}')} | {_f(r['nees_in_band'], '{:.2f}')} | "
                    f"{_f(r['neff_mean'], '{:.1f}')} | {_f(r['ancestors_final'], '{:.1f}')} | "
                    f"{_f(r['us_per_step'], '{:.0f}')} ({_f(r['cpu_us_per_step'], '{:.0f}')}) |")
            lines.append("")
        for path in figures.get(g.name, []):
            lines.append(f"![{path.stem}](figures/{path.name})")
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def _csv(rows) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_COLUMNS, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if isinstance(v, float) and math.isnan(v) else v)
                    for k, v in r.items()})
    return buf.getvalue()


def report(folders, out: Path, baseline: str = "fastslam1", metrics=DEFAULT_METRICS,
           figures: bool = True) -> tuple[JobStatus, str, list[dict]]:
    """Read, compare, write; returns ``(job status, markdown text, csv rows)``."""
    status, groups = load_groups(folders)
    rows_by_group, figs, all_rows = {}, {}, []
    for g in groups:
        base = choose_baseline(g, baseline)
        rows = summary_rows(g, base, metrics)
        rows_by_group[g.name] = rows
        all_rows += rows
        if figures:
            from .figures import write_figures

            figs[g.name] = write_figures(out / "figures", g, rows, base)
    text = markdown(status, groups, rows_by_group, figs)
    out.mkdir(parents=True, exist_ok=True)
    outputs.write_atomic(out / "summary.csv", lambda fh: fh.write(_csv(all_rows)))
    outputs.write_atomic(out / "summary.md", lambda fh: fh.write(text))
    return status, text, all_rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="hybridslam-report", description=__doc__.split("\n")[0])
    parser.add_argument("folders", type=Path, nargs="+", metavar="SWEEP_DIR",
                        help="multirun (or any) folders of runs")
    parser.add_argument("--baseline", default="fastslam1",
                        help="label or variant to compare against (default fastslam1)")
    parser.add_argument("--metric", action="append", dest="metrics",
                        help=f"metric key (repeatable; default {', '.join(DEFAULT_METRICS)})")
    parser.add_argument("--out", type=Path, help="where summary.* and figures/ go (default: "
                        "the first SWEEP_DIR)")
    parser.add_argument("--no-figures", action="store_true", help="tables only")
    parser.add_argument("--strict", action="store_true",
                        help="exit 1 when a job of the sweep is missing, failed, interrupted "
                             "or incomplete")
    args = parser.parse_args(argv)
    try:
        status, text, _ = report(args.folders, args.out or args.folders[0], args.baseline,
                                 tuple(args.metrics or DEFAULT_METRICS), not args.no_figures)
    except HybridSlamError as err:
        print(f"hybridslam-report: error: {' '.join(str(err).split())}", file=sys.stderr)
        return 2
    # the terminal names the first 10 missing jobs; summary.md keeps the whole list
    first, _, rest = text.partition("\n")
    sys.stdout.write(status.line(limit=10) + "\n" + rest if first == status.line() else text)
    return 1 if args.strict and not status.complete else 0


if __name__ == "__main__":
    sys.exit(main())
