"""Pool a rerun of some variants with an older study's other runs, for the reports.

The reports never pool runs of different ``condition_key``s, and the key holds the
simulator's code digest (``SIM_VERSION``): after an edit of ``testbed/sim`` a rerun of one
variant lands in a group of its own even where its episodes are the old ones, bit for bit.
This copies the runs' files a report reads (``metrics.json``, ``nees.csv``,
``run_status.json``, ``.hydra/overrides.yaml``) into ``--out``: every old run but those of the
``--replace`` variants, and every new run with the old condition key, **after checking** that
each new run's episode (``episode_sha256``) is the old one of its seed and, where the runs
carry a pooled reference, that its own error (``reference_mc_pose_m``) is the old pool's to
the bit. A failed check is an error and writes nothing usable::

    python benchmarks/pool_sweeps.py --old OLD_SWEEP ... --new NEW_SWEEP ... \
        --replace ga_pso_fastslam_rm --out pooled/
    python -m testbed.app.report.posterior pooled/

(The canonical regeneration stays the whole study rerun at one commit.)
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

FILES = ("nees.csv", "run_status.json")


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


def pool(old, new, replace, out: Path) -> str:
    """Copy as the module docstring says; returns a one-line summary."""
    if out.exists():
        raise SystemExit(f"pool_sweeps: '{out}' exists; give a new --out")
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
            if m["variant"] not in replace:
                why = f"variant {m['variant']} is not a --replace variant"
            elif episodes.get(m["seed"]) != m["episode_sha256"]:
                why = f"seed {m['seed']}: its episode is not the old one"
            elif m.get("reference_mc_pose_m") != own_error.get(m["seed"]):
                why = f"seed {m['seed']}: its reference pool is not the old one"
            if why:
                shutil.rmtree(out, ignore_errors=True)
                raise SystemExit(f"pool_sweeps: {mj}: {why}")
            _copy(mj.parent, out / f"new-{sweep.name}" / mj.parent.name, condition)
            n_new += 1
    return (f"pooled {n_old} old and {n_new} new runs into {out} (condition {condition[:16]}; "
            "every new episode and reference pool is the old one)")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--old", nargs="+", required=True, metavar="SWEEP_DIR")
    parser.add_argument("--new", nargs="+", required=True, metavar="SWEEP_DIR")
    parser.add_argument("--replace", nargs="+", required=True, metavar="VARIANT")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    print(pool(args.old, args.new, set(args.replace), args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
