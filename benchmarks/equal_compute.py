"""Particle counts of equal compute: FastSLAM 1.0 / 2.0 given each hybrid's filter time.

    python benchmarks/equal_compute.py                     # tuning seeds 0 1, webmap one loop
    python benchmarks/equal_compute.py --seeds 0 1 2 --counts 50 100 200 500 1000 2000

Runs the app (``testbed.app.run.run``, the episode cache on) on the webmap, one loop, tuning
seeds: each hybrid at its preset particle count and FastSLAM 1.0 / 2.0 at a few counts; takes
the median ``filter_us_per_step`` over seeds; interpolates each FastSLAM's time between the
measured counts (piecewise linear in log M and log time, the measured times made monotone) and
solves for the M whose time equals each hybrid's. Prints the table
and the ``conf/variant/*_eq_*.yaml`` particle counts. Timing on a shared machine is noisy: run
it on an idle one.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

HYBRIDS = ("ga_fastslam", "pso_fastslam", "ga_pso_fastslam", "ga_pso_fastslam_c")
SHORT = {"ga_fastslam": "ga", "pso_fastslam": "pso", "ga_pso_fastslam": "gapso",
         "ga_pso_fastslam_c": "gapso_c"}


def filter_us(variant: str, seed: int, particles: int | None, tmp: Path, extra=()) -> float:
    from hydra import compose, initialize_config_dir

    from testbed.app.config import conf_dir
    from testbed.app.run import run

    overrides = [f"variant={variant}", f"seed={seed}", "world.loops=1", "cache=true",
                 "plots=false", "progress=false", *extra]
    if particles is not None:
        overrides.append(f"variant.particles={particles}")
    with initialize_config_dir(version_base="1.3", config_dir=str(conf_dir()), job_name="eq"):
        cfg = compose(config_name="config", overrides=overrides)
    out = tmp / f"{variant}-{particles}-{seed}"
    return float(run(cfg, out, overrides)["filter_us_per_step"])


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    p.add_argument("--counts", type=int, nargs="+", default=[20, 50, 100, 200, 400, 1000, 2000])
    args = p.parse_args(argv)
    times = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for v in HYBRIDS:
            times[v] = float(np.median([filter_us(v, s, None, tmp) for s in args.seeds]))
        fits = {}
        for v in ("fastslam1", "fastslam2"):
            us = [float(np.median([filter_us(v, s, m, tmp) for s in args.seeds]))
                  for m in args.counts]
            fits[v] = us
    print(f"filter time per control step [us], median over seeds {args.seeds}, webmap one loop")
    for v, t in times.items():
        print(f"  {v:<20} M = 100 {t:9.0f}")
    counts = {}
    for v, us in fits.items():
        print(f"  {v:<20} " + "  ".join(f"M = {m}: {u:.0f}" for m, u in zip(args.counts, us,
                                                                           strict=True)))
        mono = np.maximum.accumulate(np.log(us))  # noise can make a larger M look faster
        for h, t in times.items():
            m = np.exp(np.interp(np.log(t), mono, np.log(args.counts)))
            counts[f"{v}_eq_{SHORT[h]}"] = max(1, int(round(m)))
    print("equal-compute particle counts:")
    print(json.dumps(counts, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
