"""Grouping, pairing and the summary statistics of ``hybridslam-report``.

- **Groups.** Runs are pooled only within one *condition* (``condition_key``: world, robot,
  sensor, noise, sim, controller and simulator version; runs without one, e.g. recorded data,
  by world name, which names the recording; ``dataset.*`` overrides never enter a label). Runs
  of different worlds or noise are never pooled.
- **Labels.** A run's label is its variant plus the job overrides that vary across the runs
  read (a key some runs set and others leave at its default varies), other than ``variant``,
  ``seed``, ``filter_seed`` and the condition's own keys (e.g. ``ga_pso_fastslam
  generations=5``); runs without Hydra overrides add ``@M`` where a variant ran with several
  particle counts.
- **Pairing.** Within a group, runs are paired on ``episode_sha256`` only: two runs saw the
  same data exactly when it agrees. In closed loop (``steer_by: estimate``) the estimator
  makes its own episode, so no two estimators share data; there runs pair on ``episode_key``,
  the config that set the episode up (world, seed, noise, sim, task, planner, ...: everything
  but the estimator), and never with open-loop runs. A label's runs on one episode (its filter
  seeds) are averaged first; their spread is the filter's Monte Carlo error, reported as the pooled
  within-episode standard deviation ``sqrt(mean_e s_e^2)``. The comparison uses the episodes
  the baseline and every paired label share; a label that shares no episode with the baseline
  is reported unpaired.
- **Statistics** (:mod:`hybridslam.stats`): mean of the per-episode values with its 95 %
  Student-t margin, ``(baseline - variant) / baseline * 100`` of the means, two-sided paired
  Wilcoxon p over episodes; NEES mean (of the runs' ``nees_pose_mean``), median (of their
  ``nees_pose_median``) and share of steps in the 95 % chi-square(3) band (from each run's
  ``nees.csv``), ESS, final ancestors and filter time per step (wall, and CPU where the runs
  recorded it) averaged over runs.
"""

from __future__ import annotations

import difflib
import math
import re
from collections import defaultdict
from dataclasses import dataclass, field

import numpy as np

from hybridslam.metrics import nees_band
from hybridslam.stats import mean_margin, paired_wilcoxon, percentage_error

from .runs import JobStatus, ReportError, Run, job_status, load_runs, require_numbers

__all__ = ["DEFAULT_BASELINE", "DEFAULT_METRICS", "Group", "build_groups", "require_metrics",
           "condition_of", "group_runs", "load_groups", "summary_rows", "nees_in_band"]

DEFAULT_METRICS = ("rmse_pose_m", "rmse_landmarks_m", "rmse_pose_aligned_m",
                   "rmse_landmarks_aligned_m", "rmse_pose_ref_m", "rmse_landmarks_ref_m")
_NOT_LABEL = {"variant", "seed", "filter_seed", "+experiment", "experiment", "cache",
              "cache_dir", "plots", "progress"}
_CONDITION = ("world", "robot", "sensor", "noise", "sim", "controller", "dataset")


def _key(override: str) -> tuple[str, str]:
    key, _, value = override.partition("=")
    return key.lstrip("+~"), value


def _is_condition(key: str) -> bool:
    return key.split(".")[0] in _CONDITION or key.startswith("hydra")


def labels(runs: list[Run]) -> list[str]:
    """The label of each run (see the module docstring)."""
    values = defaultdict(set)
    for r in runs:
        for o in r.overrides:
            k, v = _key(o)
            values[k].add(v)
    # a key some runs set and others leave at its default varies too
    for r in runs:
        for k in set(values) - {_key(o)[0] for o in r.overrides}:
            values[k].add(None)
    varying = {k for k, vs in values.items() if len(vs) > 1 and k not in _NOT_LABEL
               and not _is_condition(k)}
    counts = defaultdict(set)
    for r in runs:
        counts[r.metrics["variant"]].add(r.metrics["particles"])
    out = []
    for r in runs:
        label = str(r.metrics["variant"])
        extra = [f"{k.split('.')[-1]}={v}" for k, v in sorted(map(_key, r.overrides))
                 if k in varying]
        if extra:
            label += " " + " ".join(extra)
        elif not r.overrides and len(counts[r.metrics["variant"]]) > 1:
            label += f"@{r.metrics['particles']}"
        out.append(label)
    # one label, runs of several particle counts (a partner recalibrated in its conf file
    # between two sweeps): never averaged together
    per_label = defaultdict(set)
    for label, r in zip(out, runs, strict=True):
        per_label[label].add(r.metrics["particles"])
    return [f"{label}@{r.metrics['particles']}" if len(per_label[label]) > 1 else label
            for label, r in zip(out, runs, strict=True)]


@dataclass
class Group:
    """The runs of one condition: ``runs[label][pairing_id]`` is the list of that label's
    runs on that episode (one per filter seed; :func:`pairing_id`)."""

    name: str
    condition: str | None
    runs: dict = field(default_factory=lambda: defaultdict(dict))
    description: str = ""

    @property
    def order(self) -> list[str]:
        return sorted(self.runs, key=_natural)


def _natural(label: str):
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", label)]


def pairing_id(m: dict) -> str:
    """What pairs two runs (module docstring): the data, or in closed loop the set-up."""
    if m.get("steer_by") == "estimate":
        if not m.get("episode_key"):
            raise ReportError(f"a closed-loop run of {m.get('variant')} (seed {m.get('seed')}) "
                              "has no episode_key to pair on; rerun it")
        return f"closed-loop:{m['episode_key']}"
    return m["episode_sha256"]


def _reference_of(m: dict):
    """What a run's ``*_ref_*`` distances were measured against, or None without them."""
    if m.get("rmse_pose_ref_m") is None:
        return None
    return (m.get("reference_particles"), m.get("reference_seed"), m.get("reference_runs", 1))


def _fingerprint(m: dict):
    """The per-episode identity of the posterior reference a run was scored against, or None
    without one: the reference's own truth error and, for a pooled reference, one reference
    run's Monte Carlo error (``reference_rmse_pose_m``, ``reference_mc_pose_m``). One reference
    gives every run of its episode the same two numbers; another (other code, another cache)
    gives others even where the settings (:func:`_reference_of`) agree."""
    if m.get("rmse_pose_ref_m") is None:
        return None
    fp = (m.get("reference_rmse_pose_m"), m.get("reference_mc_pose_m"))
    return None if fp == (None, None) else fp


def condition_of(m: dict) -> str:
    """What a run's group is (module docstring): its ``condition_key``, else its world."""
    return m.get("condition_key") or f"world:{m.get('world')}"


def _refuse_mixed_reference(run: Run, cond: str, references: dict, fingerprints: dict) -> None:
    """A ReportError when ``run`` was scored against another posterior reference than an
    earlier run of its condition (settings) or of its episode (fingerprint): their distances to
    the reference are not comparable."""
    m = run.metrics
    ref = _reference_of(m)
    if ref is not None:
        first = references.setdefault(cond, (ref, run))
        if first[0] != ref:
            raise ReportError(
                "two runs of one condition measured against different posterior references "
                f"(particles, seed, runs) {first[0]} in '{first[1].path}' and {ref} in "
                f"'{run.path}': their *_ref_* distances are not comparable; report them "
                "apart or rerun one with the other's reference_* settings")
    fp = _fingerprint(m)
    if fp is not None:
        first = fingerprints.setdefault((cond, m["episode_sha256"]), (fp, run))
        if first[0] != fp:
            raise ReportError(
                f"two runs of episode {str(m['episode_sha256'])[:12]} scored against different "
                "posterior references (reference_rmse_pose_m, reference_mc_pose_m) "
                f"{first[0]} in '{first[1].path}' and {fp} in '{run.path}': their *_ref_* "
                "and *_post_* distances are not comparable (another reference run or code); "
                "report them apart or rerun one against the other's reference")


def build_groups(runs: list[Run]) -> list[Group]:
    """Runs by condition, label and episode; two runs of one label, episode and filter seed are
    an error naming both, and so are two runs of one condition whose distances to the posterior
    reference were measured against different references (particles, seed, runs), or two runs
    of one episode whose reference fingerprints differ (:func:`_fingerprint`)."""
    by_condition: dict = {}
    references: dict = {}
    fingerprints: dict = {}
    for run, label in zip(runs, labels(runs), strict=True):
        m = run.metrics
        cond = condition_of(m)
        # a kinematic episode (sim.engine=kinematic) says so in its group's name
        name = str(m.get("world")) + (f" ({m['engine']})" if m.get("engine") else "")
        g = by_condition.setdefault(cond, Group(name, m.get("condition_key")))
        episode_runs = g.runs[label].setdefault(pairing_id(m), [])
        fs = m.get("filter_seed", m["seed"])
        for other in episode_runs:
            if other.metrics.get("filter_seed", other.metrics["seed"]) == fs:
                raise ReportError(f"two runs of {label} on one episode with filter seed {fs}: "
                                  f"'{other.path}' and '{run.path}'")
        episode_runs.append(run)
        _refuse_mixed_reference(run, cond, references, fingerprints)
    groups = sorted(by_condition.values(), key=lambda g: (g.name, str(g.condition)))
    names = defaultdict(int)
    for g in groups:
        names[g.name] += 1
    for g in groups:
        if names[g.name] > 1 or g.condition is None:
            g.name = f"{g.name} [{g.condition[:8] if g.condition else 'no condition key'}]"
        common = None
        for label_runs in g.runs.values():
            for rs in label_runs.values():
                for r in rs:
                    cond = {o for o in r.overrides if _is_condition(_key(o)[0])
                            and not o.startswith("hydra")}
                    common = cond if common is None else common & cond
        g.description = " ".join(sorted(common or [])) or "defaults"
    return groups


def load_groups(folders) -> tuple[JobStatus, list[Group]]:
    """The sweeps' job status and their runs grouped (:func:`build_groups`): what every report
    reads first."""
    status = job_status(folders)
    return status, build_groups(load_runs(folders, status))


def group_runs(g: Group) -> list[Run]:
    """Every run of group ``g``."""
    return [r for label_runs in g.runs.values() for rs in label_runs.values() for r in rs]


def require_metrics(runs: list[Run], metrics) -> None:
    """A ReportError naming the first of ``metrics`` (keys asked for) that no run has, with the
    keys of the runs nearest to it (a mistyped ``--metric`` would otherwise be left out of
    every table, silently), or a run's value of one that is not a number (the file named)."""
    keys = sorted({k for r in runs for k in r.metrics})
    for metric in metrics:
        if not any(metric in r.metrics for r in runs):
            near = difflib.get_close_matches(metric, keys, n=5, cutoff=0.0)
            raise ReportError(f"no run has the metric {metric!r} (keys nearest to it: "
                              f"{', '.join(near)})")
    require_numbers(runs, metrics)


def _value(run: Run, metric: str) -> float:
    v = run.metrics.get(metric)
    return float("nan") if v is None else float(v)


def nees_in_band(run: Run) -> float:
    """Share of the rows of the run's ``nees.csv`` whose pose NEES lies in the single-run 95 %
    chi-square(3) band (NaN without the file; a malformed file is a ReportError naming it,
    :func:`~.runs.read_nees`)."""
    if run.nees is None:
        return float("nan")
    nees = run.nees[1]
    nees = nees[np.isfinite(nees)]
    if not nees.size:
        return float("nan")
    lo, hi = nees_band(3, 1)
    return float(np.mean((nees >= lo) & (nees <= hi)))


def _per_episode(label_runs: dict, episodes, metric: str):
    """(per-episode means, pooled within-episode SD over episodes with >= 2 runs)."""
    means, variances = [], []
    for e in episodes:
        vals = np.array([_value(r, metric) for r in label_runs[e]])
        means.append(float(np.mean(vals)))
        if vals.size > 1:
            variances.append(float(np.var(vals, ddof=1)))
    sd = math.sqrt(np.mean(variances)) if variances else float("nan")
    return np.array(means), sd


def paired_episodes(g: Group, baseline: str) -> tuple[list, list]:
    """(episodes shared by the baseline and every label that shares any with it, the labels
    that share none)."""
    if baseline not in g.runs:  # never add it to the group's labels (g.runs is a defaultdict)
        raise ReportError(f"baseline {baseline!r} is not a label of group {g.name}; its labels: "
                          f"{', '.join(g.order)}")
    base = set(g.runs[baseline])
    unpaired = [lab for lab in g.order if lab != baseline and not base & set(g.runs[lab])]
    common = base
    for lab in g.order:
        if lab not in unpaired:
            common = common & set(g.runs[lab])
    # episodes in seed order, for the runs figure
    first = {e: g.runs[baseline][e][0].metrics["seed"] for e in common}
    return sorted(common, key=lambda e: (first[e], e)), unpaired


#: the baseline when none is asked for, if the group has it
DEFAULT_BASELINE = "fastslam1"


def choose_baseline(g: Group, wanted: str | None = None) -> str:
    """``wanted`` as a label, or the first label of variant ``wanted``; a ReportError naming
    the group's labels when it has neither (a mistyped ``--baseline`` would otherwise compare
    against another label than the one asked for). Without ``wanted``: :data:`DEFAULT_BASELINE`
    the same way, else the group's first label."""
    for name in ([wanted] if wanted is not None else [DEFAULT_BASELINE]):
        if name in g.runs:
            return name
        of_variant = [lab for lab in g.order if lab.split(" ")[0].split("@")[0] == name]
        if of_variant:
            return of_variant[0]
    if wanted is not None:
        raise ReportError(f"baseline {wanted!r} is neither a label nor a variant of group "
                          f"{g.name}; its labels: {', '.join(g.order)}")
    return g.order[0]


def summary_rows(g: Group, baseline: str, metrics=DEFAULT_METRICS) -> list[dict]:
    """One row per label and metric (see the module docstring); metrics no run of the group
    has are left out."""
    episodes, unpaired = paired_episodes(g, baseline)
    present = [m for m in metrics if any(r.metrics.get(m) is not None for lr in g.runs.values()
                                         for rs in lr.values() for r in rs)]
    rows = []
    for label in g.order:
        paired = label not in unpaired
        eps = episodes if paired else sorted(g.runs[label])
        all_runs = [r for e in eps for r in g.runs[label][e]]
        band = [nees_in_band(r) for r in all_runs]
        common = {
            "group": g.name, "condition_key": g.condition, "variant": label,
            "baseline": baseline, "paired": paired, "n_episodes": len(eps),
            "n_runs": len(all_runs),
            "nees_mean": _nanmean([_value(r, "nees_pose_mean") for r in all_runs]),
            "nees_median": _nanmedian([_value(r, "nees_pose_median") for r in all_runs]),
            "nees_in_band": _nanmean(band),
            "neff_mean": _nanmean([_value(r, "neff_mean") for r in all_runs]),
            "ancestors_final": _nanmean([_value(r, "ancestors_final") for r in all_runs]),
            "us_per_step": _nanmean([_value(r, "filter_us_per_step") for r in all_runs]),
            "cpu_us_per_step": _nanmean([_value(r, "filter_cpu_us_per_step")
                                         for r in all_runs]),
        }
        for metric in present:
            row = dict(common, metric=metric, mean=float("nan"), margin=float("nan"),
                       percent_vs_baseline=float("nan"), wilcoxon_p=float("nan"),
                       filter_seed_sd=float("nan"))
            if eps:
                values, sd = _per_episode(g.runs[label], eps, metric)
                if np.all(np.isfinite(values)):
                    row["mean"], row["margin"] = mean_margin(values)
                    row["filter_seed_sd"] = sd
                    if paired:
                        base, _ = _per_episode(g.runs[baseline], eps, metric)
                        if np.all(np.isfinite(base)):
                            row["percent_vs_baseline"] = (
                                0.0 if label == baseline
                                else percentage_error(float(np.mean(base)), row["mean"]))
                            if label != baseline:
                                row["wilcoxon_p"] = paired_wilcoxon(base, values)
            rows.append(row)
    return rows


def _nanmean(x) -> float:
    a = np.asarray(x, dtype=float)
    return float(np.nanmean(a)) if np.any(np.isfinite(a)) else float("nan")


def _nanmedian(x) -> float:
    a = np.asarray(x, dtype=float)
    return float(np.nanmedian(a)) if np.any(np.isfinite(a)) else float("nan")


def episode_values(g: Group, label: str, episodes, metric: str) -> np.ndarray:
    """(E,) the label's per-episode means of ``metric`` (for the figures)."""
    return _per_episode(g.runs[label], episodes, metric)[0]
