"""Pool a rerun of some variants with an older study's other runs, for the reports.

The reports never pool runs of different ``condition_key``s, and the key holds the
simulator's code digest (``SIM_VERSION``): after an edit of ``testbed/sim`` a rerun of one
variant lands in a group of its own even where its episodes are the old ones, bit for bit.
This copies the runs' files a report reads (``metrics.json``, ``nees.csv``,
``run_status.json``, ``.hydra/overrides.yaml``) into ``--out``: every old run but those of the
``--replace`` variants, and every new run with the old condition key, **after checking** that
each new run's episode (``episode_sha256``) is the old one of its seed and, where the runs
carry a pooled reference, that its own error (``reference_mc_pose_m``) is the old pool's to
the bit. Before any copy, every sweep's jobs are checked against its ``multirun.yaml``
(:func:`testbed.app.report.runs.job_status`, as the reports do): a failed or missing job of a
``--new`` sweep, or of an ``--old`` one other than a ``--replace`` variant's, would change a
pooled mean without a word. Each sweep's ``multirun.yaml`` is copied beside its runs (an old
sweep's without the replaced variants), so that the report on ``--out`` checks the pooled jobs
too instead of saying UNCHECKED; where a sweep has none, none is copied and the pooled report
says UNCHECKED. A failed check is an error and writes nothing usable::

    python benchmarks/pool_sweeps.py --old OLD_SWEEP ... --new NEW_SWEEP ... \
        --replace ga_pso_fastslam_rm [--add fastslam1 ...] --out pooled/

(``--add``: new runs that join a variant's old ones, e.g. more filter seeds, instead of
replacing them; the pooled runs must make a report, so a run the report would take for a
repeat of a pooled one is refused.)
    python -m testbed.app.report.posterior pooled/

(The canonical regeneration stays the whole study rerun at one commit.)
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

from testbed.app.report.runs import JobStatus, ReportError, job_status

FILES = ("nees.csv", "run_status.json")


def _variant(overrides) -> str | None:
    """The ``variant=`` value of a job's overrides."""
    for o in overrides:
        key, _, value = o.partition("=")
        if key.lstrip("+~") == "variant":
            return value
    return None


def _check_jobs(sweep: Path, replace=frozenset()) -> bool:
    """SystemExit naming the sweep's failed or missing jobs (those of the ``replace`` variants
    aside: their runs are not pooled); whether its ``multirun.yaml`` listed the jobs (False:
    unchecked)."""
    try:
        status = job_status([sweep])
    except ReportError as err:
        raise SystemExit(f"pool_sweeps: {err}") from err
    kept = JobStatus(expected=status.expected,
                     failed=[j for j in status.failed if _variant(j[2]) not in replace],
                     missing=[j for j in status.missing if _variant(j[2]) not in replace])
    if kept.failed or kept.missing:
        raise SystemExit(f"pool_sweeps: '{sweep}': {kept.line(limit=5)}; pool complete sweeps "
                         "only (finish the jobs first, e.g. rerun it with resume=true)")
    return not status.unchecked


def _without(override: str, replace) -> str | None:
    """``override`` with the ``replace`` variants taken out where it sets ``variant`` (another
    key's unchanged); ``""`` where no variant is left, None where its values are not a plain
    list of names (a range, a glob) and cannot be filtered."""
    key, _, _ = override.partition("=")
    if key.lstrip("+~") != "variant":
        return override
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.core.override_parser.types import ChoiceSweep

    value = OverridesParser.create().parse_override(override).value()
    names = value.list if isinstance(value, ChoiceSweep) else [value]
    if not all(isinstance(n, str) for n in names):
        return None
    kept = [n for n in names if n not in replace]
    return f"{key}={','.join(kept)}" if kept else ""


def _pooled_multirun(src: Path, dest: Path, replace=frozenset()) -> bool:
    """Write the sweep's ``multirun.yaml`` ``src`` to ``dest`` with the ``replace`` variants
    taken out of its variant sweep, so that it lists the jobs pooled from it and no more (the
    reports match jobs to folders by their overrides); False, nothing written, where it cannot
    be filtered (:func:`_without`)."""
    from omegaconf import OmegaConf

    cfg = OmegaConf.load(src)
    params = OmegaConf.select(cfg, "hydra.sweeper.params") or {}
    task = list(OmegaConf.select(cfg, "hydra.overrides.task") or [])
    new_params = {k: _without(f"{k}={v}", replace) for k, v in params.items()}
    new_task = [_without(str(o), replace) for o in task]
    if None in new_params.values() or None in new_task:
        return False
    if "" in new_params.values() or "" in new_task:  # no job left: nothing pooled from it
        return True
    for k, o in new_params.items():
        cfg.hydra.sweeper.params[k] = o.partition("=")[2]
    if task:
        cfg.hydra.overrides.task = new_task
    dest.parent.mkdir(parents=True, exist_ok=True)
    OmegaConf.save(cfg, dest)
    return True


def _copy(job: Path, dest: Path, condition: str | None = None) -> dict:
    dest.mkdir(parents=True)
    m = json.loads((job / "metrics.json").read_text())
    if condition is not None:
        m["condition_key"] = condition
    (dest / "metrics.json").write_text(json.dumps(m))
    for name in FILES:
        if (job / name).is_file():
            shutil.copy(job / name, dest / name)
    if (job / ".hydra" / "overrides.yaml").is_file():
        (dest / ".hydra").mkdir()
        shutil.copy(job / ".hydra" / "overrides.yaml", dest / ".hydra" / "overrides.yaml")
    return m


def pool(old, new, replace, out: Path, add=frozenset()) -> str:
    """Copy as the module docstring says; returns a one-line summary. ``add``: variants whose
    new runs join the old runs of the variant instead of replacing them (more filter seeds or
    particle counts); the pooled runs must then make a report (:func:`_refuse_unreportable`:
    a new run the report would take for a repeat of a pooled one is refused)."""
    if out.exists():
        raise SystemExit(f"pool_sweeps: '{out}' exists; give a new --out")
    # every job checked before anything is copied
    listed = [_check_jobs(Path(sweep), replace) for sweep in old]
    listed += [_check_jobs(Path(sweep)) for sweep in new]
    if set(replace) & set(add):
        raise SystemExit(f"pool_sweeps: {sorted(set(replace) & set(add))} both replaced and "
                         "added")
    episodes, own_error, conditions, n_old = {}, {}, set(), 0
    for sweep in map(Path, old):
        for mj in sorted(sweep.glob("*/metrics.json")):
            m = json.loads(mj.read_text())
            episodes[m["seed"]] = m["episode_sha256"]
            own_error[m["seed"]] = m.get("reference_mc_pose_m")
            conditions.add(m["condition_key"])
            if m["variant"] in replace:
                continue
            _copy(mj.parent, out / sweep.name / mj.parent.name)
            n_old += 1
    if len(conditions) != 1:
        shutil.rmtree(out, ignore_errors=True)
        raise SystemExit(f"pool_sweeps: the old runs hold {len(conditions)} conditions; "
                         "pool one at a time")
    condition = conditions.pop()
    n_new = 0
    for sweep in map(Path, new):
        for mj in sorted(sweep.glob("*/metrics.json")):
            m = json.loads(mj.read_text())
            why = None
            if m["variant"] not in replace | set(add):
                why = f"variant {m['variant']} is neither a --replace nor an --add variant"
            elif episodes.get(m["seed"]) != m["episode_sha256"]:
                why = f"seed {m['seed']}: its episode is not the old one"
            elif m.get("reference_mc_pose_m") != own_error.get(m["seed"]):
                why = f"seed {m['seed']}: its reference pool is not the old one"
            if why:
                shutil.rmtree(out, ignore_errors=True)
                raise SystemExit(f"pool_sweeps: {mj}: {why}")
            _copy(mj.parent, out / f"new-{sweep.name}" / mj.parent.name, condition)
            n_new += 1
    _refuse_unreportable(out)
    jobs = _copy_multiruns(old, new, replace, out) if all(listed) else (
        "jobs unchecked: a sweep has no multirun.yaml")
    return (f"pooled {n_old} old and {n_new} new runs into {out} (condition {condition[:16]}; "
            f"every new episode and reference pool is the old one; {jobs})")


def _refuse_unreportable(out: Path) -> None:
    """SystemExit, ``out`` removed, where the report refuses the pooled runs: the report's own
    grouping (labels from the overrides a sweep varies) decides what is a repeat, e.g. an
    added run of a label, episode and filter seed the pool holds already."""
    from testbed.app.report.runs import ReportError, load_runs
    from testbed.app.report.tables import build_groups

    try:
        build_groups(load_runs([out]))
    except ReportError as err:
        shutil.rmtree(out, ignore_errors=True)
        raise SystemExit(f"pool_sweeps: the pooled runs make no report: {err}") from err


def _copy_multiruns(old, new, replace, out: Path) -> str:
    """Each sweep's ``multirun.yaml`` beside its pooled runs (an old sweep's without the
    replaced variants), checked by listing the pooled jobs again; what the pooled report's
    first line will say. Where one cannot be filtered or the check fails, none is kept."""
    written = []
    for sweep, dest, drop in [(Path(s), out / Path(s).name, replace) for s in old] + [
            (Path(s), out / f"new-{Path(s).name}", frozenset()) for s in new]:
        sweeps = sorted(sweep.rglob("multirun.yaml"))
        if len(sweeps) != 1 or sweeps[0].parent != sweep:
            written.append(None)  # nested sweeps: their folders are not copied as they are
            break
        target = dest / "multirun.yaml"
        written.append(target if _pooled_multirun(sweeps[0], target, drop) else None)
    status = job_status([out]) if all(written) else None
    if status is None or not status.complete:
        for target in filter(None, written):
            target.unlink(missing_ok=True)
        return ("jobs unchecked: the sweeps' multirun.yaml could not be carried over"
                + (f" ({status.line(limit=3)})" if status is not None else ""))
    return f"all {status.expected} pooled jobs listed by the sweeps' multirun.yaml"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--old", nargs="+", required=True, metavar="SWEEP_DIR")
    parser.add_argument("--new", nargs="+", required=True, metavar="SWEEP_DIR")
    parser.add_argument("--replace", nargs="+", default=[], metavar="VARIANT",
                        help="variants whose old runs the new ones replace")
    parser.add_argument("--add", nargs="+", default=[], metavar="VARIANT",
                        help="variants whose new runs join their old ones (other filter "
                        "seeds or particle counts)")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    if not args.replace and not args.add:
        parser.error("give --replace or --add (or both)")
    print(pool(args.old, args.new, set(args.replace), args.out, set(args.add)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
