"""What a sweep folder holds: the jobs Hydra was asked for, which finished, which did not.

``hybridslam-report`` (:mod:`testbed.app.report`) calls this module first, so that a partial,
failed or killed sweep is said before any table:

* :func:`sweep_jobs` expands the sweep recorded in ``multirun.yaml`` (its task overrides and
  ``hydra.sweeper.params``, with Hydra's own basic-sweeper expansion, so job numbers are
  Hydra's) and reads each job folder's ``run_status.json`` (:mod:`testbed.app.rundir`):
  ``complete``, ``incomplete`` (finished, but a timeout or contact; left out of the means),
  ``interrupted``, ``failed``, ``running`` (killed without a chance to say so) or ``missing``;
* :func:`problem_lines` says which jobs are not complete, by number and overrides;
* :func:`validate_metrics` makes a ``metrics.json`` that is not a JSON object, or a metric that
  is not a number, a named error (:class:`MetricsError`);
* :func:`usable` leaves out runs whose status is not ``complete``;
* :func:`by_condition` splits runs by world and simulated noise, which are never pooled.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from hybridslam.errors import HybridSlamError

from .rundir import read_status

__all__ = ["Job", "MetricsError", "by_condition", "problem_lines", "sweep_jobs", "usable",
           "validate_metrics"]

SWEEP_FILE = "multirun.yaml"


class MetricsError(HybridSlamError):
    """A ``metrics.json`` is not a JSON object, or a metric the report reads is not a number."""


@dataclass(frozen=True)
class Job:
    """One job of a sweep: Hydra's number, its overrides, its folder and its status."""

    num: int
    overrides: tuple
    folder: Path
    status: str

    @property
    def ok(self) -> bool:
        return self.status == "complete"


def _expand(task: list[str], params: dict | None) -> list[list[str]]:
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    args = [f"{k}={v}" for k, v in (params or {}).items()] + list(task)
    parsed = OverridesParser.create().parse_overrides(args)
    return [job for batch in BasicSweeper.split_arguments(parsed, None) for job in batch]


def sweep_jobs(folder: str | Path) -> list[Job] | None:
    """The jobs of the sweep in ``folder`` (None when it holds no ``multirun.yaml``)."""
    import yaml

    folder = Path(folder)
    path = folder / SWEEP_FILE
    if not path.is_file():
        return None
    try:
        cfg = yaml.safe_load(path.read_text())
        hydra = cfg["hydra"]
        task = list(hydra["overrides"]["task"])
        params = (hydra.get("sweeper") or {}).get("params")
        subdir = str((hydra.get("sweep") or {}).get("subdir", "${hydra.job.num}"))
    except (OSError, ValueError, yaml.YAMLError, KeyError, TypeError) as err:
        raise MetricsError(f"'{path}' is not a Hydra multirun record: {err}") from err
    jobs = []
    for num, overrides in enumerate(_expand(task, params)):
        # the usual subdir is the job number; another pattern cannot be resolved here
        sub = folder / (str(num) if subdir == "${hydra.job.num}" else subdir)
        marker = read_status(sub)
        if marker is not None:
            status = str(marker.get("status"))
        elif (sub / "metrics.json").is_file():
            status = "complete"  # written before run_status.json existed
        else:
            status = "missing"
        jobs.append(Job(num, tuple(overrides), sub, status))
    return jobs


def problem_lines(jobs: list[Job] | None) -> list[str]:
    """One line per job that is not complete, after a headline; empty for a whole sweep."""
    if not jobs:
        return []
    bad = [j for j in jobs if not j.ok]
    if not bad:
        return []
    counts: dict[str, int] = {}
    for j in bad:
        counts[j.status] = counts.get(j.status, 0) + 1
    head = (f"sweep incomplete: {len(bad)} of {len(jobs)} jobs not complete ("
            + ", ".join(f"{n} {s}" for s, n in sorted(counts.items())) + ")")
    return [head] + [f"  job {j.num} {j.status}: {' '.join(j.overrides)}" for j in bad]


def validate_metrics(path, data, metrics=()) -> dict:
    """``data`` (a parsed ``metrics.json``) if it is an object whose ``metrics`` are numbers
    or null; else :class:`MetricsError` naming the file and the key."""
    if not isinstance(data, dict):
        raise MetricsError(f"'{path}' must hold a JSON object, got a JSON "
                           f"{type(data).__name__}")
    for key in metrics:
        v = data.get(key)
        if v is None:
            continue
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise MetricsError(f"'{path}': metric '{key}' must be a number or null, got {v!r}")
    return data


def usable(runs: list[dict]) -> tuple[list[dict], list[dict]]:
    """``(complete runs, the others)``: a run whose ``status`` is set and not ``complete``
    (an incomplete or an unfinished run) is left out of every mean."""
    keep, left = [], []
    for m in runs:
        (keep if m.get("status", "complete") == "complete" else left).append(m)
    return keep, left


def condition(m: dict) -> str:
    """The label of what a run was measured under: its world and simulated noise."""
    noise = m.get("sim_noise")
    label = str(m.get("world"))
    if noise:
        label += " noise " + json.dumps(noise, sort_keys=True)
    return label


def by_condition(runs: list[dict]) -> dict[str, list[dict]]:
    """Runs split by :func:`condition`: different worlds or noise are separate groups."""
    out: dict[str, list[dict]] = {}
    for m in runs:
        out.setdefault(condition(m), []).append(m)
    return out
