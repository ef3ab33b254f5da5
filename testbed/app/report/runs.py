"""Reading a sweep: every run's ``metrics.json`` and which of the sweep's jobs are missing.

A run is one folder with a ``metrics.json`` (a JSON object with at least ``variant``, ``seed``,
``particles`` and ``episode_sha256``); a Hydra job folder also holds ``.hydra/overrides.yaml``,
the job's own overrides, from which the run's label is made. A sweep folder holds
``multirun.yaml``; from its ``hydra.sweeper.params`` and ``hydra.overrides.task`` the jobs the
sweep launched are listed again, exactly as Hydra's basic sweeper lists them
(:meth:`BasicSweeper.split_arguments`), and each is matched with the job folder that has the
same overrides: *done* (it has ``metrics.json`` and its ``run_status.json``, if any, says it
finished), *failed* (its folder exists without them: the job raised, was killed or is still
running, said ``running`` when its process is alive on this host; a job that raised after
writing its metrics, while writing its plots, is failed too) or *missing* (no folder: never
started). Only finished runs enter a mean.
"""

from __future__ import annotations

import csv
import json
import math
import os
import socket
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from hybridslam.errors import HybridSlamError

from ..rundir import FINISHED, is_run_control, read_status

__all__ = ["JobStatus", "ReportError", "Run", "require_numbers", "job_status", "load_runs",
           "not_a_number", "read_nees"]

REQUIRED = ("variant", "seed", "particles", "episode_sha256")
#: metrics the report reads; each must be a finite number or null
NUMERIC = ("rmse_pose_m", "rmse_landmarks_m", "rmse_pose_aligned_m", "rmse_landmarks_aligned_m",
           "rmse_pose_ref_m", "rmse_landmarks_ref_m", "reference_rmse_pose_m",
           "msd_pose_post_m2", "msd_landmarks_post_m2", "rmse_pose_post_m",
           "rmse_landmarks_post_m", "reference_mc_pose_m", "reference_mc_landmarks_m",
           "nees_pose_mean", "nees_pose_median", "neff_mean", "ancestors_final",
           "filter_us_per_step", "filter_cpu_us_per_step", "particles", "seed", "filter_seed")


class ReportError(HybridSlamError):
    """A sweep folder holds no usable runs, or a metrics file is malformed."""


@dataclass
class Run:
    """One run: its folder, metrics and (for a Hydra job) its overrides."""

    path: Path
    metrics: dict
    overrides: list = field(default_factory=list)

    @property
    def folder(self) -> Path:
        return self.path.parent

    @property
    def sweep(self) -> Path:
        """The folder of the sweep that made the run: its job folder's parent (Hydra's sweep
        folder, or benchmarks/pool_sweeps.py's copy of one). CPU times compare within one
        sweep only: a shared machine's speed drifts between two."""
        return self.folder.parent

    @cached_property
    def nees(self) -> tuple[np.ndarray, np.ndarray] | None:
        """``(t, nees_pose)`` of the run's ``nees.csv`` (:func:`read_nees`), read once: the
        report reads every run's file before it writes anything."""
        return read_nees(self.folder / "nees.csv")


def not_a_number(v) -> bool:
    """Whether ``v`` is neither null nor a finite number (a string, a bool, a list, NaN, inf):
    what no metric the reports read may be (metrics.json writes NaN and inf as null)."""
    if v is None:
        return False
    return isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)


def _shown(v) -> str:
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


def require_numbers(runs, keys) -> None:
    """A ReportError naming the file, the key and the value where a run's value of one of
    ``keys`` is not a finite number or null (:func:`not_a_number`): a metric a report reads
    beyond :data:`NUMERIC` (``--metric`` keys, the navigation outcomes)."""
    for run in runs:
        for key in keys:
            v = run.metrics.get(key)
            if not_a_number(v):
                raise ReportError(f"'{run.path}': metric {key} = {_shown(v)} is not a number")


def read_nees(path: Path) -> tuple[np.ndarray, np.ndarray] | None:
    """``(t, nees_pose)`` of a ``nees.csv`` (:func:`testbed.app.evidence.write_nees_csv`: a
    header with ``t`` and ``nees_pose``, then rows of numbers, an empty cell a step without a
    value, NaN); None without the file or without rows. An empty file, a header without those
    columns, or a row of another length or with a cell that is not a number is a ReportError
    naming the file (and the line)."""
    if not path.is_file():
        return None
    try:
        with path.open(newline="") as fh:
            lines = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise ReportError(f"'{path}' is not a readable CSV file: {err}") from err
    if not lines:
        raise ReportError(f"'{path}' is empty: no header (step,t,nees_pose,...); rerun the "
                          "run or delete the file")
    header = [h.strip() for h in lines[0]]
    lacking = [c for c in ("t", "nees_pose") if c not in header]
    if lacking:
        raise ReportError(f"'{path}': the header {','.join(header)} lacks the column(s) "
                          + ", ".join(lacking))
    cols = [header.index("t"), header.index("nees_pose")]
    values = []
    for number, row in enumerate(lines[1:], start=2):
        if len(row) != len(header):
            raise ReportError(f"'{path}', line {number}: {len(row)} cells, the header has "
                              f"{len(header)}")
        try:
            values.append([float(row[c]) if row[c].strip() else math.nan for c in cols])
        except ValueError as err:
            raise ReportError(f"'{path}', line {number}: a cell is not a number ({err})"
                              ) from err
    if not values:
        return None
    table = np.array(values, dtype=float)
    return table[:, 0], table[:, 1]


def _metrics_of(path: Path, m) -> dict:
    """``m``, a metrics.json's content, if it is an object with the keys and numbers the report
    reads; else a ReportError naming the file."""
    if not isinstance(m, dict):
        raise ReportError(f"'{path}' holds a JSON {type(m).__name__}, not an object of metrics")
    missing = [k for k in REQUIRED if k not in m]
    if missing:
        raise ReportError(f"'{path}' lacks the key(s) {', '.join(missing)}"
                          + (" (made before runs recorded their episode; rerun it)"
                             if "episode_sha256" in missing else ""))
    if not isinstance(m["variant"], str):
        raise ReportError(f"'{path}': variant = {_shown(m['variant'])} is not a string")
    # what runs are paired and grouped on: a null here paired every such run with every other
    if not isinstance(m["episode_sha256"], str) or not m["episode_sha256"]:
        raise ReportError(f"'{path}': episode_sha256 = {_shown(m['episode_sha256'])} is not a "
                          "non-empty string (the episode's digest)")
    if isinstance(m["seed"], bool) or not isinstance(m["seed"], int):
        raise ReportError(f"'{path}': seed = {_shown(m['seed'])} is not a whole number")
    for key in NUMERIC:
        if not_a_number(m.get(key)):
            raise ReportError(f"'{path}': metric {key} = {_shown(m.get(key))} is not a number")
    return m


def _overrides(folder: Path) -> list:
    path = folder / ".hydra" / "overrides.yaml"
    if not path.is_file():
        return []
    import yaml

    try:
        out = yaml.safe_load(path.read_text()) or []
    except (OSError, yaml.YAMLError) as err:
        raise ReportError(f"'{path}' is not readable YAML: {err}") from err
    return [str(o) for o in out]


def _job_id(overrides) -> tuple:
    """A job's overrides as a key that a resume (``resume=true``, ``progress=...``) keeps."""
    return tuple(sorted(o for o in overrides if not is_run_control(o)))


def _job_overrides(folder: Path) -> list:
    """The overrides of the job whose run the folder holds: its marker's where it records them
    (Hydra rewrites ``.hydra/`` for a job that a resume then refuses to run there), else
    ``.hydra/overrides.yaml``."""
    recorded = (read_status(folder) or {}).get("overrides")
    if isinstance(recorded, list):
        return [str(o) for o in recorded]
    return _overrides(folder)


def _unfinished(job: Path) -> str | None:
    """The status of ``job``'s ``run_status.json`` when it says the job did not finish
    (``running``, ``failed``, ``interrupted``: its ``metrics.json``, written before the plots,
    may be there all the same), else None (finished, or an older run without a marker)."""
    st = (read_status(job) or {}).get("status", "complete")
    return None if st in FINISHED else str(st)


def load_runs(folders, status: JobStatus | None = None) -> list[Run]:
    """Every ``metrics.json`` below each of ``folders``, checked (see the module docstring),
    whose ``status`` is ``complete`` (or unset: older runs); the others are recorded in
    ``status.incomplete`` and left out, as are the runs whose marker says they did not finish
    (:func:`job_status` lists those among the failed jobs)."""
    runs = []
    for folder in folders:
        folder = Path(folder)
        if not folder.is_dir():
            raise ReportError(f"'{folder}' is not a directory")
        for path in sorted(folder.rglob("metrics.json")):
            try:
                m = json.loads(path.read_text())
            except (OSError, json.JSONDecodeError) as err:
                raise ReportError(f"'{path}' is not readable JSON: {err}") from err
            m = _metrics_of(path, m)
            ended = _unfinished(path.parent)
            if ended is not None:
                if status is not None and path.parent.resolve() not in {
                        (sweep / str(n)).resolve() for sweep, n, _ in status.failed}:
                    status.incomplete.append((path, ended, ["its run_status.json says so"]))
                continue
            if m.get("status", "complete") != "complete":
                if status is not None:
                    status.incomplete.append((path, m["status"],
                                              list(m.get("incomplete_reasons") or [])))
                continue
            # the marker's overrides (a refused resume has rewritten .hydra/ by then), without
            # the run-control ones (resume=true, progress=...): they change no number
            kept = [o for o in _job_overrides(path.parent) if not is_run_control(o)]
            runs.append(Run(path, m, kept))
    if not runs:
        # a sweep whose every job failed or never ran: say which, not only that nothing is here
        jobs = (f"; {status.line(limit=5)}" if status is not None and status.expected
                and not status.complete else "")
        raise ReportError("no finished run (metrics.json) below "
                          + ", ".join(f"'{f}'" for f in folders)
                          + (jobs or ": is it a hybridslam-run output?"))
    return runs


@dataclass
class JobStatus:
    """The jobs of the sweeps found: ``expected`` jobs, and the failed and missing ones as
    ``(sweep folder, job number, overrides)``; ``unchecked`` lists folders without a
    ``multirun.yaml``."""

    expected: int = 0
    failed: list = field(default_factory=list)
    missing: list = field(default_factory=list)
    unchecked: list = field(default_factory=list)
    # runs with metrics whose status is not "complete" (timed out, in contact): (path, status,
    # reasons); they are left out of every mean
    incomplete: list = field(default_factory=list)

    @property
    def complete(self) -> bool:
        return not self.failed and not self.missing and not self.incomplete

    def line(self, limit: int | None = None) -> str:
        """The report's first line; with ``limit``, at most that many jobs are named (the
        count stays whole)."""
        if not self.expected and self.unchecked:
            return ("jobs: UNCHECKED: no multirun.yaml in " + ", ".join(map(str, self.unchecked))
                    + "; missing or failed jobs cannot be listed" + self._incomplete_text())
        bad = len(self.failed) + len(self.missing)
        if not bad:
            text = f"jobs: all {self.expected} jobs of the sweep(s) done"
        else:
            items = [f"#{n} {_ended(sweep / str(n))} ({' '.join(o)})"
                     for sweep, n, o in self.failed]
            items += [f"#{n} missing ({' '.join(o)})" for _, n, o in self.missing]
            if limit is not None and len(items) > limit:
                more = len(items) - limit
                items = items[:limit] + [f"... and {more} more (hybridslam-report's "
                                         "summary.md names them all)"]
            text = (f"jobs: INCOMPLETE: {bad} of {self.expected} jobs failed or missing: "
                    + "; ".join(items))
        if self.unchecked:
            text += " (unchecked, no multirun.yaml: " + ", ".join(map(str, self.unchecked)) + ")"
        return text + self._incomplete_text()

    def _incomplete_text(self) -> str:
        if not self.incomplete:
            return ""
        return (f"; {len(self.incomplete)} run(s) left out of the means as not complete: "
                + "; ".join(f"{path.parent} {st} ({', '.join(why)})"
                            for path, st, why in self.incomplete))


def _ended(job: Path) -> str:
    """How a job without metrics ended, from its ``run_status.json`` (testbed.app.rundir):
    ``interrupted`` (SIGINT/SIGTERM), ``running`` (marked running by a process of this host
    that is alive: the sweep is under way), ``killed`` (marked running, its process gone), else
    ``failed``."""
    try:
        marker = json.loads((job / "run_status.json").read_text())
        st = marker.get("status")
    except (OSError, ValueError, AttributeError):
        return "failed"
    if st == "running":
        return "running" if _alive(marker) else "killed"
    return "interrupted" if st == "interrupted" else "failed"


def _alive(marker: dict) -> bool:
    pid = marker.get("pid")
    if not isinstance(pid, int) or marker.get("host") != socket.gethostname():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:          # alive, another user's
        return True
    return True


def _expected_jobs(multirun: Path) -> list[list[str]]:
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from omegaconf import OmegaConf

    try:
        cfg = OmegaConf.load(multirun)
        params = OmegaConf.select(cfg, "hydra.sweeper.params") or {}
        task = list(OmegaConf.select(cfg, "hydra.overrides.task") or [])
        strings = [f"{k}={v}" for k, v in params.items()] + [str(t) for t in task]
        parsed = OverridesParser.create().parse_overrides(strings)
        return [list(job) for batch in BasicSweeper.split_arguments(parsed, None)
                for job in batch]
    except Exception as err:  # a corrupt file, an override the parser rejects
        raise ReportError(f"'{multirun}': cannot list the sweep's jobs: {err}") from err


def job_status(folders) -> JobStatus:
    """Match the jobs of every ``multirun.yaml`` below ``folders`` with their job folders."""
    status = JobStatus()
    for folder in map(Path, folders):
        sweeps = sorted(folder.rglob("multirun.yaml"))
        if not sweeps:
            status.unchecked.append(folder)
        for multirun in sweeps:
            sweep = multirun.parent
            found = {}
            for overrides_file in sweep.rglob(".hydra/overrides.yaml"):
                job = overrides_file.parent.parent
                found[_job_id(_job_overrides(job))] = job
            for num, job in enumerate(_expected_jobs(multirun)):
                status.expected += 1
                where = found.get(_job_id(job))
                if where is None:
                    status.missing.append((sweep, num, job))
                elif not (where / "metrics.json").is_file() or _unfinished(where):
                    status.failed.append((sweep, num, job))
    return status
