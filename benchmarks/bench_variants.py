"""Filter time per control step of every variant at M = 100 and 1000 on the webmap.

Episodes: the kinematic synthetic webmap (``hybridslam.synthetic.simulate_episode`` on
``conf/world/webmap.yaml``, one loop, the reference simulator's settings). Each variant runs
``--repeats`` times on the same episode, one process, nothing else in parallel; the table gives
the best (least disturbed) filter wall time per control step and its ratio to FastSLAM 1.0.
Target: ``ga_pso_fastslam`` at M = 100 costs at most 5x FastSLAM 1.0.

    python benchmarks/bench_variants.py [--particles 100 1000] [--repeats 3]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import yaml

from hybridslam.synthetic import simulate_episode
from hybridslam.variants import run_variant

ROOT = Path(__file__).resolve().parents[1]
VARIANTS = ["fastslam1", "fastslam2", "ga_fastslam", "pso_fastslam", "ga_pso_fastslam",
            "ga_pso_fastslam_c"]


def webmap_episode(seed=0, loops=1):
    world = yaml.safe_load((ROOT / "conf" / "world" / "webmap.yaml").read_text())
    return simulate_episode(world["landmarks"], world["waypoints"], np.random.default_rng(seed),
                            loops=loops, at_waypoint=1.0)


def bench(variants, particles, repeats, seed=0):
    """Rows ``(variant, M, us per step, ratio to FastSLAM 1.0)``; the repeats go round all
    variants in turn, so a burst of load elsewhere on the machine hits them alike."""
    from testbed.app.config import variant_spec

    ep = webmap_episode(seed)
    specs = {}
    for name in variants:
        spec = variant_spec(name)
        specs[name] = spec
    best = {}
    for _ in range(repeats):
        for m in particles:
            for name, spec in specs.items():
                t = run_variant(ep, {**spec, "particles": m}, seed).filter_wall_s
                best[name, m] = min(best.get((name, m), np.inf), t)
    rows = []
    for m in particles:
        base = best.get(("fastslam1", m))
        for name in variants:
            us = 1e6 * best[name, m] / ep.n_steps
            rows.append((name, m, us, best[name, m] / base if base else float("nan")))
    return ep, rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--particles", type=int, nargs="+", default=[100, 1000])
    ap.add_argument("--variants", nargs="+", default=VARIANTS)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    ep, rows = bench(args.variants, args.particles, args.repeats)
    print(f"webmap (synthetic, 1 loop): {ep.n_steps} control steps, "
          f"{len(np.unique(ep.obs_step))} observation epochs, best of {args.repeats}\n")
    print("| variant | M | us / control step | x FastSLAM 1.0 |")
    print("|---|---|---|---|")
    for name, m, us, ratio in rows:
        print(f"| {name} | {m} | {us:.0f} | {ratio:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
