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

Every input is read and checked, and every table's and figure's data computed, before anything
is written: a bad input leaves a previous ``--out`` as it was.

Exit status: 0; 1 with ``--strict`` when jobs are missing or failed; 2 on a bad input (a
folder without runs, a metrics file that is not an object, a non-numeric metric, a ``--metric``
no run has, a ``--baseline`` that is not a label of a group, a malformed ``nees.csv``, ...).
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
from .runs import JobStatus, ReportError, Run, require_numbers
from .tables import (
    DEFAULT_BASELINE,
    DEFAULT_METRICS,
    choose_baseline,
    group_runs,
    load_groups,
    paired_episodes,
    require_metrics,
    summary_rows,
)

__all__ = ["CSV_COLUMNS", "ReportError", "Run", "JobStatus", "main", "report"]

CSV_COLUMNS = ("group", "condition_key", "variant", "baseline", "paired", "metric",
               "n_episodes", "n_runs", "mean", "margin", "percent_vs_baseline", "wilcoxon_p",
               "filter_seed_sd", "nees_mean", "nees_median", "nees_in_band", "neff_mean",
               "ancestors_final", "us_per_step", "cpu_us_per_step")


def _f(x, fmt="{:.3f}"):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    return fmt.format(x)


def markdown(status: JobStatus, groups, rows_by_group, figures, bases=None,
             wanted: str | None = None) -> str:
    """The report's text; ``bases``: each group's baseline (default: its rows'), ``wanted``:
    the ``--baseline`` asked for (None: the default, whose absence a group's header says)."""
    lines = [status.line(), "",
             "mean ± 95 % t margin over episodes (a variant's filter seeds averaged within each "
             "episode first; fs sd: their pooled spread); % = (baseline - variant) / baseline "
             "* 100; p = paired two-sided Wilcoxon over episodes; pairs on episode_sha256 "
             "only (closed loop: on episode_key, the set-up); NEES band: share of steps in the "
             "95 % chi-square(3) band", ""]
    for g in groups:
        rows = rows_by_group[g.name]
        baseline = (bases or {}).get(g.name) or rows[0]["baseline"]
        episodes, unpaired = paired_episodes(g, baseline)
        fallback = ("" if wanted is not None or baseline.split(" ")[0].split("@")[0]
                    == DEFAULT_BASELINE else f" (no {DEFAULT_BASELINE} in this group: its first "
                    "label)")
        lines += [f"## {g.name}", "", f"condition: {g.description} (condition_key "
                  f"{(g.condition or 'none')[:16]}); baseline {baseline}{fallback}; "
                  f"{len(episodes)} paired episodes", ""]
        if not rows:
            lines += ["no run of this group has a value of the metrics asked for", ""]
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


def _read_inputs(groups, metrics, asked: bool) -> None:
    """Check every input the tables and figures read, before anything is written: the
    metrics (each asked-for key some run has, every value a number) and every ``nees.csv``."""
    runs = [r for g in groups for r in group_runs(g)]
    if asked:
        require_metrics(runs, metrics)
    else:
        require_numbers(runs, metrics)
    for r in runs:
        _ = r.nees  # read and checked once (Run.nees), for the tables and the NEES figure


def report(folders, out: Path, baseline: str | None = None, metrics=None,
           figures: bool = True) -> tuple[JobStatus, str, list[dict]]:
    """Read, compare, write; returns ``(job status, markdown text, csv rows)``. ``baseline``:
    a label or variant every group must have (None: fastslam1 where a group has it, else its
    first label); ``metrics``: keys some run must have (None: :data:`DEFAULT_METRICS`, those
    the runs have). All of it is computed before the first file is written."""
    status, groups = load_groups(folders)
    _read_inputs(groups, metrics or DEFAULT_METRICS, metrics is not None)
    bases = {g.name: choose_baseline(g, baseline) for g in groups}
    rows_by_group = {g.name: summary_rows(g, bases[g.name], metrics or DEFAULT_METRICS)
                     for g in groups}
    all_rows = [r for g in groups for r in rows_by_group[g.name]]
    figs = {}
    if figures:
        from .figures import write_figures

        for g in groups:
            figs[g.name] = write_figures(out / "figures", g, rows_by_group[g.name],
                                         bases[g.name])
    text = markdown(status, groups, rows_by_group, figs, bases, baseline)
    out.mkdir(parents=True, exist_ok=True)
    outputs.write_atomic(out / "summary.csv", lambda fh: fh.write(_csv(all_rows)))
    outputs.write_atomic(out / "summary.md", lambda fh: fh.write(text))
    return status, text, all_rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="hybridslam-report", description=__doc__.split("\n")[0])
    parser.add_argument("folders", type=Path, nargs="+", metavar="SWEEP_DIR",
                        help="multirun (or any) folders of runs")
    parser.add_argument("--baseline",
                        help="label or variant to compare against, in every group (default "
                             "fastslam1 where a group has it, else the group's first label)")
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
                                 tuple(args.metrics) if args.metrics else None,
                                 not args.no_figures)
    except HybridSlamError as err:
        print(f"hybridslam-report: error: {' '.join(str(err).split())}", file=sys.stderr)
        return 2
    # the terminal names the first 10 missing jobs; summary.md keeps the whole list
    first, _, rest = text.partition("\n")
    sys.stdout.write(status.line(limit=10) + "\n" + rest if first == status.line() else text)
    return 1 if args.strict and not status.complete else 0


if __name__ == "__main__":
    sys.exit(main())
