"""The navigation study's own tables (docs/navigation.md), beside ``hybridslam-report``'s paired
ones: totals per estimator, and whether accuracy or consistency predicts navigation.

    python -m testbed.app.report.navigation SWEEP_DIR [SWEEP_DIR ...]

Like the other reports, it says on its first line which of the sweeps' jobs (their
``multirun.yaml``) failed or are missing (:class:`~.runs.JobStatus`), and reads the finished
runs only. The runs must be of **one condition** (``condition_key``: world, robot, sensor,
noise, sim, controller, simulator version; :func:`~.tables.condition_of`): the tables pool the
runs' forests as replicates, and runs of another world or noise would enter the same totals
and correlations, so runs of several conditions are an error naming them (report each sweep
apart). A value the tables read that is not a finite number or null is an error naming the
file and the key.

**Totals** (:func:`totals_table`): per estimator, the runs, the goals reached (truly within the
success radius when claimed) and claimed out of all goals, the runs with a contact and the time
in contact, the replans, what planning adds to a run (``planning / (run - planning)``, mean and
worst run) and the median true distance to a goal when it was claimed.

**Predictors** (:func:`predictor_table`): for every navigation outcome (goal share, collisions,
time in contact, minimum clearance, path length ratio) and every candidate predictor (pose
RMSE, landmark RMSE, median NEES), the Spearman rank correlation over the runs, and the same
*within* each condition (one forest and
noise seed, every estimator driving it): the mean over conditions of Kendall's tau between the
estimators' predictor and their outcome, with a sign test of how many conditions agree. The
within-condition number answers the question on equal terms: on the same forest, does the more
accurate (or the more consistent) estimator get there more safely?

NEES enters as ``|log NEES_med - log chi2_d.median|``: the distance of the run's median NEES
over its steps from the median a consistent estimate has, ``2 ln 2 = 1.386`` for the 2-D
position (``nees_position_median``; ``chi2_3.median = 2.366`` for the pose, the fallback). The
median, not the mean 2, because the run's value is a median; an NEES far below it is as wrong as
one far above.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
from scipy import stats

from hybridslam.errors import HybridSlamError

from .runs import JobStatus, ReportError, Run, job_status, load_runs, not_a_number, require_numbers
from .tables import condition_of

OUTCOMES = ("goal_share", "collision_events", "contact_time_s", "min_clearance_m",
            "path_length_ratio")
PREDICTORS = ("rmse_pose_m", "rmse_landmarks_m", "nees_inconsistency")


# the median of chi-square with d degrees of freedom: a consistent run's median NEES
CONSISTENT_MEDIAN = {"nees_position_median": float(stats.chi2.median(2)),
                     "nees_pose_median": float(stats.chi2.median(3))}
#: every value the tables read: each a finite number or null (``goal_errors_m``: a list of them)
NUMBERS = (*OUTCOMES, "rmse_pose_m", "rmse_landmarks_m", *CONSISTENT_MEDIAN, "goals_total",
           "goals_reached", "goals_declared", "replans", "planning_wall_s", "total_wall_s")


def load_navigation(folders) -> tuple[JobStatus, list[Run]]:
    """The sweeps' job status and their finished runs, checked (module docstring): every value
    the tables read a number, and the runs of one condition; else a ReportError."""
    status = job_status(folders)
    runs = load_runs(folders, status)  # no run at all is a ReportError naming the folder
    require_numbers(runs, NUMBERS)
    for r in runs:
        errors = r.metrics.get("goal_errors_m")
        if errors is not None and (not isinstance(errors, list)
                                   or any(not_a_number(e) for e in errors)):
            raise ReportError(f"'{r.path}': goal_errors_m = {errors!r:.60} is not a list of "
                              "numbers")
    _one_condition(runs)
    return status, runs


def _one_condition(runs) -> None:
    """A ReportError naming the conditions when ``runs`` hold more than one."""
    by_condition = defaultdict(list)
    for r in runs:
        by_condition[condition_of(r.metrics)].append(r)
    if len(by_condition) > 1:
        parts = [f"{cond[:16]} ({rs[0].metrics.get('world')}, {len(rs)} runs, e.g. "
                 f"'{rs[0].path}')" for cond, rs in sorted(by_condition.items())]
        raise ReportError(f"the runs hold {len(by_condition)} conditions (condition_key): "
                          + "; ".join(parts) + ". The navigation tables pool the runs of one "
                          "condition; report each sweep (condition) apart")


def nees_inconsistency(m: dict) -> float:
    """``|log NEES_med - log chi2_d.median|`` of a run's metrics (position NEES, d = 2, else the
    pose's, d = 3); NaN without a positive median NEES."""
    for key, consistent in CONSISTENT_MEDIAN.items():
        nees = m.get(key)
        if nees is not None:
            return abs(math.log(nees) - math.log(consistent)) if nees > 0 else math.nan
    return math.nan


def _value(m: dict, key: str) -> float:
    if key == "nees_inconsistency":
        return nees_inconsistency(m)
    v = m.get(key)
    return math.nan if v is None else float(v)


def _condition(run) -> str:
    """The run's condition (one forest and noise seed, every estimator driving it): its
    overrides without the variant (and filter seed); without overrides, its ``episode_key``
    (the simulation's set-up with the seed; ``condition_key`` leaves the seed out, and would
    pool every forest into one condition)."""
    keep = sorted(o for o in run.overrides
                  if o.split("=", 1)[0].lstrip("+") not in ("variant", "filter_seed"))
    return " ".join(keep) or str(run.metrics.get("episode_key"))


def predictor_table(runs) -> list[dict]:
    """One row per (outcome, predictor) over ``runs`` (:func:`load_navigation`): pooled
    Spearman rho and p, mean within-condition Kendall tau, the conditions where tau > 0 and
    < 0, and the sign test's p."""
    by_condition = defaultdict(list)
    for r in runs:
        by_condition[_condition(r)].append(r.metrics)
    rows = []
    for out in OUTCOMES:
        for pred in PREDICTORS:
            x = np.array([_value(r.metrics, pred) for r in runs])
            y = np.array([_value(r.metrics, out) for r in runs])
            ok = np.isfinite(x) & np.isfinite(y)
            varies = ok.sum() > 2 and np.ptp(x[ok]) > 0 and np.ptp(y[ok]) > 0
            rho, p = stats.spearmanr(x[ok], y[ok]) if varies else (math.nan, math.nan)
            taus = []
            for ms in by_condition.values():
                xs = np.array([_value(m, pred) for m in ms])
                ys = np.array([_value(m, out) for m in ms])
                good = np.isfinite(xs) & np.isfinite(ys)
                if good.sum() > 2 and np.ptp(xs[good]) > 0 and np.ptp(ys[good]) > 0:
                    taus.append(stats.kendalltau(xs[good], ys[good])[0])
            taus = np.array(taus)
            pos, neg = int(np.sum(taus > 0)), int(np.sum(taus < 0))
            sign_p = (stats.binomtest(pos, pos + neg).pvalue if pos + neg else math.nan)
            rows.append({"outcome": out, "predictor": pred, "runs": int(ok.sum()),
                         "spearman_rho": float(rho), "spearman_p": float(p),
                         "conditions": len(taus),
                         "kendall_tau_mean": float(np.mean(taus)) if len(taus) else math.nan,
                         "tau_pos": pos, "tau_neg": neg, "sign_p": float(sign_p)})
    return rows


def totals_table(runs) -> list[dict]:
    """One row per estimator (variant) of ``runs`` (:func:`load_navigation`; module
    docstring)."""
    by_variant = defaultdict(list)
    for r in runs:
        by_variant[r.metrics["variant"]].append(r.metrics)
    rows = []
    for variant, ms in sorted(by_variant.items()):
        adds = [m["planning_wall_s"] / (m["total_wall_s"] - m["planning_wall_s"]) for m in ms
                if m.get("planning_wall_s") is not None and m.get("total_wall_s")]
        errors = [e for m in ms for e in (m.get("goal_errors_m") or []) if e is not None]
        rows.append({
            "variant": variant, "runs": len(ms),
            "goals_total": sum(int(m.get("goals_total") or 0) for m in ms),
            "goals_reached": sum(int(m.get("goals_reached") or 0) for m in ms),
            "goals_declared": sum(int(m.get("goals_declared") or 0) for m in ms),
            "runs_with_contact": sum(1 for m in ms if (m.get("collision_events") or 0) > 0),
            "contact_time_s": sum(float(m.get("contact_time_s") or 0.0) for m in ms),
            "replans": sum(int(m.get("replans") or 0) for m in ms),
            "planning_adds_mean": float(np.mean(adds)) if adds else math.nan,
            "planning_adds_max": float(np.max(adds)) if adds else math.nan,
            "claim_error_median_m": float(np.median(errors)) if errors else math.nan,
        })
    return rows


def totals_markdown(rows) -> str:
    lines = ["| estimator | runs | goals reached / claimed / all | runs with contact | contact "
             "time [s] | replans | planning adds (mean, worst run) | true distance at a claim "
             "(median) [m] |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['variant']} | {r['runs']} | {r['goals_reached']} / "
                     f"{r['goals_declared']} / {r['goals_total']} | {r['runs_with_contact']} | "
                     f"{r['contact_time_s']:.1f} | {r['replans']} | "
                     f"{100 * r['planning_adds_mean']:.1f} %, {100 * r['planning_adds_max']:.1f} % "
                     f"| {r['claim_error_median_m']:.2f} |")
    return "\n".join(lines) + "\n"


#: the figure's panels: (metric, axis label)
PANELS = (("goal_share", "goal share (true, at the claim)"),
          ("min_clearance_m", "minimum true clearance [m]"),
          ("path_length_ratio", "path length / true-map plan"),
          ("rmse_pose_m", "pose RMSE [m]"))


def figure(runs, path: Path) -> Path:
    """Per estimator, each panel's metric (mean with its 95 % Student-t margin over ``runs``,
    :func:`load_navigation`) and the share of runs with a contact as the bar's label: ``path``
    (PNG)."""
    from hybridslam.stats import mean_margin

    from .figures import _plt

    by_variant = defaultdict(list)
    for r in runs:
        by_variant[r.metrics["variant"]].append(r.metrics)
    names = sorted(by_variant)
    plt = _plt()
    fig, axes = plt.subplots(1, len(PANELS), figsize=(3.2 * len(PANELS), 0.45 * len(names) + 1.6),
                             sharey=True)
    y = np.arange(len(names))
    for ax, (metric, label) in zip(axes, PANELS, strict=True):
        stats_ = [mean_margin([_value(m, metric) for m in by_variant[v]
                               if math.isfinite(_value(m, metric))]) for v in names]
        ax.barh(y, [s_[0] for s_ in stats_], xerr=[s_[1] for s_ in stats_], color="#8fb3d9",
                capsize=3)
        ax.set_xlabel(label)
        ax.grid(axis="x", alpha=0.3)
    for i, v in enumerate(names):
        hit = sum(1 for m in by_variant[v] if (m.get("collision_events") or 0) > 0)
        axes[0].annotate(f"contact in {hit}/{len(by_variant[v])}", (0.02, i), va="center",
                         fontsize=7, xycoords=("axes fraction", "data"))
    axes[0].set_yticks(y, names)
    axes[0].invert_yaxis()
    n = min(len(ms) for ms in by_variant.values())
    fig.suptitle(f"navigation on forest draws ({n}+ runs per estimator, mean ± 95 % t margin)",
                 fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def markdown(rows) -> str:
    lines = ["| outcome | predictor | runs | Spearman rho (p) | conditions | mean Kendall tau "
             "within a condition | tau > 0 / < 0 | sign test p |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['outcome']} | {r['predictor']} | {r['runs']} | "
                     f"{r['spearman_rho']:+.2f} ({r['spearman_p']:.2g}) | {r['conditions']} | "
                     f"{r['kendall_tau_mean']:+.2f} | {r['tau_pos']} / {r['tau_neg']} | "
                     f"{r['sign_p']:.2g} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m testbed.app.report.navigation",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("folders", type=Path, nargs="+", metavar="SWEEP_DIR")
    parser.add_argument("--figure", type=Path, metavar="PNG",
                        help="also draw the outcomes per estimator (goal share, clearance, path "
                             "length ratio, pose RMSE) into PNG")
    args = parser.parse_args(argv)
    try:
        status, runs = load_navigation(args.folders)
        sys.stdout.write(status.line(limit=10) + "\n\n## Totals\n\n"
                         + totals_markdown(totals_table(runs))
                         + "\n## Predictors of navigation\n\n" + markdown(predictor_table(runs)))
        if args.figure is not None:
            figure(runs, args.figure)
    except HybridSlamError as err:
        print(f"navigation report: error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
