"""Instruction counts (valgrind callgrind) of one filter run: a load-independent comparison.

Wall times on a shared machine swing by 2x; the instructions a run executes do not. For each
variant this runs ``valgrind --tool=callgrind`` on a child process that builds the webmap
episode (the first ``--steps`` control steps of ``bench_variants.webmap_episode()``) and runs
the filter, and on one that only builds the episode; the difference is the filter's
instruction count.
``--lib DIR`` puts another checkout's ``hybridslam`` first on the path (a "before");
``reference`` is ``reference_fastslam.py``::

    python benchmarks/bench_callgrind.py [--variants fastslam1 reference fastslam2]
        [--particles 100] [--steps 3000] [--lib DIR]
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent


def child(variant: str, m: int, steps: int, run: bool) -> None:
    import numpy as np
    import yaml

    sys.path.insert(0, str(HERE))
    from bench_variants import webmap_episode
    from reference_fastslam import reference_fastslam1

    from hybridslam.variants import run_variant

    ep = webmap_episode().window(0, steps)
    if not run:  # the baseline: the same imports and episode
        return
    if variant == "reference":
        reference_fastslam1(ep, m, np.random.default_rng(0))
        return
    spec = yaml.safe_load((HERE.parent / "conf" / "variant" / f"{variant}.yaml").read_text())
    run_variant(ep, {**spec, "particles": m}, 0)


def instructions(variant, m, steps, run, lib) -> int:
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    if lib:
        env["PYTHONPATH"] = str(Path(lib).resolve()) + os.pathsep + env.get("PYTHONPATH", "")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "cg.out"
        cmd = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", sys.executable,
               str(Path(__file__).resolve()), "--child", variant, str(m), str(steps),
               "1" if run else "0"]
        res = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
        hit = re.search(r"Collected : (\d+)", res.stderr)
        return int(hit.group(1))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variants", nargs="+", default=["fastslam1", "reference"])
    ap.add_argument("--particles", type=int, default=100)
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--lib", default=None)
    ap.add_argument("--child", nargs=4, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        v, m, steps, run = args.child
        child(v, int(m), int(steps), run == "1")
        return 0
    base = instructions("fastslam1", args.particles, args.steps, False, args.lib)
    print(f"M = {args.particles}, webmap first {args.steps} steps, lib = {args.lib or 'this'}; "
          f"baseline (imports + episode) {base / 1e9:.3f} G instructions\n")
    print("| variant | G instructions (filter) | instructions / step |")
    print("|---|---|---|")
    for v in args.variants:
        n = instructions(v, args.particles, args.steps, True, args.lib) - base
        print(f"| {v} | {n / 1e9:.3f} | {n / args.steps:.0f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
